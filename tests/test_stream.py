"""A run streamed to results.h5 (:mod:`ur5_hd.stream`): the stored rows are the in-memory
loop's, the accumulated metrics are :func:`ur5_hd.metrics.compute`'s on the whole arrays,
decimation keeps every n-th period, and the run folder readers read it."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ur5_hd import checkpoint as cp
from ur5_hd import metrics as mm
from ur5_hd import stream
from ur5_hd.cli import main
from ur5_hd.config import load_scenario
from ur5_hd.control.design import design
from ur5_hd.errors import OutputExistsError
from ur5_hd.pipeline import inputs, run_folder
from ur5_hd.simulation import simulate


def _close(a, b, path=""):
    """Nested metrics dicts equal, numbers to 1e-12 relative."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert b == pytest.approx(a, rel=1e-12, abs=1e-300), path
    else:
        assert a == b, path


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """The default scenario's design, its in-memory run and the same run streamed in
    pieces of an odd length (the loop resumed mid-lap)."""
    config = load_scenario().config
    inp = inputs(config)
    g = inp.gravity_used
    des = design(config, inp.trajectory, inp.J, g.tau_g, tau_g_rates=g.rates,
                 transmission_maps=inp.transmission_maps)
    results, loop = simulate(config, des)
    path = tmp_path_factory.mktemp("stream") / "results.h5"
    streamed = stream.simulate_streamed(config, des, path, chunk=777)
    return config, des, results, loop, path, streamed


def test_streamed_rows_are_the_in_memory_runs(short):
    config, des, results, loop, path, streamed = short
    got = stream.read_results(path)
    assert streamed.n == loop.n == len(got["t"]) == streamed.rows
    assert set(got) == set(results)
    for k, a in results.items():         # the same loop, piece by piece: bit for bit
        np.testing.assert_array_equal(got[k], a, err_msg=k)


def test_accumulated_metrics_equal_compute_on_the_whole_arrays(short):
    config, des, results, loop, path, streamed = short
    got = stream.read_results(path)
    m, window, why = streamed.accumulator.metrics(config)
    t_end = float(got["t"][-1])
    w2, why2 = mm.steady_state_window(config, t_end)
    assert (window, why) == (w2, why2)
    ref = mm.compute(got, config.robot, None if why2 else (w2["start"], w2["end"]),
                     lap_s=mm.lap_duration(config))
    _close(ref, m)
    # and the in-memory run's figures (today's path) to 1e-12
    _close(mm.compute(results, config.robot, None if why2 else (w2["start"], w2["end"]),
                      lap_s=mm.lap_duration(config)), m)


def test_results_every_keeps_every_nth_period(short, tmp_path):
    config, des, results, loop, path, streamed = short
    every = 7
    cfg = load_scenario(None, [f"output.results_every={every}"]).config
    s = stream.simulate_streamed(cfg, des, tmp_path / "r.h5", chunk=500)
    got = stream.read_results(tmp_path / "r.h5")
    full = stream.read_results(path)
    assert s.rows == len(range(0, loop.n, every))
    for k in full:
        np.testing.assert_array_equal(got[k], full[k][::every], err_msg=k)
    # the metrics still see every period
    _close(streamed.accumulator.metrics(config)[0], s.accumulator.metrics(cfg)[0])


def _fake(n, period, rng):
    """Results rows of a run of ``n`` periods with a response that grows."""
    t = np.arange(n) * period
    grow = (1 + t / 5.0)[:, None]
    rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    rot[:, 0, 1] = 1e-3 * rng.standard_normal(n)
    return {"t": t, "q": 1e-3 * grow * rng.standard_normal((n, 6)), "q_des": np.zeros((n, 6)),
            "dq": rng.standard_normal((n, 6)), "dq_w": grow * rng.standard_normal((n, 6)),
            "tau_w": rng.standard_normal((n, 6)), "tau_spring": rng.standard_normal((n, 6)),
            "ee_pos": 1e-3 * grow * rng.standard_normal((n, 3)), "ee_pos_des": np.zeros((n, 3)),
            "ee_rot": rot, "ee_rot_des": np.broadcast_to(np.eye(3), (n, 3, 3)).copy()}


@pytest.mark.parametrize("laps, chunk", [(14, 3000), (14, 10_000), (20, 4321)])
def test_growth_windows_accumulate_to_the_whole_arrays(laps, chunk):
    """Long enough for the growth check (steady state >= two windows); windows that end on
    a piece's boundary, a last window that is shorter or ends exactly at the run's end."""
    config = load_scenario(None, [f"trajectory.laps={laps}"]).config
    period = config.control_period
    from ur5_hd.trajectory import sample_count

    n = sample_count(config.trajectory)
    r = _fake(n, period, np.random.default_rng(laps))
    acc = stream.Accumulator(mm.steady_state_start(config), mm.lap_duration(config))
    for k0 in range(0, n, chunk):
        acc.add({k: v[k0:k0 + chunk] for k, v in r.items()})
    m, window, why = acc.metrics(config)
    assert why is None
    ref = mm.compute(r, config.robot, (window["start"], window["end"]),
                     lap_s=mm.lap_duration(config))
    assert ref["growth"]["check"] is not None and ref["growth"]["flagged"]
    _close(ref, m)


def _h5_equal(a, b):
    ra, rb = stream.read_results(a), stream.read_results(b)
    assert set(ra) == set(rb)
    for k in ra:
        assert ra[k].shape == rb[k].shape and np.array_equal(ra[k], rb[k]), k


def _metrics_equal(a, b):
    """metrics.json equal but for the wall-clock figures (a resumed run's loop ran twice)."""
    ma, mb = (json.loads((p / "metrics.json").read_text()) for p in (a, b))
    for m in (ma, mb):
        for k in ("loop_wall_s", "real_time_factor"):
            m["timing"].pop(k)
    assert ma == mb


@pytest.mark.parametrize("accuracy", ["fast", "converged"])
def test_interrupted_run_resumes_bit_for_bit(accuracy, tmp_path, monkeypatch):
    """Interrupted (KeyboardInterrupt, as Ctrl-C raises it) right after its second
    checkpoint: the folder is not there, its resumable stage says where it stopped, and
    --resume gives results.h5 and metrics.json of the uninterrupted run."""
    monkeypatch.setattr(stream, "CHUNK_PERIODS", 1000)
    sets = ["trajectory.laps=4", "simulation.checkpoint_every=2",
            f"simulation.accuracy={accuracy}"]
    whole = run_folder(load_scenario(None, sets), tmp_path / "whole", quiet=True)
    assert not cp.partial_dir(whole).parent.exists()
    assert not (whole / cp.CHECKPOINT).exists() and not (whole / cp.MARKER).exists()

    seen = []

    def interrupt(k):
        seen.append(k)
        if len(seen) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(stream, "checkpoint_hook", interrupt)
    out = tmp_path / "run"
    assert main(["simulate", "--no-plots", "--quiet", "--out", str(out)]
                + [x for s in sets for x in ("--set", s)]) == 130
    assert not out.exists()
    stage = cp.partial_dir(out)
    assert "t = 4 s" in (stage / cp.MARKER).read_text()
    monkeypatch.setattr(stream, "checkpoint_hook", None)
    # starting it again would lose the interrupted run: only with --overwrite
    with pytest.raises(OutputExistsError, match="--resume"):
        run_folder(load_scenario(None, sets), out, quiet=True)
    assert main(["simulate", "--no-plots", "--quiet", "--resume", str(out)]) == 0
    assert not stage.parent.exists() and not (out / cp.MARKER).exists()
    _h5_equal(whole / "results.h5", out / "results.h5")
    _metrics_equal(whole, out)
    assert (whole / "config.yaml").read_text() == (out / "config.yaml").read_text()


def test_resume_without_an_interrupted_run_is_a_one_line_error(tmp_path, capsys):
    assert main(["simulate", "--resume", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no interrupted run" in err
    assert main(["simulate", "--resume", str(tmp_path / "none"), "--set", "a=b"]) == 2
    assert "--resume" in capsys.readouterr().err


def test_digital_controller_streams_its_readings_and_estimates(tmp_path):
    """Encoders, estimator and delay: the streamed rows (readings and speed estimates
    included) and the sensors' figures are the in-memory run's."""
    config = load_scenario(None, ["control.sensors=realistic", "control.delay_samples=1",
                                  "trajectory.laps=0.5", "control.check_points=2"]).config
    inp = inputs(config)
    g = inp.gravity_used
    des = design(config, inp.trajectory, inp.J, g.tau_g, tau_g_rates=g.rates,
                 transmission_maps=inp.transmission_maps)
    results, loop = simulate(config, des)
    s = stream.simulate_streamed(config, des, tmp_path / "r.h5", chunk=333)
    got = stream.read_results(tmp_path / "r.h5")
    assert set(got) == set(results) and "dq_est" in got
    for k, a in results.items():
        np.testing.assert_array_equal(got[k], a, err_msg=k)
    assert s.sensors == loop.sensors
    assert np.array_equal(s.saturated, loop.saturated)


def test_killed_run_resumes_bit_for_bit(tmp_path):
    """SIGKILL (nothing runs on the way out) after a checkpoint, then --resume in a new
    process: the run of an uninterrupted process."""
    import os
    import signal
    import subprocess
    import sys
    import time

    sets = ["--set", "trajectory.laps=3", "--set", "simulation.checkpoint_every=2",
            "--set", "simulation.accuracy=fast"]
    cmd = [sys.executable, "-m", "ur5_hd.cli", "simulate", "--no-plots", "--quiet"]
    env = {**os.environ, "MUJOCO_GL": "disable"}
    whole, out = tmp_path / "whole", tmp_path / "run"
    assert subprocess.run(cmd + ["--out", str(whole)] + sets, env=env).returncode == 0
    p = subprocess.Popen(cmd + ["--out", str(out)] + sets, env=env)
    marker = cp.partial_dir(out) / cp.MARKER
    t0 = time.monotonic()
    while not marker.is_file() and p.poll() is None and time.monotonic() - t0 < 300:
        time.sleep(0.05)
    p.send_signal(signal.SIGKILL)
    p.wait()
    if not marker.is_file():
        pytest.skip("the run ended before its first checkpoint")
    assert not out.exists()
    assert subprocess.run(cmd + ["--resume", str(out)], env=env).returncode == 0
    _h5_equal(whole / "results.h5", out / "results.h5")
    _metrics_equal(whole, out)
