"""report.html without a browser: the decimation keeps the envelope, the replay's arm sits
where the run's flange was, the page carries the run's data and nothing from outside, and
``ur5-hd report`` writes it (refusing to replace it without --overwrite)."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
import pytest

from make_fake_run import write_fake_run
from ur5_hd.cli import main
from ur5_hd.model import build_model
from ur5_hd.outputs import html as page
from ur5_hd.outputs import replay
from ur5_hd.outputs.run import load_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_fake_run(tmp_path_factory.mktemp("html") / "run", 3.0)


@pytest.fixture(scope="module")
def written(run_dir):
    path = page.write_html(run_dir)
    text = path.read_text()
    blob = re.search(r"<script type='application/json' id='ur5-data'>(.*?)</script>", text,
                     re.S).group(1)
    return text, json.loads(blob.replace("<\\/", "</"))


def _decode(spec) -> np.ndarray:
    assert spec["dtype"] == "f4"
    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype=np.float32)


def test_decimation_keeps_each_buckets_min_and_max():
    rng = np.random.default_rng(1)
    n, buckets = 10_007, 100
    y = np.cumsum(rng.standard_normal(n)) + 50 * (np.arange(n) == 4321)   # a spike
    k = page.decimate(n, y, buckets)
    assert np.all(np.diff(k) > 0) and k[0] == 0 and k[-1] == n - 1
    assert len(k) <= 2 * buckets + 2
    edges = np.linspace(0, n, buckets + 1).astype(int)
    for a, b in zip(edges[:-1], edges[1:]):
        kept = y[k[(k >= a) & (k < b)]]
        assert kept.max() == y[a:b].max() and kept.min() == y[a:b].min()
    assert 4321 in k
    assert np.array_equal(page.decimate(150, y[:150], buckets), np.arange(150))


def test_replay_places_the_flange_box_at_the_runs_flange(run_dir):
    run = load_run(run_dir)
    model = build_model(run.robot)
    geoms = replay.arm_geoms(model)
    names = replay.geometry(model, geoms).names
    assert {f"link{i}_box" for i in range(7)} <= set(names)
    assert {f"rotor{i}_marker" for i in range(1, 7)} <= set(names)
    geo = replay.geometry(model, geoms)
    r = run.results
    k = replay.frame_indices(r["t"])
    assert k[0] == 0 and k[-1] == len(r["t"]) - 1
    ratio = np.asarray(run.robot.gear_array("ratio"), float)
    pos, rot = replay.poses(model, geoms, r["q"][k], r["q_w"][k] / ratio)
    box = names.index("link6_box")
    # the box's offset from the flange site, both in link6's frame (the model's numbers)
    offset = model.geom("link6_box").pos - model.site("flange").pos
    for j in (0, len(k) // 2, len(k) - 1):
        verts = replay.place(geo, pos[j], rot[j])[geo.geom_of_vertex == box]
        want = r["ee_pos"][k[j]] + r["ee_rot"][k[j]] @ offset
        np.testing.assert_allclose(verts.mean(axis=0), want, atol=1e-9)
        # the box's extent along the flange's axes is the model's half-size
        local = (verts - want) @ r["ee_rot"][k[j]]
        np.testing.assert_allclose(np.abs(local), np.broadcast_to(model.geom("link6_box").size,
                                                                  local.shape), atol=1e-9)


def test_page_holds_the_runs_series(run_dir, written):
    _, data = written
    run = load_run(run_dir)
    r = run.results
    figs = {f["id"]: f for f in data["figures"]}
    assert {"joint-errors", "workspace-error", "motor-torques",
            "flexspline-torques", "link-speeds", "motor-speeds", "stiffness",
            "transmission"} <= set(figs)
    t = r["t"]
    for fid, want in (("joint-errors", (r["q_des"] - r["q"]) * 1e3),
                      ("motor-torques", r["tau_w"])):
        series = [tr for tr in figs[fid]["data"] if tr["type"] == "scatter"
                  and len(_decode(tr["x"]) if isinstance(tr["x"], dict) else tr["x"]) > 5]
        joints = [tr for tr in series if tr.get("legendgroup") is None][:6]
        assert len(joints) == 6
        for i, tr in enumerate(joints):
            x, y = _decode(tr["x"]), _decode(tr["y"])
            idx = np.searchsorted(t.astype(np.float32), x)
            np.testing.assert_allclose(t[idx], x, rtol=1e-6)
            np.testing.assert_allclose(y, want[idx, i], rtol=1e-5, atol=1e-6 * abs(want).max())
    rp = data["replay"]
    T = _decode(rp["t"])
    np.testing.assert_allclose(T[[0, -1]], t[[0, -1]], rtol=1e-6)
    assert _decode(rp["pos"]).size == len(T) * rp["geoms"] * 3
    np.testing.assert_allclose(_decode(rp["pos"]).reshape(len(T), rp["geoms"], 3)[0],
                               replay_first_poses(run), atol=1e-6)
    assert max(rp["faces"]) == len(rp["owner"]) - 1 and len(rp["faces"]) % 3 == 0
    np.testing.assert_allclose(_decode(rp["desired"]).reshape(-1, 3)[0], r["ee_pos_des"][0],
                               atol=1e-6)


def replay_first_poses(run):
    """The geoms' world positions at t = 0 from a fresh model and MjData, the arm set by
    its joints' names (the replay's frames start there)."""
    import mujoco

    model = build_model(run.robot)
    data = mujoco.MjData(model)
    r = run.results
    ratio = np.asarray(run.robot.gear_array("ratio"), float)
    for i in range(6):
        data.joint(f"motor{i + 1}").qpos[0] = r["q_w"][0, i] / ratio[i]
        data.joint(f"spring{i + 1}").qpos[0] = r["q_w"][0, i] / ratio[i] - r["q"][0, i]
    mujoco.mj_kinematics(model, data)
    return data.geom_xpos[replay.arm_geoms(model)]


def test_summary_quotes_the_metrics(run_dir, written):
    text, _ = written
    m = load_run(run_dir).metrics
    for part in ("whole_run", "steady_state"):
        v = m[part]["position_error_mm"]["max"]
        assert f"<td>{v:.4g}</td>" in text, part


def test_page_is_self_contained(written):
    text, _ = written
    import plotly.offline

    lib = plotly.offline.get_plotlyjs()
    assert text.count(lib) == 1
    rest = text.replace(lib, "")
    assert not re.findall(r"https?://", rest), "a URL outside the embedded plotly.js"
    assert not re.findall(r"""(?:src|href)\s*=\s*['"](?!video\.mp4)""", rest)
    assert len(text.encode()) < 10e6


def test_cli_report_writes_and_refuses_to_clobber(run_dir, tmp_path, capsys):
    out = tmp_path / "run"
    write_fake_run(out, 0.5)
    assert main(["report", str(out), "--quiet"]) == 0
    first = (out / "report.html").stat().st_mtime_ns
    assert main(["report", str(out)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert (out / "report.html").stat().st_mtime_ns == first
    assert main(["report", str(out), "--overwrite", "--quiet"]) == 0
    assert main(["report", str(tmp_path / "none")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: run folder")


def _sweep_rows():
    """Eight constructed rows of a sweep over a grid key and a random key, one failed."""
    from ur5_hd.sweep.expand import Run

    rng = np.random.default_rng(3)
    rows, runs = [], []
    for i in range(8):
        ff = "report" if i < 4 else "inverse_dynamics"
        k1 = float(rng.uniform(0.8, 1.2))
        row = {"index": i, "grid_point": i // 4, "sample": i % 4, "control.feedforward": ff,
               "stiffness": k1, "status": "complete", "message": "",
               "ss_pos_max_mm": float(rng.uniform(0.1, 1)), "pos_max_mm": 1.0 + i,
               "ori_max_mrad": 2.0, "motor_speed_over_max": 0.1,
               "pole_max_controlled": 0.99,
               **{f"tau_spring_over_TR_{j}": 0.1 * j for j in range(1, 7)}}
        if i == 5:
            row.update(status="diverged", message="the simulation diverged at t = 1 s",
                       ss_pos_max_mm=float("nan"), pos_max_mm=float("nan"))
        rows.append(row)
        runs.append(Run(i, i // 4, i % 4, {"control.feedforward": ff, "stiffness": k1},
                        (f"control.feedforward={ff}", f"robot.gears.HFUS-20.K1={16000 * k1}")))
    return rows, runs


def test_sweep_page_plots_every_run_against_its_keys(tmp_path):
    from ur5_hd.sweep import html as sweep_html

    rows, runs = _sweep_rows()
    path = sweep_html.write(tmp_path, rows, ["control.feedforward", "stiffness"],
                            ["control.feedforward"], runs, "demo")
    text = path.read_text()
    data = json.loads(re.search(r"id='ur5-data'>(.*?)</script>", text, re.S).group(1)
                      .replace("<\\/", "</"))
    fig = next(f for f in data["figures"] if f["id"] == "metric-ss_pos_max_mm")
    panel2 = [tr for tr in fig["data"] if tr.get("xaxis") == "x2"]
    points = {i: (x, y) for tr in panel2 if tr["name"] != "failed (status)"
              for i, x, y in zip(tr["customdata"], tr["x"], _decode(tr["y"]))}
    assert sorted(points) == [i for i in range(8) if i != 5]
    for i, (x, y) in points.items():
        assert x == rows[i]["stiffness"]
        assert y == pytest.approx(rows[i]["ss_pos_max_mm"], rel=1e-6)
    failed = [tr for tr in panel2 if tr["name"] == "failed (status)"]
    assert failed and failed[0]["customdata"] == [5]
    par = next(f for f in data["figures"] if f["id"] == "parallel")
    assert len(par["data"][0]["dimensions"][0]["values"]) == 7
    for r in runs:
        assert f"<tr id='run-{r.index}'>" in text
        assert html_escape(f"--set robot.gears.HFUS-20.K1={16000 * r.values['stiffness']}") in text
    assert "the simulation diverged at t = 1 s" in text


def html_escape(s: str) -> str:
    import html

    return html.escape(s)


def test_bode_page_keeps_every_resonance_and_notch(tmp_path):
    from ur5_hd.outputs import bode_html

    f = np.linspace(1.0, 2400.0, 9597)                      # 0.25 Hz lines
    s = 2j * np.pi * f[:, None]
    wr = 2 * np.pi * np.array([45.0, 34.0, 40.0, 94.0, 208.0, 1092.0])
    wa = 0.7 * wr
    H_link = 1.0 / (s**2 + 2 * 0.005 * wr * s + wr**2)     # a sharp resonance per joint
    H_motor = H_link * (s**2 + 2 * 0.002 * wa * s + wa**2) / wa**2   # and a notch
    z = dict(freq_hz=f, H_link_sim=H_link, H_link_model=H_link * 1.01, H_motor_sim=H_motor,
             H_motor_model=H_motor, H_link_coupled=H_link, H_motor_coupled=H_motor)
    np.savez(tmp_path / "frequency.npz", **z)
    (tmp_path / "frequency.json").write_text(json.dumps({"joints": [{"resonance_hz": 45.0}]}))
    path = bode_html.write_bode_html(tmp_path)
    data = json.loads(re.search(r"id='ur5-data'>(.*?)</script>", path.read_text(), re.S)
                      .group(1).replace("<\\/", "</"))
    assert [fig["id"] for fig in data["figures"]] == [f"bode-{j}" for j in range(1, 7)]
    for j, fig in enumerate(data["figures"]):
        mag = [tr for tr in fig["data"] if tr.get("yaxis") is None]
        x = _decode(mag[0]["x"])
        assert len(x) < 0.5 * len(f)
        link_sim = next(tr for tr in mag if tr["name"] == "q / tau_w: simulated, others held")
        idx = np.searchsorted(f, x.astype(float) - 1e-3)
        np.testing.assert_allclose(_decode(link_sim["y"]), 20 * np.log10(abs(H_link[idx, j])),
                                   atol=1e-3)
        # the sample at the resonance peak and the one at the notch are kept
        assert np.argmax(abs(H_link[:, j])) in idx
        assert np.argmin(abs(H_motor[:, j])) in idx
