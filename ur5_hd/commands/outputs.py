"""``ur5-hd plot``, ``render`` and ``view``: the outputs of an existing run folder."""

from __future__ import annotations

import os
import re
import time

import numpy as np

from ur5_hd.errors import Ur5HdError
from ur5_hd.outputs import gl


def cli_plot(args) -> int:
    """``ur5-hd plot --run DIR``: figures into DIR/figures/ and DIR/report.md."""
    from ur5_hd.commands.parallel import forked_map
    from ur5_hd.outputs.plots import plot_run
    from ur5_hd.outputs.report import write_report

    paths = plot_run(args.run, quiet=args.quiet, mapper=forked_map())
    report = write_report(args.run)
    if not args.quiet:
        print(f"wrote {len(paths)} figures to {paths[0].parent} and {report}")
    return 0


def cli_report(args) -> int:
    """``ur5-hd report RUN [--overwrite]``: RUN/report.html (refused if it exists, unless
    --overwrite)."""
    from ur5_hd.errors import OutputExistsError
    from ur5_hd.outputs.html import write_html
    from ur5_hd.outputs.run import load_run

    load_run(args.run, partial_ok=True)           # the folder's errors before the file's
    target = args.run / "report.html"
    if target.exists() and not args.overwrite:
        raise OutputExistsError(f"'{target}' exists; pass --overwrite to replace it")
    path = write_html(args.run)
    if not args.quiet:
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


def cli_render(args) -> int:
    """``ur5-hd render --run DIR [--fps N] [--size WxH] [--camera NAME]``: DIR/video.mp4."""
    from ur5_hd.outputs.video import render_run

    render_run(args.run, fps=args.fps, size=args.size, camera=args.camera, quiet=args.quiet)
    return 0


class ViewerError(Ur5HdError, RuntimeError):
    """The interactive viewer cannot open (GLFW fails on the display)."""


def _open_glfw(run_dir) -> None:
    """Initialise GLFW here, in the main thread, so that an unusable display (DISPLAY set to
    a server that is not there) is one clear ViewerError instead of MuJoCo's viewer thread
    printing 'ERROR: could not initialize GLFW' and exiting."""
    import warnings

    hint = f"use `ur5-hd render --run {run_dir}` for a video instead"
    try:
        import glfw

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ok = glfw.init()
    except Exception as exc:  # noqa: BLE001 (no GLFW library, or glfw raising its error)
        raise ViewerError(f"the interactive viewer cannot start GLFW ({exc}); {hint}") from None
    if not ok:
        why = "; ".join(re.sub(r"b'(.*)'", r"\1", str(w.message)) for w in caught) \
            or "glfw.init() failed"
        display = os.environ.get("WAYLAND_DISPLAY") or os.environ.get("DISPLAY")
        raise ViewerError(f"the interactive viewer cannot open a window on display "
                          f"'{display}' ({why}); {hint}")


def cli_view(args) -> int:
    """``ur5-hd view --run DIR``: replay the run in MuJoCo's interactive viewer (looping, real
    time) with the desired path drawn. Without a display, or with one GLFW cannot open, a
    ViewerError (exit 2) that says to use ``render``. The viewer uses GLFW whatever
    MUJOCO_GL says."""
    from ur5_hd.outputs.run import load_run

    run = load_run(args.run)  # errors about the folder come first, display or not
    if not gl.has_display():
        raise ViewerError("no display (neither DISPLAY nor WAYLAND_DISPLAY is set), so the "
                          "interactive viewer cannot open; use `ur5-hd render --run "
                          f"{args.run}` for a video instead")
    import mujoco

    _open_glfw(args.run)
    try:
        import mujoco.viewer
    except (ImportError, RuntimeError) as exc:
        raise ViewerError(f"MuJoCo's viewer cannot be loaded ({exc}); use `ur5-hd render "
                          f"--run {args.run}` for a video instead") from None

    from ur5_hd.arm import Arm
    from ur5_hd.outputs.video import DESIRED_RGBA, LINE_WIDTH_PX, _polyline_step, render_model

    model = render_model(run.robot)
    arm = Arm(model, run.robot)
    r = run.results
    t = r["t"]
    ratio = arm.ratio
    theta = r["q_w"] / ratio
    step = _polyline_step(t, run.output.trace_sample)
    path = r["ee_pos_des"][::step]
    with mujoco.viewer.launch_passive(model, arm.data) as viewer:
        scn = viewer.user_scn
        for a, b in zip(path[:-1], path[1:]):
            if scn.ngeom >= scn.maxgeom:
                break
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                                np.eye(3).ravel(), DESIRED_RGBA)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, LINE_WIDTH_PX, a, b)
            scn.ngeom += 1
        start = time.perf_counter()
        while viewer.is_running():
            tk = t[0] + (time.perf_counter() - start) % (t[-1] - t[0])
            k = min(int(np.searchsorted(t, tk)), len(t) - 1)
            arm.data.qpos[arm.motor_qpos] = theta[k]
            arm.data.qpos[arm.spring_qpos] = theta[k] - r["q"][k]
            mujoco.mj_kinematics(model, arm.data)
            mujoco.mj_camlight(model, arm.data)
            arm.data.time = tk
            viewer.sync()
            time.sleep(1 / 60)
    return 0
