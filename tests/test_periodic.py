"""The periodic reference (ur5_hd.ik.lap_layout, solve_lap, expand): the ramp and the first
laps solved, later laps reuse the last of them, checked against the full solve of every sample (the lap after
lap IK, ur5_hd.ik.solve_full) and against the sample arithmetic of the phase profile; and
the gravity identification of such a reference (ur5_hd.identification.gravity
.periodic_prefix), computed up to the repeated lap and repeated, against the same
computation over every sample of the run."""

from __future__ import annotations

import os
from decimal import Decimal

import numpy as np
import pytest

from ur5_hd import ik, pose_ik
from ur5_hd import trajectory as tr
from ur5_hd.config import load_scenario
from ur5_hd.identification import gravity as grav
from ur5_hd.identification import rig


@pytest.fixture(scope="module", autouse=True)
def cache_dir(tmp_path_factory):
    """A private, empty cache for this module."""
    old = os.environ.get("UR5_HD_CACHE")
    os.environ["UR5_HD_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("UR5_HD_CACHE", None)
    else:
        os.environ["UR5_HD_CACHE"] = old


@pytest.mark.parametrize("overrides", [
    ["trajectory.laps=3.5"],
    ["trajectory.laps=3.25", "trajectory.start=abrupt", "trajectory.direction=clockwise"],
], ids=["smooth", "abrupt-clockwise"])
def test_periodic_reference_equals_the_full_solve(overrides):
    config = load_scenario(overrides=overrides).config
    layout = ik.lap_layout(config.trajectory)
    assert layout is not None and layout.count == tr.sample_count(config.trajectory)
    periodic = ik.solve_trajectory(config, use_cache=False)
    full = ik.solve_full(config)
    assert np.array_equal(periodic.t, full["t"])
    assert np.abs(periodic.q - full["q"]).max() < 1e-10
    # the derivatives feed the feedforward: relative to each one's peak
    for key in ("dq", "ddq", "d3q", "d4q"):
        ref = full[key]
        assert np.abs(getattr(periodic, key) - ref).max() < 1e-10 * np.abs(ref).max(), key
    assert np.abs(periodic.pos_des - full["pos_des"]).max() < 1e-12
    assert np.array_equal(periodic.rot_des, full["rot_des"])


def test_lap_layout_matches_the_phase_profile():
    """The lap starts at the first sample after the ramp and the phase one lap later is
    2 pi further (the profile's own formula, evaluated at both samples)."""
    for overrides in (["trajectory.laps=3"], ["trajectory.laps=3", "trajectory.start=abrupt"],
                      ["trajectory.laps=3", "trajectory.ramp_time=0.7005"]):
        cfg = load_scenario(overrides=overrides).config.trajectory
        lay = ik.lap_layout(cfg)
        t = tr.sample_times(cfg)
        ramp = t < tr.ramp_time(cfg)
        assert lay.start == int(ramp.sum()) + (ik.SOLVED_LAPS - 1) * lay.length
        phi = tr.phase(cfg, t).phi
        k = np.arange(lay.start, lay.count - lay.length)
        assert np.abs(phi[k + lay.length] - phi[k] - 2 * np.pi).max() < 1e-12
        ph = tr.phase(cfg, t[k])
        assert np.all(ph.d1 == ph.d1[0]) and not ph.d2.any()


def test_no_reuse_when_a_lap_is_not_a_whole_number_of_samples_or_the_run_is_short():
    cfg = load_scenario(overrides=["trajectory.angular_velocity=3.0",
                                   "trajectory.laps=5"]).config.trajectory
    assert ik.lap_layout(cfg) is None                   # 2094.4 samples per lap
    short = load_scenario(overrides=[f"trajectory.laps={ik.SOLVED_LAPS}"]).config.trajectory
    assert ik.lap_layout(short) is None                 # the solved laps: nothing to reuse
    # the phase shift per lap, evaluated independently with fractions of the doubles
    cfg = load_scenario(overrides=["trajectory.laps=1800"]).config.trajectory
    lay = ik.lap_layout(cfg)
    shift = abs(Decimal(cfg.angular_velocity) * lay.length * Decimal(cfg.sample_period)
                - Decimal(2) * Decimal("3.14159265358979323846264338327950288"))
    assert float(shift) * 1800 < ik.PERIODIC_PHASE_TOLERANCE


def test_solve_work_does_not_depend_on_the_number_of_laps(monkeypatch):
    """The same IK solves for 2 and 60 laps (the set-up is the ramp and the solved laps)."""
    calls = []
    solve = pose_ik.FlangeIK.solve

    def counting(self, *args, **kwargs):
        calls.append(1)
        return solve(self, *args, **kwargs)

    monkeypatch.setattr(pose_ik.FlangeIK, "solve", counting)
    counts = []
    for laps in (2, 60):
        calls.clear()
        traj = ik.solve_trajectory(load_scenario(overrides=[f"trajectory.laps={laps}"]).config,
                                   use_cache=False)
        counts.append(len(calls))
    assert counts[0] == counts[1]
    assert len(traj.t) == tr.sample_count(load_scenario(
        overrides=["trajectory.laps=60"]).config.trajectory)


def _lap(layout, turns):
    """A synthetic lap: each array's row k holds k (so the source sample is readable)."""
    m = layout.start + layout.length
    col = np.arange(m, dtype=float)[:, None]
    lap = {key: np.repeat(col, 6, axis=1) for key in ("q", "dq", "ddq", "d3q", "d4q")}
    lap.update(pos_des=np.repeat(col, 3, axis=1), sigma=col[:, 0].copy(), rot=np.eye(3),
               turns=np.asarray(turns, dtype=float))
    return lap


def test_expand_repeats_the_lap_with_whole_turns_and_slices_consistently():
    layout = ik.LapLayout(count=23, start=3, length=5, period=0.1)
    turns = [1, 0, -1, 0, 0, 2]
    lap = _lap(layout, turns)
    full = ik.expand(lap, layout)
    k = np.arange(layout.count)
    src = np.where(k < 3, k, 3 + (k - 3) % 5)
    laps_done = np.maximum(k - 3, 0) // 5
    assert np.array_equal(full["dq"][:, 0], src)
    assert np.array_equal(full["q"], src[:, None] + 2 * np.pi * laps_done[:, None] * turns)
    assert np.array_equal(full["t"], np.arange(23) * 0.1)
    # continuity across a lap: the sample after the lap's last is the lap's first, turned
    assert np.array_equal(full["q"][8], full["q"][3] + 2 * np.pi * np.array(turns))
    for a, b in ((0, 7), (5, 23), (12, 13)):
        part = ik.expand(lap, layout, a, b)
        for key in ("q", "dq", "t", "pos_des", "sigma"):
            assert np.array_equal(part[key], full[key][a:b]), (key, a, b)


# ---- gravity ------------------------------------------------------------------------------

def _short_holds(overrides):
    return load_scenario(overrides=overrides + ["identification.hold_samples=5",
                                                "identification.hold_time=0.05",
                                                "identification.hold_read_window=0.02"]).config


def test_periodic_gravity_equals_the_computation_over_every_sample():
    config = _short_holds(["trajectory.laps=3.5"])
    traj = ik.solve_trajectory(config)
    res = grav.identify_gravity(config, traj, use_cache=False)
    assert grav.periodic_prefix(rig.at_converged_step(config), traj.t, traj.q) is not None
    full = grav._compute(rig.at_converged_step(config), traj.t, traj.q, True)
    assert res.tau_hold_model.shape == traj.q.shape
    assert np.abs(res.tau_hold_model - full["tau_hold_model"]).max() < 1e-10
    np.testing.assert_array_equal(res.t_measured, full["t_measured"])
    np.testing.assert_array_equal(res.tau_hold_measured, full["tau_hold_measured"])
    np.testing.assert_array_equal(res.q_ref, traj.q)


def test_runs_of_any_length_share_the_experiments(monkeypatch):
    short = _short_holds(["trajectory.laps=3"])
    first = grav.identify_gravity(short, ik.solve_trajectory(short))
    monkeypatch.setattr(grav, "_compute", lambda *a, **k: pytest.fail("held again"))
    longer = _short_holds(["trajectory.laps=6"])
    again = grav.identify_gravity(longer, ik.solve_trajectory(longer))
    np.testing.assert_array_equal(again.tau_hold_measured, first.tau_hold_measured)
    n = len(first.t)
    np.testing.assert_array_equal(again.tau_hold_model[:n], first.tau_hold_model)


@pytest.mark.parametrize("start", ["smooth", "abrupt"])
def test_held_poses_from_the_first_lap_equal_those_from_the_whole_run(start):
    cfg = load_scenario(overrides=[f"trajectory.start={start}",
                                   "trajectory.laps=4"]).config.trajectory
    lay = ik.lap_layout(cfg)
    phi = tr.phase(cfg, tr.sample_times(cfg)).phi
    p = lay.start + lay.length + 1
    for count in (5, 24, 64):
        np.testing.assert_array_equal(grav.measured_indices(phi[:p], count, True),
                                      grav.measured_indices(phi, count))


def test_a_reference_that_does_not_repeat_is_computed_sample_by_sample():
    config = load_scenario(overrides=["trajectory.laps=3.5"]).config
    traj = ik.solve_trajectory(config)
    q = traj.q.copy()
    q[-1, 2] += 1e-9                                    # the last sample leaves the lap
    assert grav.periodic_prefix(config, traj.t, q) is None
    q = traj.q.copy()
    lay = ik.lap_layout(config.trajectory)
    q[lay.start + lay.length:, 0] += 2 * np.pi          # a whole turn is the same pose
    assert grav.periodic_prefix(config, traj.t, q) is not None


def test_reference_lap_read_in_pieces_equals_the_whole_run():
    config = load_scenario(overrides=["trajectory.laps=4.5"]).config
    whole = ik.solve_trajectory(config)
    lap, layout = ik.reference_lap(config)
    edges = [0, 777, 3001, 3002, 6500, layout.count]
    for a, b in zip(edges[:-1], edges[1:]):
        part = ik.expand(lap, layout, a, b)
        for key in ("t", "q", "dq", "ddq", "d3q", "d4q", "pos_des"):
            np.testing.assert_array_equal(part[key], getattr(whole, key)[a:b])
    assert ik.reference_lap(load_scenario(overrides=["trajectory.laps=2"]).config) is None
