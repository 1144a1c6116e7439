"""The command line under hostile conditions: --overwrite never deletes a folder ur5-hd did
not write, OS errors and bad output paths are one error line (checked before computing), a
bad MUJOCO_GL breaks only rendering, config errors point at their origin (file or --set),
identify's experiments share a folder, the viewer on a dead display, the session cache.

"Before computing" is checked by replacing the expensive step with a function that fails the
test if it is called."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import conftest
from make_fake_run import write_fake_run
from ur5_hd import cache, io
from ur5_hd.cli import main
from ur5_hd.config import CONFIG_DIR, load_robot, load_scenario
from ur5_hd.errors import ConfigError, OutputExistsError
from ur5_hd.outputs import gl

SHORT_IK = ["--set", "trajectory.laps=0.25"]
SHORT_INERTIA = ["--set", "identification.measure_time=0.05",
                 "--set", "identification.measure_window=0.05"]


def _boom(*args, **kwargs):
    raise AssertionError("computed although the output folder was unusable")


def _user_folder(path: Path) -> Path:
    """A folder the user made: a thesis and a sub-folder with data."""
    (path / "sub").mkdir(parents=True)
    (path / "thesis.tex").write_text("\\documentclass{article}\n")
    (path / "sub" / "data.csv").write_text("1,2,3\n")
    return path


def _intact(path: Path) -> bool:
    return ((path / "thesis.tex").read_text().startswith("\\documentclass")
            and (path / "sub" / "data.csv").read_text() == "1,2,3\n")


def _env(**changes) -> dict:
    """This environment without a display, with ``changes`` (None removes a variable)."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    for k, v in changes.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    return env


def _cli(args, cwd, **env) -> subprocess.CompletedProcess:
    return conftest.no_mujoco_warning(subprocess.run(
        [sys.executable, "-m", "ur5_hd.cli", *args], cwd=cwd, env=_env(**env),
        capture_output=True, text=True, timeout=300))


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return write_fake_run(tmp_path_factory.mktemp("fake") / "run")


# ---- the marker: --overwrite deletes only ur5-hd folders -------------------------------

def test_overwrite_refuses_a_user_folder(tmp_path):
    user = _user_folder(tmp_path / "ow")
    with pytest.raises(OutputExistsError, match="not an ur5-hd output folder; refusing"):
        io.prepare_output_dir(user, overwrite=True)
    with pytest.raises(OutputExistsError, match="not an ur5-hd output folder"):
        io.replace_output_dir(io.make_temp_output_dir(user, "run"), user, overwrite=True)
    with pytest.raises(OutputExistsError, match="not an ur5-hd output folder"):
        io.check_output_dir(user, overwrite=True)
    assert _intact(user)
    afile = tmp_path / "notes.txt"
    afile.write_text("mine")
    with pytest.raises(OutputExistsError, match="refusing"):
        io.prepare_output_dir(afile, overwrite=True)
    assert afile.read_text() == "mine"
    # a symlink to an ur5-hd folder is not that folder: neither it nor its target is deleted
    real = io.prepare_output_dir(tmp_path / "real", overwrite=False, kind="ik")
    (tmp_path / "link").symlink_to(real)
    with pytest.raises(OutputExistsError, match="refusing"):
        io.prepare_output_dir(tmp_path / "link", overwrite=True)
    assert io.output_kind(real) == "ik"


def test_overwrite_replaces_a_marked_folder(tmp_path):
    out = io.prepare_output_dir(tmp_path / "a" / "b", overwrite=False, kind="ik")
    assert (out / io.MARKER).is_file() and io.output_kind(out) == "ik"
    (out / "old.npz").write_text("stale")
    with pytest.raises(OutputExistsError, match="--overwrite"):
        io.prepare_output_dir(out, overwrite=False)
    io.prepare_output_dir(out, overwrite=True, kind="ik")
    assert sorted(p.name for p in out.iterdir()) == [io.MARKER]
    tmp = io.make_temp_output_dir(out, "run")
    (tmp / "results.npz").write_text("new")
    io.replace_output_dir(tmp, out, overwrite=True)
    assert io.output_kind(out) == "run" and (out / "results.npz").read_text() == "new"
    assert not tmp.exists()


def test_cli_ik_and_simulate_refuse_a_user_folder_before_computing(tmp_path, monkeypatch,
                                                                   capsys):
    from ur5_hd import ik, pipeline

    user = _user_folder(tmp_path / "ow")
    monkeypatch.setattr(ik, "solve_trajectory", _boom)
    monkeypatch.setattr(pipeline, "inputs", _boom)
    for cmd in (["ik"], ["simulate", "--no-plots"]):
        assert main(cmd + ["--quiet", "--out", str(user), "--overwrite"]) == 2
        err = capsys.readouterr().err
        assert f"error: '{user}' is not an ur5-hd output folder; refusing to delete it" in err
        assert _intact(user)


def test_cli_ik_writes_a_marked_timestamped_folder_and_reruns_into_it(tmp_path, monkeypatch,
                                                                       capsys):
    from ur5_hd import ik

    monkeypatch.chdir(tmp_path)
    assert main(["ik", "--quiet"] + SHORT_IK) == 0
    (out,) = (tmp_path / "runs").iterdir()
    assert re.fullmatch(r"ik-default-\d{8}T\d{6}Z", out.name)
    assert io.output_kind(out) == "ik" and (out / "trajectory.npz").is_file()
    capsys.readouterr()
    monkeypatch.setattr(ik, "solve_trajectory", _boom)
    assert main(["ik", "--quiet", "--out", str(out)] + SHORT_IK) == 2  # exists: no solving
    assert "pass --overwrite" in capsys.readouterr().err
    monkeypatch.undo()
    assert main(["ik", "--quiet", "--out", str(out), "--overwrite"] + SHORT_IK) == 0
    assert io.output_kind(out) == "ik" and (out / "trajectory.npz").is_file()


# ---- OS errors: one line, checked before computing ----------------------------------

def test_output_under_a_file_fails_before_computing(tmp_path, monkeypatch, capsys):
    from ur5_hd import ik, pipeline
    from ur5_hd.identification import inertia

    afile = tmp_path / "o.txt"
    afile.write_text("x")
    monkeypatch.setattr(ik, "solve_trajectory", _boom)
    monkeypatch.setattr(pipeline, "inputs", _boom)
    monkeypatch.setattr(inertia, "identify_inertia", _boom)
    for cmd in (["ik"], ["simulate", "--no-plots"], ["identify", "inertia"]):
        for out in (afile / "sub", afile / "sub" / "deeper"):
            assert main(cmd + ["--quiet", "--out", str(out)]) == 2
            err = capsys.readouterr().err
            assert err == f"error: cannot write '{afile}': Not a directory\n", err


def test_main_turns_os_errors_into_one_line(monkeypatch, capsys):
    import ur5_hd.cli as cli

    def denied(args):
        raise PermissionError(13, "Permission denied", "/somewhere/results.npz")

    monkeypatch.setattr(cli, "_resolve", lambda handler: denied)
    assert main(["info"]) == 2
    assert capsys.readouterr().err == ("error: cannot write '/somewhere/results.npz': "
                                       "Permission denied\n")


def test_cache_pointing_at_a_file_is_a_clear_error_before_computing(tmp_path, monkeypatch,
                                                                    capsys):
    afile = tmp_path / "cachefile"
    afile.write_text("x")
    monkeypatch.setenv("UR5_HD_CACHE", str(afile))
    with pytest.raises(cache.CacheError, match="UR5_HD_CACHE.*it is a file"):
        cache.cached("trajectory", "k", _boom)
    assert cache.cached("trajectory", "k", lambda: {"a": [1.0]}, enabled=False)[1] is False
    assert main(["ik", "--quiet", "--out", str(tmp_path / "ik")] + SHORT_IK) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: cache folder") and err.count("\n") == 1
    assert "--no-cache" in err and not (tmp_path / "ik").exists()


# ---- MUJOCO_GL matters only where rendering happens ---------------------------------

def test_importing_the_package_leaves_the_environment_alone(tmp_path):
    code = ("import os; before = dict(os.environ); import ur5_hd, ur5_hd.cli, "
            "ur5_hd.outputs.video; assert dict(os.environ) == before, 'environ changed'; "
            "print('ok')")
    for value in (None, "bogus", "egl", "osmesa"):
        r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(MUJOCO_GL=value),
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0 and r.stdout == "ok\n", (value, r.stderr)


def test_mujoco_renderer_in_user_code_chooses_the_backend_when_used(tmp_path):
    """After ``import ur5_hd`` (mujoco imported with OpenGL off), a plain mujoco.Renderer
    still renders headless; with a bad MUJOCO_GL it is a GLError at that point."""
    code = ("import ur5_hd, mujoco\n"
            "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><light pos=\"0 0 3\"/>"
            "<geom size=\".5\" rgba=\"1 0 0 1\"/></worldbody></mujoco>')\n"
            "d = mujoco.MjData(m)\n"
            "mujoco.mj_forward(m, d)\n"
            "with mujoco.Renderer(m, 32, 32) as r:\n"
            "    r.update_scene(d)\n"
            "    img = r.render()\n"
            "print(img.shape, int(img[16, 16, 0]) > int(img[16, 16, 2]))\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(MUJOCO_GL=None),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout == "(32, 32, 3) True\n", r.stderr  # a red sphere
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=_env(MUJOCO_GL="bogus"),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "GLError: MUJOCO_GL=bogus" in r.stderr


def test_a_bad_mujoco_gl_breaks_only_rendering(tmp_path, run_dir):
    for value in ("bogus", "disable", "glfw"):  # glfw: no display in _env
        r = _cli(["--help"], tmp_path, MUJOCO_GL=value)
        assert r.returncode == 0 and "simulate" in r.stdout, r.stderr
        r = _cli(["info"], tmp_path, MUJOCO_GL=value)
        assert r.returncode == 0 and "natural frequencies" in r.stdout, r.stderr
        r = _cli(["render", "--run", str(run_dir), "--quiet"], tmp_path, MUJOCO_GL=value)
        assert r.returncode == 2 and r.stderr.startswith(f"error: MUJOCO_GL={value}"), r.stderr
        assert r.stderr.count("\n") == 1 and "unset MUJOCO_GL" in r.stderr
        assert not (run_dir / "video.mp4").exists()
        # simulate --video: refused before anything is computed or written
        out = tmp_path / f"sim-{value}"
        r = _cli(["simulate", "--video", "--quiet", "--out", str(out)], tmp_path,
                 MUJOCO_GL=value)
        assert r.returncode == 2 and r.stderr.startswith(f"error: MUJOCO_GL={value}"), r.stderr
        assert not out.exists()
    if not gl._can_load(gl.OSMESA_LIBS):  # MUJOCO_GL=osmesa on a machine without libOSMesa
        r = _cli(["render", "--run", str(run_dir), "--quiet"], tmp_path, MUJOCO_GL="osmesa")
        assert r.returncode == 2 and r.stderr.count("\n") == 1 and "OSMesa" in r.stderr


def test_simulate_without_rendering_ignores_a_bad_mujoco_gl(tmp_path):
    """A short real run in a subprocess with MUJOCO_GL=bogus: written, marked, and
    replaceable with --overwrite (it is ur5-hd's)."""
    out = tmp_path / "sim"
    args = ["simulate", "--no-plots", "--quiet", "--out", str(out)] + SHORT_IK
    r = _cli(args, tmp_path, MUJOCO_GL="bogus")
    assert r.returncode == 0, r.stderr
    assert io.output_kind(out) == "run" and (out / "results.h5").is_file()
    (out / "stale.txt").write_text("from the first run")
    r = _cli(args + ["--overwrite"], tmp_path, MUJOCO_GL="bogus")
    assert r.returncode == 0, r.stderr
    assert io.output_kind(out) == "run" and not (out / "stale.txt").exists()


# ---- identify: one folder for both experiments -------------------------------------

def test_identify_experiments_share_their_folder(tmp_path, monkeypatch, capsys):
    from ur5_hd.identification import gravity, inertia

    out = tmp_path / "ident"
    base = ["--quiet", "--out", str(out)] + SHORT_IK + SHORT_INERTIA
    assert main(["identify", "inertia"] + base) == 0
    csv = (out / "inertia.csv").read_bytes()
    assert main(["identify", "gravity"] + base) == 0
    assert io.output_kind(out) == "identify"
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [io.MARKER, "inertia.csv", "inertia.npz", "gravity.npz"])
    assert (out / "inertia.csv").read_bytes() == csv
    capsys.readouterr()
    monkeypatch.setattr(inertia, "identify_inertia", _boom)
    monkeypatch.setattr(gravity, "identify_gravity", _boom)
    for exp, first in (("inertia", "inertia.csv"), ("gravity", "gravity.npz")):
        assert main(["identify", exp] + base) == 2  # its files exist: refused before computing
        assert f"'{out / first}' exists; pass --overwrite" in capsys.readouterr().err
    monkeypatch.undo()
    (out / "inertia.csv").write_text("stale")
    gravity_before = (out / "gravity.npz").read_bytes()
    assert main(["identify", "inertia", "--overwrite"] + base) == 0
    assert (out / "inertia.csv").read_bytes() == csv                 # replaced
    assert (out / "gravity.npz").read_bytes() == gravity_before      # the other's kept


def test_identify_refuses_other_folders(tmp_path, monkeypatch, capsys):
    from ur5_hd.identification import inertia

    monkeypatch.setattr(inertia, "identify_inertia", _boom)
    user = _user_folder(tmp_path / "user")
    run = io.prepare_output_dir(tmp_path / "run", overwrite=False, kind="run")
    for folder, what in ((user, "is not an ur5-hd output folder; refusing to write into it"),
                         (run, "is an ur5-hd run folder, not an identify folder")):
        for extra in ([], ["--overwrite"]):
            assert main(["identify", "inertia", "--quiet", "--out", str(folder)] + extra) == 2
            assert what in capsys.readouterr().err
    assert _intact(user) and sorted(p.name for p in run.iterdir()) == [io.MARKER]


def test_identify_default_folder_is_per_scenario():
    from ur5_hd.commands.identify import default_out

    assert default_out(load_scenario().config) == Path("runs") / "identify-default"


# ---- config messages -------------------------------------------------------------

def test_set_errors_name_the_set_item_file_errors_the_file(tmp_path):
    with pytest.raises(ConfigError) as exc:
        load_scenario(overrides=["trajectory.laps=abc"])
    msg = str(exc.value)
    assert "from --set trajectory.laps=abc" in msg and "default.yaml" not in msg
    with pytest.raises(ConfigError, match="from --set trajectory.nokey=1"):
        load_scenario(overrides=["trajectory.nokey=1"])
    raw = yaml.safe_load((CONFIG_DIR / "default.yaml").read_text())
    raw["robot"] = str(CONFIG_DIR / "ur5.yaml")
    raw["trajectory"]["laps"]["value"] = "abc"
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    assert f"in {path}" in str(exc.value) and "--set" not in str(exc.value)
    # the file's error is still the file's when an unrelated key is --set
    with pytest.raises(ConfigError, match=f"in {re.escape(str(path))}"):
        load_scenario(path, ["simulation.steady_state_after_laps=1.0"])


def test_set_values_read_as_text_by_yaml_are_numbers_for_numeric_fields(tmp_path):
    r = [1e9, 2e9, 1e9, 1e9, 3e-4, 1e9]
    sc = load_scenario(overrides=["control.lqr_r=[1e9, 2e9, 1e9, 1e9, 3e-4, 1e9]",
                                  "name=1e9"])
    assert sc.config.control.lqr_r == tuple(r)
    assert sc.config.name == "1e9"              # a string field keeps the text
    assert yaml.safe_load(yaml.safe_dump(sc.resolved))["control"]["lqr_r"]["value"] == r
    raw = yaml.safe_load((CONFIG_DIR / "default.yaml").read_text())
    raw["robot"] = str(CONFIG_DIR / "ur5.yaml")
    raw["trajectory"]["laps"]["value"] = "2e0"   # what YAML makes of an unquoted 2e0
    path = tmp_path / "text.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="signed exponent"):  # files stay strict
        load_scenario(path)


def test_model_accepts_a_scenario_file_and_load_robot_names_it(tmp_path, capsys):
    a, b = tmp_path / "a.xml", tmp_path / "b.xml"
    assert main(["model", "--config", str(CONFIG_DIR / "default.yaml"), "--out", str(a)]) == 0
    assert "scenario file" in capsys.readouterr().err
    assert main(["model", "--out", str(b)]) == 0
    assert a.read_text() == b.read_text()
    with pytest.raises(ConfigError, match="a robot YAML such as configs/ur5.yaml"):
        load_robot(CONFIG_DIR / "default.yaml")


def test_long_values_are_truncated_in_messages():
    long = {"lqr_q": [[1.0] * 4] * 6, "lqr_r": [1.0] * 6, "more": "x" * 500}
    with pytest.raises(ConfigError) as exc:
        load_scenario(overrides=[f"control.lqr_r={long}"])
    got = str(exc.value).split("got ", 1)[1].split("; allowed", 1)[0]
    assert len(got) <= 80 and got.endswith("...")
    assert "got 3;" in str(ConfigError("k", 3, "x"))  # short values untouched


def test_a_minimal_scenario_names_the_robot_key_and_the_sections(tmp_path):
    path = tmp_path / "x.yaml"
    path.write_text("name: x\n")
    with pytest.raises(ConfigError) as exc:
        load_scenario(path)
    msg = str(exc.value)
    assert msg.startswith("config key 'robot'") and "config file" not in msg
    for section in ("trajectory", "ik", "identification", "control", "simulation"):
        assert f"'{section}'" in msg


def test_render_size_is_reported_as_given(run_dir, capsys):
    assert main(["render", "--run", str(run_dir), "--size", "0x0", "--quiet"]) == 2
    assert "got '0x0'" in capsys.readouterr().err


# ---- the viewer on a display that is not there -----------------------------------

def test_view_on_a_dead_display_is_one_error_line(tmp_path, run_dir):
    r = _cli(["view", "--run", str(run_dir)], tmp_path, DISPLAY=":4242")
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("error: the interactive viewer")
    assert "ur5-hd render" in r.stderr and "Traceback" not in r.stderr


# ---- the test session's own cache ----------------------------------------------------

def test_the_session_does_not_touch_the_user_cache():
    assert os.environ["UR5_HD_CACHE"] == conftest.SESSION_CACHE
    assert cache.cache_dir() == Path(conftest.SESSION_CACHE)
    assert Path(conftest.SESSION_CACHE).is_dir()
