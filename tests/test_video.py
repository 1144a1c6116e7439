"""The headless video: decodes with the expected frames, size and fps; the arm moves; the
flange marker sits where the camera projects the flange (projection computed here from the
camera pose and fovy, independently of the renderer)."""

from __future__ import annotations

import numpy as np
import imageio_ffmpeg
import mujoco
import pytest

from make_fake_run import write_fake_run
from ur5_hd.cli import main
from ur5_hd.config import load_robot
from ur5_hd.model import build_model
from ur5_hd.commands import outputs as outputs_cli
from ur5_hd.outputs import gl
from ur5_hd.outputs.run import RunFolderError
from ur5_hd.outputs.video import frame_times, render_run

FPS, W, H, DURATION = 10, 320, 240, 1.0
_BOX = build_model(load_robot()).geom("link6_box").size
RING = 1.25 * np.hypot(_BOX[0], _BOX[1])  # [m] radius of the ring around the flange


def _joint_path(duration: float, dt: float = 1e-3) -> dict:
    """A steady ramp (every frame a new pose) about a pose whose flange faces up (+z), so the
    flange is visible from above."""
    base = load_robot().home.copy()
    base[4] = np.pi / 2  # wrist 2 at +90 deg: tool z-axis up
    rate = np.array([0.6, 0.3, -0.3, 0.2, 0.2, 0.6]) / duration  # [rad/s]
    t = np.arange(int(round(duration / dt)) + 1) * dt
    zero = np.zeros((len(t), 6))
    return dict(t=t, q=base + rate * (t[:, None] - 0.5 * duration), dq=zero + rate, ddq=zero,
                d3q=zero, d4q=zero)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return write_fake_run(tmp_path_factory.mktemp("run") / "run", DURATION,
                          joint_path=_joint_path(DURATION))


def _decode(path):
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(h, w, 3).astype(int) for f in gen]


def _project(point, camera: str, width: int, height: int):
    """Pixel (u right, v down) of a world point [m] seen by a fixed camera of the model."""
    m = build_model(load_robot())
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    c = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    R = d.cam_xmat[c].reshape(3, 3)  # columns: camera x (right), y (up), z (backwards)
    p = R.T @ (np.asarray(point) - d.cam_xpos[c])
    f = 0.5 * height / np.tan(0.5 * np.deg2rad(m.cam_fovy[c]))
    return np.array([0.5 * width + f * p[0] / -p[2], 0.5 * height - f * p[1] / -p[2]])


def _magenta(frame, center=None, radius=None):
    """(count, centroid) of the magenta pixels [px] (within ``radius`` of ``center``)."""
    mask = (frame[..., 0] > 160) & (frame[..., 1] < 110) & (frame[..., 2] > 160)
    if center is not None:
        v, u = np.mgrid[:frame.shape[0], :frame.shape[1]]
        mask &= np.hypot(u - center[0], v - center[1]) < radius
    ys, xs = np.nonzero(mask)
    return mask.sum(), (np.array([xs.mean(), ys.mean()]) if len(xs) else None)


@pytest.mark.parametrize("camera", ["overview", "top"])
def test_video_decodes_and_shows_flange(run_dir, camera):
    out = render_run(run_dir, fps=FPS, size=(W, H), camera=camera, quiet=True)
    assert out == run_dir / "video.mp4"
    meta, frames = _decode(out)
    assert meta["codec"] == "h264"
    assert meta["fps"] == pytest.approx(FPS)
    assert meta["size"] == (W, H)
    times = frame_times(0.0, DURATION, FPS)
    assert len(frames) == len(times) == int(DURATION * FPS) + 1  # real time: k / fps
    r = np.load(run_dir / "results.npz")
    for k, tk in enumerate(times):
        i = int(round(tk / 1e-3))
        assert r["t"][i] == pytest.approx(tk)
        uv = _project(r["ee_pos"][i], camera, W, H)
        # the sphere on the flange: the magenta pixels well inside the ring around it
        inner = 0.5 * min(np.linalg.norm(_project(r["ee_pos"][i] + RING * r["ee_rot"][i][:, a],
                                                  camera, W, H) - uv) for a in (0, 1))
        n, centroid = _magenta(frames[k], uv, inner)
        assert n >= 4, f"frame {k}: flange marker not visible"
        assert np.linalg.norm(centroid - uv) < 3.0, (k, centroid, uv)  # [px]
    # successive frames differ, and where the arm moves (around the flange)
    for k in range(len(frames) - 1):
        diff = np.abs(frames[k + 1] - frames[k]).sum(axis=2) > 40
        assert diff.sum() > 50
        u, v = _project(r["ee_pos"][int(round(times[k] / 1e-3))], camera, W, H).astype(int)
        assert diff[max(v - 25, 0):v + 25, max(u - 25, 0):u + 25].any()
    # the corner holds the time stamp (white text on a dark box)
    assert (frames[1][2:20, 2:60] > 200).any() and (frames[1][2:20, 2:60] < 60).any()


@pytest.mark.parametrize("camera", ["overview", "top"])
def test_flange_ring_shows_when_the_tool_faces_away(tmp_path, camera):
    """Tool pointing down (the default ellipse; the fake run's sinusoids about home): the
    flange itself is hidden under the wrist, the magenta ring around it in the flange plane
    is not. Every magenta pixel lies within the ring's projected radius of the flange."""
    # about the start of the default ellipse (IK solution at (-0.2, -0.1, 0.65) m, tool down)
    base = np.array([-0.045, -2.03, 1.30, -0.835, -np.pi / 2, -0.045])
    t = np.arange(401) * 1e-3
    rate = np.array([0.5, 0.3, -0.3, 0.2, 0.0, 0.5])  # [rad/s]
    zero = np.zeros((len(t), 6))
    d = write_fake_run(tmp_path / "run", joint_path=dict(
        t=t, q=base + rate * t[:, None], dq=zero + rate, ddq=zero, d3q=zero, d4q=zero))
    r = np.load(d / "results.npz")
    assert (r["ee_rot"][:, 2, 2] < -0.5).all()          # tool z-axis points down
    _, frames = _decode(render_run(d, fps=FPS, size=(W, H), camera=camera, quiet=True))
    radius = RING
    checked = 0
    for k, frame in enumerate(frames):
        i = int(round(frame_times(0.0, 0.4, FPS)[k] / 1e-3))
        uv = _project(r["ee_pos"][i], camera, W, H)
        rim = _project(r["ee_pos"][i] + radius * r["ee_rot"][i][:, 0], camera, W, H)
        margin = 1.6 * np.linalg.norm(rim - uv)
        if not (margin < uv[0] < W - margin and margin < uv[1] < H - margin):
            continue                    # the fake path leaves the default framing
        checked += 1
        n, _ = _magenta(frame)
        assert n >= 30, f"frame {k}: ring not visible ({n} px)"
        mask = (frame[..., 0] > 160) & (frame[..., 1] < 110) & (frame[..., 2] > 160)
        ys, xs = np.nonzero(mask)
        reach = np.hypot(xs - uv[0], ys - uv[1]).max()
        assert reach < 1.6 * np.linalg.norm(rim - uv) + 3, (k, reach)
    assert checked >= 2


def test_video_respects_speed_and_size_config(tmp_path):
    d = write_fake_run(tmp_path / "run", 0.5,
                       overrides=["output.video_speed=0.5", "output.video_size_px=[160,120]",
                                  "output.video_fps=8"])
    meta, frames = _decode(render_run(d, quiet=True))
    assert meta["size"] == (160, 120) and meta["fps"] == pytest.approx(8)
    assert len(frames) == len(frame_times(0.0, 0.5, 8, 0.5)) == 9  # half speed: t_k = k / 16


def test_bad_arguments_are_errors(run_dir, capsys):
    assert main(["render", "--run", str(run_dir), "--size", "321x240"]) == 2
    assert "even" in capsys.readouterr().err
    assert main(["render", "--run", str(run_dir), "--size", "big"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["render", "--run", str(run_dir), "--camera", "nope"]) == 2
    err = capsys.readouterr().err
    assert "overview" in err and "Traceback" not in err
    with pytest.raises(RunFolderError, match="does not exist"):
        render_run(run_dir / "missing")


def test_gl_choice(monkeypatch):
    for var in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setattr(gl, "_can_load", lambda names: names[0])
    assert gl.choose().backend == "egl" and gl.os.environ["MUJOCO_GL"] == "egl"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setattr(gl, "_can_load", lambda names: None)
    choice = gl.choose()
    assert choice.backend == "osmesa" and "OSMesa" in choice.reason
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    assert gl.choose() == ("glfw", "set by the user (MUJOCO_GL)")
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setenv("DISPLAY", ":0")
    assert gl.choose().backend == "" and "MUJOCO_GL" not in gl.os.environ


def test_view_without_display_is_an_error(run_dir, monkeypatch, capsys):
    """The viewer cannot do what was asked without a display: one error line (exit 2, as
    every error) that says to use ``render``; nothing on stdout."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--run", str(run_dir)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and cap.err.count("\n") == 1
    assert cap.err.startswith("error: no display") and "ur5-hd render --run" in cap.err


def test_view_replays_the_run_poses(run_dir, monkeypatch):
    """The viewer loop (with a stand-in for mujoco.viewer) shows the run's link and motor
    angles at the replay time and draws the desired path."""
    import contextlib
    import mujoco.viewer

    seen = []

    class Viewer:
        def __init__(self, m, d):
            self.m, self.d = m, d
            self.user_scn = mujoco.MjvScene(m, 2000)

        def is_running(self):
            return len(seen) < 20

        def sync(self):
            seen.append((self.d.time, self.d.qpos.copy(), self.user_scn.ngeom))

    monkeypatch.setattr(mujoco.viewer, "launch_passive",
                        contextlib.contextmanager(lambda m, d: (yield Viewer(m, d))))
    monkeypatch.setattr(gl, "has_display", lambda: True)
    monkeypatch.setattr(outputs_cli, "_open_glfw", lambda run_dir: None)  # no real display
    assert main(["view", "--run", str(run_dir)]) == 0
    r = np.load(run_dir / "results.npz")
    robot = load_robot()
    m = build_model(robot)
    motor = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"motor{i}")]
             for i in range(1, 7)]
    spring = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"spring{i}")]
              for i in range(1, 7)]
    N = np.array([robot.gear(i).ratio for i in range(6)])
    assert len(seen) == 20
    for t, qpos, ngeom in seen:
        k = int(np.searchsorted(r["t"], t))
        np.testing.assert_allclose(qpos[motor] - qpos[spring], r["q"][k], atol=1e-12)  # q
        np.testing.assert_allclose(N * qpos[motor], r["q_w"][k], rtol=1e-12)  # q_w = N theta
        assert ngeom > 10  # the desired path
