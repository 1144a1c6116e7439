"""configs/schema/*.schema.json: in sync with the config classes, and describing the YAML
files as written, checked by an independent JSON Schema validator (jsonschema): the shipped
files pass, and what the loader rejects (a wrong unit, an unknown key, a bare number for a
quantity, a wrong list length) the schema rejects too."""

from __future__ import annotations

import copy

import jsonschema
import pytest
import yaml

from ur5_hd.cli import main
from ur5_hd.config import CONFIG_DIR, DEFAULT_ROBOT, DEFAULT_SCENARIO, load_robot
from ur5_hd.commands.schema import KINDS, json_schema, schema_path, schema_text
from ur5_hd.errors import ConfigError

FILES = {"robot": DEFAULT_ROBOT, "scenario": DEFAULT_SCENARIO,
         "sweep": CONFIG_DIR / "sweeps" / "robustness.yaml"}


def _validator(kind: str) -> jsonschema.Draft202012Validator:
    schema = json_schema(kind)
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_committed_schema_is_up_to_date(kind):
    path = schema_path(kind)
    assert path.read_text() == schema_text(kind), (
        f"{path} is out of date with ur5_hd/config/: regenerate it with "
        f"`ur5-hd schema {kind} --out {path.relative_to(CONFIG_DIR.parent)}` and commit it")


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_each_yaml_file_names_its_schema_on_its_first_line(kind):
    first = FILES[kind].read_text().splitlines()[0]
    up = "../" * len(FILES[kind].parent.relative_to(CONFIG_DIR).parts)
    assert first == f"# yaml-language-server: $schema={up}schema/{kind}.schema.json"
    assert (FILES[kind].parent / up / "schema" / f"{kind}.schema.json").is_file()


def test_the_shipped_files_pass_their_schema_with_the_robot_by_path_or_inline():
    robot = yaml.safe_load(DEFAULT_ROBOT.read_text())
    scenario = yaml.safe_load(DEFAULT_SCENARIO.read_text())
    assert isinstance(scenario["robot"], str)
    _validator("robot").validate(robot)
    _validator("scenario").validate(scenario)
    inline = dict(scenario, robot=robot)
    _validator("scenario").validate(inline)
    without = {k: v for k, v in scenario.items() if k != "robot"}  # default: ur5.yaml
    _validator("scenario").validate(without)


def _robot_mutants():
    raw = yaml.safe_load(DEFAULT_ROBOT.read_text())

    def mutant(path, value):
        out = copy.deepcopy(raw)
        node = out
        for p in path[:-1]:
            node = node[p]
        node[path[-1]] = value
        return out

    yield "wrong unit", mutant(("physics", "timestep", "unit"), "ms")
    yield "unknown key", mutant(("links", 0, "colour"), "red")
    yield "unknown key in a quantity", mutant(("links", 0, "mass", "tolerance"), 0.1)
    yield "bare number for a quantity", mutant(("links", 0, "mass"), 3.7)
    yield "wrong list length", mutant(("links", 0, "com", "value"), [0.0, 0.1])
    yield "text for a number", mutant(("links", 1, "mass", "value"), "heavy")
    yield "unknown integrator", mutant(("physics", "integrator"), "Verlet")
    yield "five links", mutant(("links",), raw["links"][:5])


@pytest.mark.parametrize("case", list(_robot_mutants()), ids=lambda c: c[0])
def test_what_the_loader_rejects_the_schema_rejects(case):
    _, raw = case
    with pytest.raises(ConfigError):
        load_robot(data=raw)
    assert not _validator("robot").is_valid(raw)


def test_cli_schema_prints_or_writes_it(tmp_path, capsys):
    assert main(["schema", "robot"]) == 0
    assert capsys.readouterr().out == schema_text("robot")
    out = tmp_path / "s.json"
    assert main(["schema", "scenario", "--out", str(out)]) == 0
    assert out.read_text() == schema_text("scenario")
