"""The run-folder pipeline: what the controller takes from the identification (the
measured gravity's phase fit, the protocol's inertia magnitudes), the model-gravity run
reproducing the reference metrics bit for bit, and folders that an interrupt cannot leave
half-written or half-replaced (``ik``, ``identify``, ``simulate``)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ur5_hd import io
from ur5_hd.cli import main
from ur5_hd.config import load_scenario
from ur5_hd.identification.gravity import along_path, fit_phase
from ur5_hd.trajectory import Phase, phase

import reference_run

SHORT_IK = ["--set", "trajectory.laps=0.25"]
SHORT_INERTIA = ["--set", "identification.measure_time=0.05",
                 "--set", "identification.measure_window=0.05"]


# ---- the measured gravity: a fit over the path phase -------------------------------------

def _series(phi, order=0):
    """A known periodic torque (three harmonics per joint, different per joint) [Nm] and its
    phase derivatives, written out by hand."""
    j = np.arange(1, 7)[None, :]
    p = np.asarray(phi, float)[:, None]
    f = [2.0 * j + 3.0 * np.cos(p + j) - 0.5 * np.sin(2 * p) + 0.1 * j * np.cos(3 * p),
         -3.0 * np.sin(p + j) - 1.0 * np.cos(2 * p) - 0.3 * j * np.sin(3 * p),
         -3.0 * np.cos(p + j) + 2.0 * np.sin(2 * p) - 0.9 * j * np.cos(3 * p)]
    return f[order]


def test_phase_fit_recovers_a_trigonometric_series_and_its_derivatives():
    """Exact data of a 3-harmonic series at 20 scattered phases: the leave-one-out choice
    finds 3 harmonics (fewer leave a residual, more fit nothing new), and the fit and its
    first two phase derivatives equal the series' everywhere to round-off."""
    rng = np.random.default_rng(1)
    phi_m = np.sort(rng.uniform(0, 2 * np.pi, 20))
    fit = fit_phase(phi_m, _series(phi_m))
    assert (fit.harmonics >= 3).all()
    grid = np.linspace(-np.pi, 3 * np.pi, 301)
    for order in (0, 1, 2):
        np.testing.assert_allclose(fit.derivative(grid, order), _series(grid, order),
                                   atol=1e-9 * (1 + 9 ** order))


def test_phase_fit_along_path_is_the_time_derivative_of_the_fit():
    """Chain rule of along_path against central differences of F(phi(t)) on the default
    phase profile (start ramp included, where phi'' is not zero)."""
    cfg = load_scenario().config.trajectory
    rng = np.random.default_rng(2)
    phi_m = rng.uniform(0, 2 * np.pi, 15)
    fit = fit_phase(phi_m, _series(phi_m))
    t = np.linspace(0.05, 1.5, 40)
    h = 1e-4
    g0, g1, g2 = along_path(fit, phase(cfg, t))
    fp, fm = (fit.derivative(phase(cfg, t + s * h).phi) for s in (1, -1))
    np.testing.assert_allclose(g1, (fp - fm) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(g2, (fp - 2 * g0 + fm) / h ** 2, rtol=1e-4, atol=1e-3)


def test_phase_fit_of_noise_keeps_the_mean():
    """Torques that do not depend on the phase (a constant plus independent noise of 1e-3
    Nm): leave-one-out prefers few harmonics, and the fit stays within a few noise levels
    of the constant everywhere, not chasing the noise between the poses."""
    rng = np.random.default_rng(3)
    phi_m = rng.uniform(0, 2 * np.pi, 20)
    tau = 5.0 + 1e-3 * rng.standard_normal((20, 6))
    fit = fit_phase(phi_m, tau)
    grid = np.linspace(0, 2 * np.pi, 200)
    assert np.abs(fit.derivative(grid) - 5.0).max() < 5e-3
    assert np.median(fit.harmonics) <= 2


def test_phase_fit_with_one_pose_is_that_pose():
    fit = fit_phase(np.array([0.3]), np.arange(6.0)[None, :])
    assert (fit.harmonics == 0).all()
    np.testing.assert_array_equal(fit.derivative(np.array([0.0, 2.0]))[1], np.arange(6.0))
    np.testing.assert_array_equal(along_path(fit, Phase(*(np.zeros(2),) * 5))[1], 0.0)


# ---- the default run and the model-gravity run ---------------------------------------------

@pytest.fixture(scope="module")
def default_runs(tmp_path_factory):
    """``ur5-hd simulate --no-plots`` of the default scenario, with the measured gravity (the
    default) and with ``identification.gravity_source=model``."""
    base = tmp_path_factory.mktemp("pipeline")
    # the reference run, and the same with the default (measured) gravity
    measured = reference_run.argv(base / "measured", [s for s in reference_run.OVERRIDES
                                                      if "gravity_source" not in s])
    for name, argv in (("measured", measured), ("model", reference_run.argv(base / "model"))):
        assert main(argv) == 0
    return {name: json.loads((base / name / "metrics.json").read_text())
            for name in ("measured", "model")}


def test_model_gravity_reproduces_the_reference_metrics(default_runs):
    """The pipeline with MuJoCo's exact gravity is the computation that wrote
    tests/fixtures/metrics_report_default.json: the tracking figures are equal on the
    fixture's engine, not close (tests/reference_run.py)."""
    ref = json.loads(reference_run.FIXTURE.read_text())
    m = default_runs["model"]
    reference_run.assert_reproduces(m, ref, ("whole_run", "steady_state"))
    assert m["gravity"]["source"] == "model" and not m["gravity"]["fit"]["used_by_controller"]


def test_measured_gravity_is_the_default_and_its_residual_is_reported(default_runs):
    """The default run uses the fit through the measured poses; metrics.json reports the
    fit's residual against the model per joint. The residual is bounded by what the hold
    experiment itself resolves: the measured hold torques differ from the model's by the
    experiment's settling error (hold_time, hold_read_window), so the fit through them
    cannot be closer to the model than that error, and a fit that resolves the shape is
    not more than a few times that error away. Tracking is that of the model gravity within
    the effect of such a torque error."""
    m = default_runs["measured"]
    g = m["gravity"]
    assert g["source"] == "measured" and g["fit"]["used_by_controller"]
    assert g["held_poses"] == load_scenario().config.identification.hold_samples
    res = g["fit"]["residual_vs_model_Nm"]
    assert len(res["max"]) == 6 and all(r <= x for r, x in zip(res["rms"], res["max"]))
    from ur5_hd.identification.gravity import identify_gravity
    from ur5_hd.ik import solve_trajectory

    cfg = load_scenario().config
    grav = identify_gravity(cfg, solve_trajectory(cfg))
    idx = np.searchsorted(grav.t, grav.t_measured)
    settle = np.abs(grav.tau_hold_measured - grav.tau_hold_model[idx]).max()
    assert max(res["max"]) <= 5 * settle
    a = m["whole_run"]["position_error_mm"]["max"]
    b = default_runs["model"]["whole_run"]["position_error_mm"]["max"]
    assert a == pytest.approx(b, rel=0.05)


def test_default_run_has_no_inertia_fallback_warning(default_runs):
    """The protocol's estimates are recorded as magnitudes (as in the report's Table 3), so
    the default run needs no fallback and says nothing about |J_i|; the controller's J is
    the protocol average, positive."""
    for m in default_runs.values():
        assert not any("|J_i|" in w or "fallback" in w for w in m["warnings"]), m["warnings"]
        c = m["controller"]
        assert c["J_magnitude_fallback_joints"] == []
        assert all(j > 0 for j in c["J_identified_kg_m2"])
        assert c["J_design_kg_m2"] == c["J_identified_kg_m2"]


def test_protocol_estimate_is_a_magnitude():
    """A reading whose torque and acceleration have opposite signs (the coupling terms
    outweighing M_kk) gives the positive |T / ddq|."""
    from ur5_hd.identification.inertia import RampRecord, protocol_estimate

    t = np.arange(1, 11) * 0.01
    torque = np.tile([2.0, -0.5, 1.0, -3.0, 0.25, 1.0], (10, 1))
    acc = np.tile([1.0, 1.0, -2.0, -1.0, 0.5, 4.0], (10, 1))
    rec = RampRecord(t, torque, acc, np.zeros_like(acc))
    np.testing.assert_array_equal(protocol_estimate(rec, 0.1, 0.1),
                                  [2.0, 0.5, 0.5, 3.0, 0.5, 0.25])


# ---- interrupts: no half-written, no half-replaced folder ---------------------------------

def _siblings(folder: Path) -> list[str]:
    """Hidden staging/trash siblings left next to ``folder``."""
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith(f".{folder.name}."))


def _interrupting(real):
    """A writer that writes its first file, then is interrupted (Ctrl-C)."""
    def writer(*args, **kwargs):
        real(*args, **kwargs)
        raise KeyboardInterrupt
    return writer


def _old_folder(path: Path, kind: str) -> Path:
    io.prepare_output_dir(path, overwrite=False, kind=kind)
    (path / "old.txt").write_text("the previous result")
    return path


def _is_old(path: Path, kind: str) -> bool:
    return (io.output_kind(path) == kind
            and (path / "old.txt").read_text() == "the previous result")


@pytest.mark.parametrize("replace", [False, True])
def test_interrupted_ik_leaves_no_folder_or_the_old_one(tmp_path, monkeypatch, capsys, replace):
    from ur5_hd import ik

    out = tmp_path / "ik"
    if replace:
        _old_folder(out, "ik")
    monkeypatch.setattr(ik, "write_trajectory", _interrupting(ik.write_trajectory))
    args = ["ik", "--quiet", "--out", str(out)] + SHORT_IK + (["--overwrite"] if replace else [])
    assert main(args) == 130
    assert _is_old(out, "ik") if replace else not out.exists()
    assert _siblings(out) == []
    monkeypatch.undo()
    assert main(args + (["--overwrite"] if not replace else [])) == 0
    assert (out / "trajectory.npz").is_file() and not (out / "old.txt").exists()


def test_interrupted_identify_keeps_the_other_experiments_files(tmp_path, monkeypatch, capsys):
    """The identify folder is shared: an interrupted ``identify inertia --overwrite`` leaves
    the folder exactly as it was (the gravity file and the old inertia files), and a
    completed one replaces only the inertia files."""
    from ur5_hd.identification import inertia

    out = tmp_path / "identify"
    io.prepare_output_dir(out, overwrite=False, kind="identify")
    (out / "gravity.npz").write_bytes(b"gravity result")
    (out / "inertia.csv").write_text("old inertia")
    monkeypatch.setattr(inertia, "atomic_savez", _interrupting(inertia.atomic_savez))
    args = ["identify", "inertia", "--quiet", "--out", str(out), "--overwrite"] + SHORT_INERTIA
    assert main(args) == 130
    assert (out / "inertia.csv").read_text() == "old inertia"
    assert sorted(p.name for p in out.iterdir()) == sorted([io.MARKER, "gravity.npz",
                                                            "inertia.csv"])
    assert _siblings(out) == []
    monkeypatch.undo()
    assert main(args) == 0
    assert (out / "gravity.npz").read_bytes() == b"gravity result"
    assert (out / "inertia.csv").read_text().startswith("row,") and (out / "inertia.npz").is_file()
    assert _siblings(out) == []


@pytest.mark.parametrize("replace", [False, True])
def test_interrupted_simulate_leaves_no_folder_or_the_old_one(tmp_path, monkeypatch, capsys,
                                                              replace):
    """Interrupted after results.h5 and config.yaml are written (in the stage): no run
    folder, or the old one untouched, and no staging folder left."""
    from ur5_hd import identification

    out = tmp_path / "run"
    if replace:
        _old_folder(out, "run")
    monkeypatch.setattr(identification, "write_inertia",
                        _interrupting(identification.write_inertia))
    args = ["simulate", "--no-plots", "--quiet", "--out", str(out),
            "--set", "trajectory.laps=0.5", "--set", "control.check_points=2"]
    assert main(args + (["--overwrite"] if replace else [])) == 130
    assert _is_old(out, "run") if replace else not out.exists()
    assert _siblings(out) == []


def test_replace_puts_the_old_folder_back_when_the_second_rename_fails(tmp_path, monkeypatch):
    """The swap is two renames (old out of the way, new into place); if the second fails the
    old folder is renamed back."""
    import os

    out = _old_folder(tmp_path / "run", "run")
    stage = io.make_temp_output_dir(out, "run")
    real = os.replace
    calls = []

    def failing(src, dst):
        calls.append((src, dst))
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(src, dst)

    monkeypatch.setattr(io.os, "replace", failing)
    with pytest.raises(KeyboardInterrupt):
        io.replace_output_dir(stage, out, overwrite=True)
    monkeypatch.undo()
    assert _is_old(out, "run") and stage.is_dir()
    assert [p for p in _siblings(out) if p.endswith(".old")] == []


@pytest.mark.parametrize("laps, count", [(2.0, 20), (19.0, 20), (3.0, 8), (30.0, 16)])
def test_held_poses_cover_the_lap_evenly_in_phase(laps, count):
    """The gravity fit is over the path phase, so the held poses must cover the lap however
    many laps the run has: the largest cyclic phase gap between held poses is one lap over
    the pose count, up to one sample's phase step."""
    from ur5_hd import trajectory as tr
    from ur5_hd.identification.gravity import measured_indices

    cfg = load_scenario(overrides=[f"trajectory.laps={laps}"]).config.trajectory
    phi = tr.phase(cfg, tr.sample_times(cfg)).phi
    idx = measured_indices(phi, count)
    assert len(idx) == count
    wrapped = np.sort(np.abs(phi[idx] - phi[0]) % (2 * np.pi))
    gaps = np.diff(np.append(wrapped, wrapped[0] + 2 * np.pi))
    assert gaps.max() <= 2 * np.pi / count + cfg.angular_velocity * cfg.sample_period
