"""ur5-hd sweep: the spec's validation, the expansion's determinism and distributions, the
table on every backend and worker count, crashes, and an interrupted sweep resumed.

The end-to-end sweeps use a short scenario (a 1.2 s run, two gravity holds) whose runs share
one IK and identification, so that each run costs about a second."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from ur5_hd.cli import main
from ur5_hd.config import CONFIG_DIR, load_scenario
from ur5_hd.errors import ConfigError
from ur5_hd.sweep import backends, execute, expand, spec, table

SHORT = ["trajectory.laps=0.1", "identification.hold_samples=2",
         "identification.hold_start=model", "identification.hold_time=0.1"]
#: columns that are wall-clock times: they differ from run to run, nothing else may
TIMING = {"wall_s", "loop_wall_s", "real_time_factor"}


def _spec(samples=4, **extra):
    data = {"name": "t", "set": SHORT,
            "grid": {"control.feedforward": ["report", "inverse_dynamics"]},
            "random": {"control.lqr_r.0": {"distribution": "uniform", "low": 0.5, "high": 2.0,
                                           "scale": True}},
            "samples": samples, "seed": 3}
    data.update(extra)
    return data


def _write(tmp_path, data, name="spec.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def _rows(folder):
    """The table without its timing columns, NaN as None (NaN != NaN)."""
    nan = lambda v: None if isinstance(v, float) and np.isnan(v) else v  # noqa: E731
    return [{k: nan(v) for k, v in r.items() if k not in TIMING} for r in table.read_rows(folder)]


# ---- spec -------------------------------------------------------------------------------
@pytest.mark.parametrize("change, key", [
    ({"random": {"robot.payload.mass": {"distribution": "uniform", "low": 1.0}}},
     "random.robot.payload.mass"),
    ({"random": {"robot.payload.mass": {"distribution": "loguniform", "low": 0.0, "high": 1.0}}},
     "random.robot.payload.mass"),
    ({"random": {"robot.payload.mass": {"distribution": "gamma", "low": 0.0, "high": 1.0}}},
     "random.robot.payload.mass.distribution"),
    ({"random": {"robot.payload.mass": {"values": [1, 2], "mean": 1}}},
     "random.robot.payload.mass"),
    ({"samples": 0}, "spec"),
    ({"colour": "red"}, "colour"),
    ({"name": "a b"}, "name"),
])
def test_bad_spec_is_a_config_error_naming_the_key(change, key):
    data = _spec()
    data.update(change)
    with pytest.raises(ConfigError) as exc:
        spec.parse_spec(data, "s.yaml")
    assert exc.value.key == key, str(exc.value)
    assert "s.yaml" in str(exc.value)


def test_cli_bad_spec_is_one_line_exit_2(tmp_path, capsys):
    p = _write(tmp_path, _spec(grid={"control.no_such_key": [1, 2]}))
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "control.no_such_key" in err[0]
    assert not (tmp_path / "o").exists()                   # refused before any computing
    p = _write(tmp_path, _spec(grid={"control.feedforward": ["report", "psychic"]}))
    assert main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "psychic" in capsys.readouterr().err


def test_schema_describes_the_spec_and_checks_the_robustness_spec(capsys):
    import json

    import jsonschema

    assert main(["schema", "sweep"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert set(s["properties"]) == set(spec.SweepSpec.model_fields)
    v = jsonschema.Draft202012Validator(s)
    good = yaml.safe_load((CONFIG_DIR / "sweeps" / "robustness.yaml").read_text())
    v.validate(good)
    spec.parse_spec(good)
    for bad in ({**good, "colour": 1}, {**good, "samples": -1}):
        assert not v.is_valid(bad)
        with pytest.raises(ConfigError):
            spec.parse_spec(bad)


# ---- --set on list items (the keys a sweep varies) ----------------------------------------
def test_set_addresses_list_items_and_gear_names():
    c = load_scenario(None, ["control.lqr_q.3.2=7", "robot.links.2.mass=2.5",
                             "robot.gears.HFUS-20.K1=17000", "control.lqr_r.0=0.02"]).config
    base = load_scenario().config
    assert c.control.lqr_q[3][2] == 7.0 and c.control.lqr_q[3][:2] == base.control.lqr_q[3][:2]
    assert c.robot.links[2].mass == 2.5 and c.robot.links[1] == base.robot.links[1]
    assert c.robot.gears["HFUS-20"].K1 == 17000.0 and c.control.lqr_r[0] == 0.02
    with pytest.raises(ConfigError) as exc:
        load_scenario(None, ["control.lqr_q.6.0=1"])
    assert exc.value.key == "control.lqr_q.6" and "0..5" in exc.value.allowed


# ---- expansion ----------------------------------------------------------------------------
def test_expansion_is_grid_times_draws_from_the_seed():
    sp = spec.parse_spec(_spec(samples=5))
    runs = expand.expand(sp)
    assert [r.index for r in runs] == list(range(10))
    assert [r.grid_point for r in runs] == [0] * 5 + [1] * 5
    # the same draws at every grid point, reproducible, and another seed gives others
    d0 = [r.values["control.lqr_r.0"] for r in runs[:5]]
    assert d0 == [r.values["control.lqr_r.0"] for r in runs[5:]]
    assert d0 == [r.values["control.lqr_r.0"] for r in expand.expand(sp)[:5]]
    other = spec.parse_spec(_spec(samples=5, seed=4))
    assert d0 != [r.values["control.lqr_r.0"] for r in expand.expand(other)[:5]]
    # scale: the item is base x draw; the base is the default's lqr_r[0] = 0.01
    base = load_scenario().config.control.lqr_r[0]
    for r in runs:
        item = [i for i in r.overrides if i.startswith("control.lqr_r.0=")][0]
        assert float(item.split("=")[1]) == pytest.approx(base * r.values["control.lqr_r.0"],
                                                          rel=1e-15)
        assert f"control.feedforward={r.values['control.feedforward']}" in \
            [i.replace('"', "") for i in r.overrides]


@pytest.mark.parametrize("param, mean, var", [
    ({"distribution": "uniform", "low": 2.0, "high": 5.0}, 3.5, 9 / 12),
    ({"distribution": "normal", "mean": 1.0, "std": 0.3}, 1.0, 0.09),
    # ln x uniform on [ln 0.5, ln 40]: mean (b - a) / ln(b / a)
    ({"distribution": "loguniform", "low": 0.5, "high": 40.0}, 39.5 / np.log(80), None),
    ({"distribution": "lognormal", "median": 2.0, "sigma": 0.2}, 2.0 * np.exp(0.02), None),
])
def test_draws_follow_their_distribution(param, mean, var):
    """Sample mean within 5 standard errors of the distribution's mean (n = 4000)."""
    n = 4000
    x = np.array(expand.draw(spec.RandomParam(**param), n, np.random.default_rng(0)))
    se = np.sqrt(var if var is not None else x.var()) / np.sqrt(n)
    assert abs(x.mean() - mean) < 5 * se
    if "low" in param:
        assert x.min() >= param["low"] and x.max() <= param["high"]
    v = expand.draw(spec.RandomParam(values=["a", "b", "c"]), 3000, np.random.default_rng(1))
    assert all(abs(v.count(c) / 3000 - 1 / 3) < 5 * np.sqrt(2 / 9 / 3000) for c in "abc")


def test_grouped_keys_get_one_draw_each_scaled_by_its_own_base():
    data = _spec(samples=3, random={"stiffness": {
        "keys": ["robot.gears.HFUS-20.K1", "robot.gears.HFUS-14.K1"],
        "distribution": "uniform", "low": 0.8, "high": 1.2, "scale": True}})
    for r in expand.expand(spec.parse_spec(data)):
        c = load_scenario(None, list(r.overrides)).config
        f = r.values["stiffness"]
        assert c.robot.gears["HFUS-20"].K1 == pytest.approx(16000.0 * f, rel=1e-14)
        assert c.robot.gears["HFUS-14"].K1 == pytest.approx(4700.0 * f, rel=1e-14)


# ---- backends -----------------------------------------------------------------------------
def _die(code):
    os._exit(code)


def _square(x):
    return x * x


def test_process_pool_survives_a_dying_worker():
    pool = backends.ProcessPool(2)
    try:
        pool.submit("a", _square, 3)
        pool.submit("dead", _die, 7)
        pool.submit("segv", os.kill, 0, 0)       # harmless control: returns None
        for i in range(4):
            pool.submit(i, _square, i)
        got = {}
        while pool.pending():
            o = pool.next()
            got[o.key] = o
    finally:
        pool.close()
    assert got["a"].result == 9 and got["a"].crash is None
    assert got["dead"].result is None and "exit code 7" in got["dead"].crash
    assert [got[i].result for i in range(4)] == [0, 1, 4, 9]


def _crash_odd(index, overrides, scenario):
    if index % 2:
        os.kill(os.getpid(), signal.SIGSEGV)
    return {"index": index, "status": "complete", "message": "", "wall_s": 0.0,
            **execute.empty_metrics()}


def test_a_crashing_run_is_a_row_and_the_sweep_goes_on(tmp_path):
    sp = spec.parse_spec(_spec(samples=3))
    runs = expand.expand(sp)
    tab = table.Table(tmp_path, [n for n, _ in sp.parameters()])
    pool = backends.ProcessPool(2)
    try:
        n = execute.execute(runs, None, pool, tab, quiet=True, task=_crash_odd)
    finally:
        pool.close()
    rows = table.read_rows(tmp_path)
    assert n == len(runs) == len(rows) == 6
    assert [r["status"] for r in rows] == ["complete", "crashed"] * 3
    assert all("SIGSEGV" in r["message"] for r in rows[1::2])


# ---- end to end ---------------------------------------------------------------------------
@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 8-run sweep, uninterrupted, on the process pool with one worker."""
    tmp = tmp_path_factory.mktemp("sweep")
    p = _write(tmp, _spec())
    assert main(["sweep", str(p), "--out", str(tmp / "w1"), "--workers", "1", "--quiet"]) == 0
    return tmp, p, tmp / "w1"


def test_sweep_writes_the_table_figures_and_summary(reference):
    _, _, out = reference
    rows = table.read_rows(out)
    assert [r["index"] for r in rows] == list(range(8))
    assert all(r["status"] == "complete" for r in rows), [r["message"] for r in rows]
    ff = [r["control.feedforward"] for r in rows]
    assert ff == ["report"] * 4 + ["inverse_dynamics"] * 4
    # inverse dynamics tracks far better than the report scheme on every draw
    for a, b in zip(rows[:4], rows[4:]):
        assert b["pos_max_mm"] < 0.2 * a["pos_max_mm"]
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 9 and csv[0].startswith('"index","grid_point","sample"')
    assert (out / "figures" / "ss_pos_max_mm.png").is_file()
    assert (out / "figures" / "histograms.png").is_file()
    assert "## Failures" in (out / "summary.md").read_text()


def test_same_table_on_two_workers_and_on_dask(reference):
    tmp, p, out = reference
    ref = _rows(out)
    assert main(["sweep", str(p), "--out", str(tmp / "w2"), "--workers", "2", "--quiet"]) == 0
    assert _rows(tmp / "w2") == ref
    assert main(["sweep", str(p), "--out", str(tmp / "dask"), "--dask-local", "2",
                 "--quiet"]) == 0
    assert _rows(tmp / "dask") == ref


def test_existing_folder_needs_overwrite_or_resume(reference, capsys):
    tmp, p, out = reference
    assert main(["sweep", str(p), "--out", str(out), "--quiet"]) == 2
    assert "--overwrite" in capsys.readouterr().err
    other = _write(tmp, _spec(seed=9), "other.yaml")
    assert main(["sweep", str(other), "--out", str(out), "--resume", "--quiet"]) == 2
    assert "same spec" in capsys.readouterr().err


def test_interrupted_sweep_resumes_to_the_same_table(reference):
    """SIGINT after a few rows: a valid table of the finished rows, exit 130; --resume
    computes only the missing rows (the finished rows keep their wall times) and ends with
    the uninterrupted table."""
    tmp, p, ref_out = reference
    out = tmp / "interrupted"
    env = {**os.environ, "MUJOCO_GL": "egl"}
    cmd = [sys.executable, "-m", "ur5_hd.cli", "sweep", str(p), "--out", str(out),
           "--workers", "1"]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None:
        if (out / table.PARQUET).is_file() and len(table.read_rows(out)) >= 3:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    before = table.read_rows(out)
    assert 3 <= len(before) < 8, "not interrupted halfway"
    assert "--resume" in err
    res = subprocess.run(cmd + ["--resume"], env=env, capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"({8 - len(before)} computed now" in res.stdout
    after = table.read_rows(out)
    for b in before:                                    # not recomputed: same wall time
        assert after[b["index"]]["wall_s"] == b["wall_s"]
    assert _rows(out) == _rows(ref_out)


def test_unreachable_and_invalid_runs_are_rows(tmp_path):
    data = {"name": "bad", "set": SHORT,
            "grid": {"trajectory.center": [[-0.35, -0.10], [-2.0, 0.0]]},
            "random": {"robot.payload.mass": {"distribution": "normal", "mean": 0.0, "std": 1.0}},
            "samples": 2, "seed": 0}
    p = _write(tmp_path, data)
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--quiet"]) == 0
    rows = table.read_rows(tmp_path / "o")
    assert rows[0]["robot.payload.mass"] > 0 > rows[1]["robot.payload.mass"]   # seed 0
    for r in rows:
        if r["grid_point"] == 1:
            assert r["status"] in ("unreachable", "invalid"), r
        elif r["robot.payload.mass"] < 0:
            assert r["status"] == "invalid" and "robot.payload.mass" in r["message"]
        else:
            assert r["status"] == "complete", r["message"]
    assert "unreachable" in {r["status"] for r in rows}
    assert "\n" not in "".join(r["message"] for r in rows)


def _cache_worker(folder: str, key: str, rounds: int) -> int:
    """Compute-or-read one cache entry in ``folder`` ``rounds`` times; returns how many reads
    gave the exact arrays (a torn or half-written file would not)."""
    from ur5_hd.cache import cached

    os.environ["UR5_HD_CACHE"] = folder        # the worker's own setting (a forked server)
    want = np.arange(200_000, dtype=float) * 0.5
    ok = 0
    for i in range(rounds):
        arrays, _ = cached("concurrency", f"{key}-{i % 3}", lambda: {"x": want.copy()})
        ok += bool(np.array_equal(arrays["x"], want))
    return ok


def test_cache_is_safe_when_workers_compute_the_same_key_at_once(tmp_path):
    """Two pool workers fill and read the same three entries at once: every read is the
    whole result (entries are written to a temporary file and renamed into place)."""
    pool = backends.ProcessPool(2)
    try:
        for w in range(4):
            pool.submit(w, _cache_worker, str(tmp_path), "k", 30)
        got = []
        while pool.pending():
            o = pool.next()
            assert o.crash is None, o.crash
            got.append(o.result)
    finally:
        pool.close()
    assert got == [30] * 4
    assert len(list(tmp_path.glob("concurrency-*.npz"))) == 3
    assert not list(tmp_path.glob(".*.tmp"))                # no temporary file left behind
