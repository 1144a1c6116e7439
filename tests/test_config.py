"""configs/ur5.yaml: the shipped file loads, and every kind of bad robot config is rejected
with a ConfigError that names the key, the value and what is allowed."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
import yaml

from ur5_hd.config import DEFAULT_ROBOT, load_robot, to_mapping
from ur5_hd.errors import ConfigError


def _raw() -> dict:
    return yaml.safe_load(DEFAULT_ROBOT.read_text())


def _set(raw, path, value):
    node = raw
    for p in path[:-1]:
        node = node[p]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return raw


_DELETE = object()

# (id, path in the raw YAML, new value, expected key, expected value, words of "allowed")
BAD = [
    ("unknown key", ("links", 0, "colour"), "red", "links[0].colour", "red", "known key"),
    ("unknown top key", ("gravity",), 9.81, "gravity", 9.81, "known key"),
    ("wrong type", ("links", 1, "mass", "value"), "heavy", "links[1].mass.value", "heavy",
     "a number"),
    ("wrong unit", ("physics", "timestep", "unit"), "ms", "physics.timestep.unit", "ms", "'s'"),
    ("not a quantity", ("links", 0, "mass"), 3.7, "links[0].mass", 3.7, "a quantity"),
    ("non-positive mass", ("links", 2, "mass", "value"), -2.33, "links[2].mass.value", -2.33,
     "> 0"),
    ("non-SPD inertia", ("links", 3, "inertia", "value"),
     [[-0.0012, 0, 0], [0, 0.0012, 0], [0, 0, 0.0012]], "links[3].inertia.value", None,
     "positive definite"),
    ("triangle inequality", ("links", 4, "inertia", "value"),
     [[0.001, 0, 0], [0, 0.001, 0], [0, 0, 0.003]], "links[4].inertia.value", None,
     "triangle inequality"),
    ("asymmetric inertia", ("links", 5, "inertia", "value"),
     [[0.0001, 0.00005, 0], [0, 0.0001, 0], [0, 0, 0.0001]], "links[5].inertia.value", None,
     "symmetric"),
    ("T2 <= T1", ("gears", "HFUS-14", "T2", "value"), 1.5, "gears.HFUS-14.T2.value", 1.5,
     "> T1 = 2.0"),
    ("K <= 0", ("gears", "HFUS-20", "K2", "value"), 0.0, "gears.HFUS-20.K2.value", 0.0, "> 0"),
    ("N <= 0", ("gears", "HFUS-20", "ratio", "value"), -100.0, "gears.HFUS-20.ratio.value",
     -100.0, "> 0"),
    ("wrong list length", ("links", 0, "com", "value"), [0.0, 0.1], "links[0].com.value",
     [0.0, 0.1], "exactly 3"),
    ("five links", ("links",), "FIVE_LINKS", "links", None, "exactly 6"),
    ("unknown gear", ("joint_gears", 3), "HFUS-17", "joint_gears[3]", "HFUS-17",
     "['HFUS-14', 'HFUS-20']"),
    ("missing key", ("friction",), _DELETE, "friction", "<missing>", "a value"),
    ("integer beyond float precision", ("links", 0, "com", "value"), [10 ** 30, 0.0, 0.0],
     "links[0].com.value[0]", 10 ** 30, "no exact float"),
    ("number read as text", ("gears", "HFUS-20", "K1", "value"), "1.6e4",
     "gears.HFUS-20.K1.value", "1.6e4", "signed exponent"),
    ("positive minus Coulomb", ("friction", "wg_coulomb_minus", "value"), 0.007,
     "friction.wg_coulomb_minus.value", 0.007, "<= 0"),
    ("timestep too long", ("physics", "timestep", "value"), 0.05, "physics.timestep.value",
     0.05, "<= 0.01 s"),
    ("unknown integrator", ("physics", "integrator"), "Verlet", "physics.integrator", "Verlet",
     "'RK4'"),
    ("placeholder mass", ("physics", "rotor_placeholder_mass", "value"), 0.01,
     "physics.rotor_placeholder_mass.value", 0.01, "add no mass"),
    ("home beyond limit", ("home_deg", "value"), [0, -90, 400, -90, -90, 0], "home_deg.value[2]",
     400, "<= 360"),
]


def bad_raw(path, value) -> dict:
    raw = _raw()
    if value == "FIVE_LINKS":
        value = copy.deepcopy(raw["links"][:5])
    return _set(raw, path, value)


def write_bad(tmp_path: Path, path, value) -> Path:
    out = tmp_path / "bad.yaml"
    out.write_text(yaml.safe_dump(bad_raw(path, value), sort_keys=False))
    return out


def test_default_robot_loads_and_round_trips(robot):
    again = load_robot(data=to_mapping(robot))
    assert again == robot


def test_every_quantity_has_a_source():
    """House rule: every physical number has a unit and a source (its own or its section's)."""
    def walk(node, where, inherited):
        if isinstance(node, dict):
            src = node.get("source") or inherited
            if "value" in node and "unit" in node:
                assert src, f"{where} has no source"
                return
            for k, v in node.items():
                walk(v, f"{where}.{k}", src)
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{where}[{i}]", inherited)
    walk(_raw(), "ur5.yaml", None)


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_robot_config_is_rejected_with_a_clear_message(tmp_path, case):
    _, path, value, key, shown, allowed = case
    bad = write_bad(tmp_path, path, value)
    with pytest.raises(ConfigError) as info:
        load_robot(bad)
    exc = info.value
    assert exc.key == key
    if shown is not None:
        assert exc.value == shown
    assert allowed in exc.allowed
    msg = str(exc)
    assert f"'{key}'" in msg and str(bad) in msg and "allowed:" in msg


def test_yaml_syntax_error_and_missing_file(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("dh: [0.1, 0.2\nlinks: {")
    with pytest.raises(ConfigError, match="valid YAML"):
        load_robot(broken)
    with pytest.raises(ConfigError, match="readable file"):
        load_robot(tmp_path / "nope.yaml")
    top_list = tmp_path / "list.yaml"
    top_list.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping at top level"):
        load_robot(top_list)
