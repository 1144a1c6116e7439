"""``robot.fidelity`` / ``robot.hd_effects``: the keys, their errors, and that ``seed`` is
exactly the report's model: ``ur5-hd simulate --no-plots --set robot.fidelity=seed`` gives
the metrics of tests/fixtures/metrics_report_default.json, the report model's reference run
(tests/reference_run.py: bit for bit on the fixture's engine, else to round-off)."""

from __future__ import annotations

import json

import pytest

from ur5_hd.cli import main
from ur5_hd.config import ActiveEffects, load_scenario
from ur5_hd.errors import ConfigError

import reference_run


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
    for k, v in reference_run.ENV.items():
        monkeypatch.setenv(k, v)
    out = tmp_path / "seed"
    assert main(reference_run.argv(out)) == 0
    got = json.loads((out / "metrics.json").read_text())
    ref = json.loads(reference_run.FIXTURE.read_text())
    assert got["status"] == ref["status"] == "complete"
    # tracking, the gains, the coupled check of the same plant pole for pole, and the
    # flexspline torque peaks
    reference_run.assert_reproduces(got, ref, ("whole_run", "steady_state", "limits",
                                               "controller.K", "controller.coupled_check"))
    # the seed's stuck-rotor mode is reported as the instability it is: the joint that owns
    # it and the growth rate
    stuck = got["controller"]["coupled_check"]["stuck_rotor_spring_mode"]
    assert stuck["joint"] == [None] + [5] * 15
    growth = stuck["mean_growth_rate_per_s"]
    (w,) = [w for w in got["warnings"] if "stuck" in w]
    assert "joint 5" in w and "unstable" in w and f"mean growth {growth:+.3g} 1/s" in w


@pytest.fixture(scope="module")
def full_runs(tmp_path_factory):
    """The default scenario (fidelity full) at the configured 50 us step and at 25 us."""
    from ur5_hd.pipeline import run_folder

    base = tmp_path_factory.mktemp("full")
    out = {}
    for name, sets in (("default", []), ("half", ["robot.physics.timestep=2.5e-5"])):
        out[name] = run_folder(load_scenario(None, sets), base / name, quiet=True)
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
