"""``robot.fidelity`` / ``robot.hd_effects``: the keys, their errors, and that ``seed`` is
exactly the report's model: ``ur5-hd simulate --no-plots --set robot.fidelity=seed`` gives
the metrics of tests/fixtures/metrics_report_default.json (today's default run before the
flexspline effects existed): tracking bit for bit, the other physics to round-off."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ur5_hd.cli import main
from ur5_hd.config import ActiveEffects, load_scenario
from ur5_hd.errors import ConfigError

FIXTURE = Path(__file__).parent / "fixtures" / "metrics_report_default.json"


def _seed_overrides() -> list[str]:
    sets = ["robot.fidelity=seed"]
    # the fixture's run took the controller's tau_g from the model's gravity identification;
    # once the scenario has that key, say so explicitly
    if "gravity_source" in load_scenario().resolved.get("identification", {}):
        sets.append("identification.gravity_source=model")
    return sets


def test_effects_follow_fidelity_and_switch_alone():
    full = load_scenario().robot
    assert full.fidelity == "full" and full.effects == ActiveEffects(True, True, True)
    seed = load_scenario(overrides=["robot.fidelity=seed"]).robot
    assert seed.effects == ActiveEffects(False, False, False)
    one = load_scenario(overrides=["robot.fidelity=seed",
                                   "robot.hd_effects.transmission_error=true"]).robot
    assert one.effects == ActiveEffects(False, False, True)
    off = load_scenario(overrides=["robot.hd_effects.hysteresis=false"]).robot
    assert off.effects == ActiveEffects(True, False, True)


@pytest.mark.parametrize("item, key", [("robot.fidelity=best", "robot.fidelity"),
                                       ("robot.hd_effects.damping=maybe", "robot.hd_effects.damping"),
                                       ("robot.gears.HFUS-20.hysteresis_loss=0.01",
                                        "robot.gears.HFUS-20.hysteresis_loss")])
def test_bad_fidelity_values_name_the_key(item, key):
    with pytest.raises(ConfigError) as exc:
        load_scenario(overrides=[item])
    assert key in str(exc.value)


def test_seed_fidelity_reproduces_the_report_model_run(tmp_path, capsys, monkeypatch):
    # the Python callbacks: the computation that wrote the fixture (tests/test_native.py
    # holds the compiled ones to round-off of it)
    monkeypatch.setenv("UR5_HD_CALLBACKS", "python")
    out = tmp_path / "seed"
    argv = ["simulate", "--no-plots", "--quiet", "--out", str(out)]
    for s in _seed_overrides():
        argv += ["--set", s]
    assert main(argv) == 0
    got = json.loads((out / "metrics.json").read_text())
    ref = json.loads(FIXTURE.read_text())
    for section in ("whole_run", "steady_state"):
        assert got[section] == ref[section], section  # bit for bit
    assert got["status"] == ref["status"]
    # the coupled check of the same plant and gains, pole for pole (this version adds the
    # joint that owns the stuck-rotor mode)
    cc, rc = dict(got["controller"]["coupled_check"]), ref["controller"]["coupled_check"]
    stuck = dict(cc.pop("stuck_rotor_spring_mode"))
    assert stuck.pop("joint") == [None] + [5] * 15
    assert cc == {k: v for k, v in rc.items() if k != "stuck_rotor_spring_mode"}
    assert stuck == rc["stuck_rotor_spring_mode"]
    assert got["controller"]["K"] == ref["controller"]["K"]
    # the seed's stuck-rotor mode is reported as the instability it is: the joint and the
    # growth rate (the fixture's mean growth)
    growth = rc["stuck_rotor_spring_mode"]["mean_growth_rate_per_s"]
    (w,) = [w for w in got["warnings"] if "stuck" in w]
    assert "joint 5" in w and "unstable" in w and f"mean growth {growth:+.3g} 1/s" in w
    # the flexspline torque is now evaluated by one implementation of the curve (the
    # dead-band form): equal to round-off
    for k, v in ref["limits"].items():
        assert got["limits"][k] == pytest.approx(v, rel=1e-13, abs=1e-15), k


@pytest.fixture(scope="module")
def full_runs(tmp_path_factory):
    """The default scenario (fidelity full) at the configured 50 us step and at 25 us."""
    from ur5_hd.pipeline import run_folder

    base = tmp_path_factory.mktemp("full")
    out = {}
    for name, sets in (("default", []), ("half", ["robot.physics.timestep=2.5e-5"])):
        out[name] = run_folder(load_scenario(None, sets), base / name, quiet=True, plots=False)
    return {k: json.loads((p / "metrics.json").read_text()) for k, p in out.items()}


def test_full_fidelity_closed_loop_completes_within_the_report_target(full_runs):
    """The report scheme on the default (full) gear: complete, the steady-state workspace
    error within the report-scheme target of 1 mm, and no growth in joint 5 (its stuck-rotor
    link mode is damped now: its coupled-check growth rate is negative)."""
    m = full_runs["default"]
    assert m["status"] == "complete"
    assert m["steady_state"]["position_error_mm"]["max"] <= 1.0
    stuck = m["controller"]["coupled_check"]["stuck_rotor_spring_mode"]
    # the flexspline damping (zeta 2.3 % on link 5 at home, about 215 Hz) gives
    # -zeta w = -31 1/s; the seed's lossless gear grows at +0.19 1/s
    assert stuck["mean_growth_rate_per_s"] < -10


def test_full_fidelity_converges_with_the_timestep(full_runs):
    """Halving the physics step (25 us) changes the full model's steady-state workspace
    error by less than 2 % (max and RMS): the 50 us Euler step holds with the damping, the
    hysteresis sliders and the transmission error."""
    a = full_runs["default"]["steady_state"]["position_error_mm"]
    b = full_runs["half"]["steady_state"]["position_error_mm"]
    for k in ("max", "rms"):
        assert abs(b[k] - a[k]) < 0.02 * a[k], (k, a[k], b[k])
