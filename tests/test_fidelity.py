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


def test_seed_fidelity_reproduces_the_report_model_run(tmp_path, capsys):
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
