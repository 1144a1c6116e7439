"""The ``ur5-hd model`` and ``ur5-hd info`` commands, run as a user runs them (subprocess):
regeneration and the up-to-date check of models/ur5.xml, the info printout, and bad configs
or ``--set`` overrides giving exit status 2 with one ``error:`` line and no traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from test_config import BAD, write_bad
from ur5_hd.config import DEFAULT_SCENARIO
from ur5_hd.model import REPO_MODEL

REPO = REPO_MODEL.parent.parent


def run(*args: str) -> subprocess.CompletedProcess:
    from conftest import no_mujoco_warning

    return no_mujoco_warning(subprocess.run([sys.executable, "-m", "ur5_hd.cli", *args],
                                            capture_output=True, text=True, cwd=REPO,
                                            timeout=120))


def run_inprocess(capsys, *args: str) -> subprocess.CompletedProcess:
    """``ur5-hd ARGS`` through :func:`ur5_hd.cli.main` (what the console script calls)."""
    from ur5_hd.cli import main

    code = main(list(args))
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, cap.out, cap.err)


def assert_clean_error(res: subprocess.CompletedProcess, *words: str) -> None:
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.stderr + res.stdout
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_model_check_and_regenerate(tmp_path):
    res = run("model", "--check")
    assert res.returncode == 0, res.stdout + res.stderr
    out = tmp_path / "ur5.xml"
    res = run("model", "--out", str(out))
    assert res.returncode == 0 and out.read_text() == REPO_MODEL.read_text()
    out.write_text(out.read_text().replace('mass="8.393"', 'mass="8.4"'))
    res = run("model", "--check", "--out", str(out))
    assert_clean_error(res, "out of date", "ur5-hd model")     # an error: exit 2
    assert res.stdout == ""


def test_info_prints_masses_and_frequencies():
    res = run("info")
    assert res.returncode == 0, res.stderr
    total = sum([3.7, 8.393, 2.33, 1.1219, 1.1219, 0.1879])  # seed Table 1
    assert f"total {total:.4f} kg" in res.stdout
    assert "natural frequencies at home [Hz]" in res.stdout
    assert "wrist-3 spring against link 6's own inertia" in res.stdout


# one subprocess per kind is slow (~0.4 s): every kind runs through cli.main in-process (same
# code path: main() is the console script), a representative set as a real subprocess
SUBPROCESS_KINDS = {"unknown key", "wrong type", "wrong unit", "non-SPD inertia", "T2 <= T1",
                    "wrong list length", "unknown gear", "missing key"}


@pytest.mark.parametrize("case", BAD, ids=[c[0] for c in BAD])
def test_bad_robot_config_through_model_command(tmp_path, capsys, case):
    kind, path, value, key, _, allowed = case
    bad = write_bad(tmp_path, path, value)
    args = ("model", "--config", str(bad), "--out", str(tmp_path / "x.xml"))
    res = run(*args) if kind in SUBPROCESS_KINDS else run_inprocess(capsys, *args)
    assert_clean_error(res, f"'{key}'", allowed)
    assert not (tmp_path / "x.xml").exists()


def test_bad_robot_through_info_scenario(tmp_path):
    bad = write_bad(tmp_path, ("gears", "HFUS-14", "T2", "value"), 1.5)
    scenario = yaml.safe_load(DEFAULT_SCENARIO.read_text())
    scenario["robot"] = str(bad)
    sc = tmp_path / "scenario.yaml"
    sc.write_text(yaml.safe_dump(scenario, sort_keys=False))
    assert_clean_error(run("info", "--config", str(sc)), "'robot.gears.HFUS-14.T2.value'",
                       "> T1")


@pytest.mark.parametrize("text, words", [
    ("dh: [0.1, 0.2\nlinks: {", ["valid YAML"]),
    ("- 1\n- 2\n", ["mapping at top level"]),
])
def test_broken_yaml_files(tmp_path, capsys, text, words):
    f = tmp_path / "broken.yaml"
    f.write_text(text)
    assert_clean_error(run("model", "--config", str(f), "--out", str(tmp_path / "x.xml")), *words)
    assert_clean_error(run_inprocess(capsys, "info", "--config", str(f)), *words)


def test_missing_file(tmp_path, capsys):
    missing = tmp_path / "nope.yaml"
    assert_clean_error(run("model", "--config", str(missing)), "readable file", str(missing))
    assert_clean_error(run_inprocess(capsys, "info", "--config", str(missing)), "readable file")


@pytest.mark.parametrize("override, words", [
    ("robot.physics.timestep=-1", ["'robot.physics.timestep.value'", "-1", "> 0"]),
    ("robot.links.0.mass=abc", ["'robot.links[0].mass.value'", "'abc'", "a number"]),
    ("robot.links.9.mass=1", ["'robot.links.9'", "an index 0..5"]),
    ("nosuch.key=1", ["'nosuch'", "an existing key"]),
    ("robot.physics.integrator=Verlet", ["'robot.physics.integrator'", "'Verlet'"]),
    ("robot.gears.HFUS-20.T2=5", ["'robot.gears.HFUS-20.T2.value'", "> T1"]),
    ("foo", ["'--set'", "key=value"]),
    ("robot.physics.timestep=[1", ["a YAML value"]),
])
def test_bad_set_overrides(capsys, override, words):
    subproc = override in ("robot.physics.timestep=-1", "foo")
    args = ("info", "--set", override)
    assert_clean_error(run(*args) if subproc else run_inprocess(capsys, *args), *words)
