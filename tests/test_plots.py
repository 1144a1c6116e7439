"""Figures of a run: every file written, a valid PNG of the configured size, not blank, and
the plotted series are the run's data (read here straight from the npz files)."""

from __future__ import annotations

import shutil
import struct

import numpy as np
import pytest
from PIL import Image

from make_fake_run import write_fake_run
from ur5_hd.cli import main
from ur5_hd.config import load_robot
from ur5_hd.outputs.plots import (FIGURES, Style, fig_desired_joints, fig_joint_tracking,
                                  plot_run)
from ur5_hd.outputs.run import RunFolderError, load_run

SIZE, DPI = (600, 400), 50


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_fake_run(tmp_path_factory.mktemp("plots") / "run", 0.6,
                          overrides=[f"output.figure_size_px=[{SIZE[0]},{SIZE[1]}]",
                                     f"output.figure_dpi={DPI}"])


@pytest.fixture(scope="module")
def figures(run_dir):
    run = load_run(run_dir)
    style = Style(SIZE, DPI)
    return {spec.name: spec.build(run, style) for spec in FIGURES}


def _npz(run_dir, name):
    with np.load(run_dir / name) as z:
        return {k: z[k] for k in z.files}


def test_every_figure_is_a_valid_nonblank_png_of_the_configured_size(run_dir):
    paths = plot_run(run_dir, quiet=True)
    assert [p.name for p in paths] == [s.name for s in FIGURES]
    assert len(paths) == 13
    for p in paths:
        raw = p.read_bytes()
        assert raw[:8] == b"\x89PNG\r\n\x1a\n", p
        assert raw[12:16] == b"IHDR"
        w, h = struct.unpack(">II", raw[16:24])
        if p.name == "table3_inertia.png":   # the configured width, the table's height
            assert w == SIZE[0] and 0.25 * SIZE[1] < h < SIZE[1], (w, h)
        else:
            assert (w, h) == SIZE, p
        img = np.asarray(Image.open(p).convert("L"), dtype=float)
        assert img.shape == (h, w)
        assert img.std() > 10, f"{p.name} looks blank"
        assert (img < 128).mean() > 0.005, f"{p.name} has almost no ink"


def _lines(ax):
    return [(ln.get_xdata(), ln.get_ydata()) for ln in ax.get_lines()]


def _hlines(ax):
    """y of horizontal lines (axhline)."""
    out = []
    for x, y in _lines(ax):
        y = np.asarray(y, dtype=float)
        if len(y) == 2 and y[0] == y[1]:
            out.append(float(y[0]))
    return sorted(out)


def test_joint_and_workspace_series_are_the_run_data(run_dir, figures):
    r = _npz(run_dir, "results.npz")
    t = r["t"]
    # Fig 17: q_des, q and 1e3 (q - q_des) per joint
    axes = figures["fig17_joint_tracking.png"].axes
    left, right = axes[0::2], axes[1::2]
    for i in range(6):
        (x0, y0), (x1, y1) = _lines(left[i])
        np.testing.assert_array_equal(x0, t)
        np.testing.assert_array_equal(y0, r["q_des"][:, i])
        np.testing.assert_array_equal(y1, r["q"][:, i])
        np.testing.assert_allclose(_lines(right[i])[0][1], 1e3 * (r["q"][:, i] - r["q_des"][:, i]),
                                   rtol=1e-12, atol=1e-12)
    # Fig 18: x, y, z over time and the x-y path
    axes = figures["fig18_workspace_motion.png"].axes
    for k in range(3):
        (_, yd), (_, ya) = _lines(axes[k])
        np.testing.assert_array_equal(yd, r["ee_pos_des"][:, k])
        np.testing.assert_array_equal(ya, r["ee_pos"][:, k])
    (xd, yd), (xa, ya) = _lines(axes[3])
    np.testing.assert_array_equal(np.column_stack([xa, ya]), r["ee_pos"][:, :2])
    np.testing.assert_array_equal(np.column_stack([xd, yd]), r["ee_pos_des"][:, :2])
    # Fig 19: error norm [mm] computed independently, window from metrics.json shaded
    ax = figures["fig19_workspace_error.png"].axes[0]
    err = 1e3 * np.sqrt(((r["ee_pos"] - r["ee_pos_des"]) ** 2).sum(axis=1))
    np.testing.assert_allclose(_lines(ax)[0][1], err, rtol=1e-12)
    import json
    w = json.loads((run_dir / "metrics.json").read_text())["steady_state_window_s"]
    window = (w["start"], w["end"])
    span = ax.patches[0]  # axvspan: a rectangle in data x, axes y
    assert (span.get_x(), span.get_x() + span.get_width()) == pytest.approx(tuple(window))
    # Fig 14: q_w_des, q_w, and q_w_des - N q_des with N from the robot config
    robot = load_robot()
    axes = figures["fig14_wave_generator.png"].axes
    for i in range(6):
        (_, yr), (_, ys) = _lines(axes[2 * i])
        np.testing.assert_array_equal(yr, r["q_w_des"][:, i])
        np.testing.assert_array_equal(ys, r["q_w"][:, i])
        np.testing.assert_allclose(_lines(axes[2 * i + 1])[0][1],
                                   r["q_w_des"][:, i] - robot.gear(i).ratio * r["q_des"][:, i],
                                   atol=1e-9)


def test_trajectory_and_gravity_series_are_the_run_data(run_dir, figures):
    tr = _npz(run_dir, "trajectory.npz")
    fig10 = figures["fig10_desired_workspace.png"]
    xs, ys, zs = fig10.axes[0].get_lines()[0].get_data_3d()
    np.testing.assert_array_equal(np.column_stack([xs, ys, zs]), tr["pos_des"])
    x2, y2 = _lines(fig10.axes[1])[0]
    np.testing.assert_array_equal(np.column_stack([x2, y2]), tr["pos_des"][:, :2])
    axes = np.array(figures["fig11_desired_joints.png"].axes).reshape(6, 3)
    for i in range(6):
        for col, key in enumerate(("q", "dq", "ddq")):
            x, y = _lines(axes[i, col])[0]
            np.testing.assert_array_equal(x, tr["t"])
            np.testing.assert_array_equal(y, tr[key][:, i])
    g = _npz(run_dir, "gravity.npz")
    axes = figures["fig15_gravity.png"].axes  # 3 x 2 grid, joints down the columns
    order = [0, 2, 4, 1, 3, 5]
    for i in range(6):
        (xm, ym), (xe, ye) = _lines(axes[order[i]])
        np.testing.assert_array_equal(xm, g["t"])
        np.testing.assert_array_equal(ym, -g["tau_hold_model"][:, i])  # tau_g = -tau_hold
        np.testing.assert_array_equal(xe, g["t_measured"])
        np.testing.assert_array_equal(ye, -g["tau_hold_measured"][:, i])


def _expected_limits(ax, peak, limits):
    """A limit within 3x of the peak is drawn as +-lines, a farther one is written in the
    panel with the peak's percentage of it."""
    drawn = sorted(x for v in limits if v <= 3 * peak for x in (v, -v))
    assert _hlines(ax) == pytest.approx(drawn)
    note = " ".join(t.get_text() for t in ax.texts)
    for v in limits:
        if v > 3 * peak:
            assert f"{v:.3g} Nm" in note or f"{v:.3g} rad/s" in note
            assert f"{100 * peak / v:.2g} %" in note
    if all(v <= 3 * peak for v in limits):
        assert not ax.texts


def test_torques_and_limits(run_dir, figures):
    r = _npz(run_dir, "results.npz")
    robot = load_robot()
    order = [0, 2, 4, 1, 3, 5]
    flex = figures["flexspline_torques.png"].axes
    motor = figures["motor_torques.png"].axes
    for i in range(6):
        g = robot.gear(i)
        ax = flex[order[i]]
        np.testing.assert_array_equal(_lines(ax)[0][1], r["tau_spring"][:, i])
        TR, TM, lim = g.repeated_peak_torque, g.momentary_peak_torque, robot.limits.torque[i]
        peak = np.abs(r["tau_spring"][:, i]).max()
        _expected_limits(ax, peak, [TR, TM, lim])
        # the y-scale is the data's own: the signal spans most of the axis
        lo, hi = ax.get_ylim()
        assert np.ptp(r["tau_spring"][:, i]) > 0.3 * (hi - lo)
        ax = motor[order[i]]
        (_, w), (_, ff), (_, fb) = _lines(ax)[:3]
        np.testing.assert_array_equal(w, r["tau_w"][:, i])
        np.testing.assert_array_equal(ff, r["tau_ff"][:, i])
        np.testing.assert_array_equal(fb, r["tau_fb"][:, i])
        N = g.ratio
        _expected_limits(ax, np.abs(r["tau_w"][:, i]).max(), [TR / N, TM / N])
        assert "tau_w" in ax.get_ylabel() and "T(s)" in flex[order[i]].get_ylabel()
    speeds = np.array(figures["speeds.png"].axes).reshape(6, 2)
    for i in range(6):
        np.testing.assert_array_equal(_lines(speeds[i, 0])[0][1], r["dq"][:, i])
        np.testing.assert_array_equal(_lines(speeds[i, 1])[0][1], r["dq_w"][:, i])
        vmax = robot.gear(i).max_input_speed_rpm * 2 * np.pi / 60
        _expected_limits(speeds[i, 1], np.abs(r["dq_w"][:, i]).max(), [vmax])
        _expected_limits(speeds[i, 0], np.abs(r["dq"][:, i]).max(), [robot.limits.speed[i]])


def test_nearly_constant_joint_is_drawn_about_its_mean():
    """Wrist 2 of the default ellipse stays at -pi/2 within microradians: its angle is drawn
    as q - mean with the mean in the y-label (no 7-digit tick labels); the others as is."""
    t = np.linspace(0, 1, 101)
    q = np.column_stack([np.sin(t + k) for k in range(6)])
    q[:, 4] = -np.pi / 2 + 1e-6 * np.sin(7 * t)
    z = np.zeros_like(q)
    fig = fig_desired_joints(t, q, z, z, Style(SIZE, DPI))
    axes = np.array(fig.axes).reshape(6, 3)
    for i in range(6):
        y = _lines(axes[i, 0])[0][1]
        if i == 4:
            np.testing.assert_allclose(y + q[:, 4].mean(), q[:, 4], rtol=0, atol=1e-15)
            assert any(f"{q[:, 4].mean():.4f}" in x.get_text() for x in axes[i, 0].texts)
        else:
            np.testing.assert_array_equal(y, q[:, i])
    fig = fig_joint_tracking(t, q, q + 1e-4, Style(SIZE, DPI))
    (_, yd), (_, ya) = _lines(fig.axes[8])
    np.testing.assert_allclose(yd + q[:, 4].mean(), q[:, 4], atol=1e-15)
    np.testing.assert_allclose(ya + q[:, 4].mean(), q[:, 4] + 1e-4, atol=1e-15)
    assert f"{q[:, 4].mean():.4f}" in fig.axes[8].get_ylabel()


def test_workspace_3d_panel_frames_the_path(run_dir, figures):
    """The 3D box is a cube around the path (not the base-to-path workspace)."""
    pos = _npz(run_dir, "trajectory.npz")["pos_des"]
    ax3 = figures["fig10_desired_workspace.png"].axes[0]
    lims = np.array([ax3.get_xlim(), ax3.get_ylim(), ax3.get_zlim()])
    spans = lims[:, 1] - lims[:, 0]
    assert spans == pytest.approx(spans[0])                       # equal scales
    assert np.all(lims[:, 0] <= pos.min(0)) and np.all(pos.max(0) <= lims[:, 1])
    assert spans[0] <= 1.3 * np.ptp(pos[:, :2], axis=0).max()     # the path fills the box


def test_inertia_table_holds_the_identification_and_table3(run_dir, figures):
    z = _npz(run_dir, "inertia.npz")
    tab = figures["table3_inertia.png"].axes[0].tables[0]
    cells = tab.get_celld()
    nrows = max(r for r, _ in cells)
    text = [[cells[r, c].get_text().get_text() for c in range(8)] for r in range(1, nrows + 1)]
    prot = z["M_kk_protocol"]
    for i in range(len(prot)):
        assert [float(x) for x in text[i][2:]] == pytest.approx(prot[i], rel=5e-3)
    rows = {row[0]: [float(x) for x in row[2:]] for row in text}
    assert rows["average"] == pytest.approx(prot.mean(axis=0), rel=5e-3)
    assert rows["least squares"] == pytest.approx(np.diag(z["M_fit"]), rel=5e-3)
    assert rows["model M_kk(q0)"] == pytest.approx(np.diag(z["M_model"]), rel=5e-3)
    import csv
    with open(run_dir / "inertia.csv") as fh:
        report = next(r for r in csv.reader(fh) if r[0] == "report")
    assert rows["seed report (Table 3 average)"] == pytest.approx([float(x) for x in report[-6:]])


def test_missing_or_partial_run_folders_are_clear_errors(run_dir, tmp_path, capsys):
    bad = tmp_path / "bad"
    shutil.copytree(run_dir, bad)
    (bad / "gravity.npz").unlink()
    with pytest.raises(RunFolderError, match="gravity.npz"):
        plot_run(bad, quiet=True)
    assert main(["plot", "--run", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "gravity.npz" in err and "Traceback" not in err

    z = _npz(run_dir, "results.npz")
    del z["tau_fb"]
    np.savez(bad / "results.npz", **z)
    with pytest.raises(RunFolderError, match="tau_fb"):
        load_run(bad)
    z["tau_fb"] = np.zeros((3, 6))
    np.savez(bad / "results.npz", **z)
    with pytest.raises(RunFolderError, match="shape"):
        load_run(bad)

    # a diverged / PARTIAL-marked run: figures and report up to the divergence, saying so;
    # the video refuses it
    from ur5_hd.outputs.report import write_report
    from ur5_hd.outputs.video import render_run

    diverged = write_fake_run(tmp_path / "div", 0.1, status="diverged")
    paths = plot_run(diverged, quiet=True)
    assert len(paths) == len(FIGURES)
    run = load_run(diverged, partial_ok=True)
    assert "diverged" in run.partial
    fig = FIGURES[6].build(run, Style(SIZE, DPI))          # fig17: results-based
    assert not any("PARTIAL" in t.get_text() for t in fig.texts)   # the banner is added by plot_run

    def red_corner(name):
        img = np.asarray(Image.open(diverged / "figures" / name).convert("RGB"), dtype=int)
        corner = img[:SIZE[1] // 20, :SIZE[0] // 3]
        return ((corner[..., 0] > 150) & (corner[..., 1] < 90) & (corner[..., 2] < 90)).sum()
    assert red_corner("fig17_joint_tracking.png") > 10        # red "PARTIAL RUN" banner
    assert red_corner("fig11_desired_joints.png") == 0        # inputs only: no banner
    text = write_report(diverged).read_text()
    assert "**Status: diverged**" in text and "**Partial run**" in text
    with pytest.raises(RunFolderError, match="diverged"):
        load_run(diverged)
    with pytest.raises(RunFolderError, match="diverged"):
        render_run(diverged, quiet=True)
    ok = write_fake_run(tmp_path / "partial", 0.1)
    (ok / "PARTIAL").write_text("diverged at t = 0.05 s\n")
    with pytest.raises(RunFolderError, match="partial"):
        load_run(ok)
    assert len(plot_run(ok, quiet=True)) == len(FIGURES)
    assert main(["plot", "--run", str(tmp_path / "nothing")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_gear_experiment_figures_draw_the_run_data(run_dir, figures):
    """fig8_stiffness: per size the TR loop's torsion [arcmin] / torque [Nm] as stored in
    stiffness.npz; transmission_error: the error [arcmin] against q_w / N [deg]."""
    arcmin = np.pi / (180 * 60)
    st = _npz(run_dir, "stiffness.npz")
    axes = figures["fig8_stiffness.png"].axes
    for row, key in enumerate(("hfus20", "hfus14")):
        x, y = _lines(axes[2 * row])[0]
        np.testing.assert_allclose(x, st[f"torsion_{key}"] / arcmin)
        np.testing.assert_allclose(y, st[f"torque_{key}"])
    tr = _npz(run_dir, "transmission.npz")
    axes = figures["transmission_error.png"].axes
    for row, key in enumerate(("hfus20", "hfus14")):
        x, y = _lines(axes[2 * row])[0]
        np.testing.assert_allclose(x, np.rad2deg(tr[f"motor_angle_{key}"] / 100.0))
        np.testing.assert_allclose(y, tr[f"error_{key}"] / arcmin)
