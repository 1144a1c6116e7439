"""Rendering speed of the run video (target: >= 60 frames/s at 640x480, i.e. a 30 fps video
renders in at most half its duration).

Usage: python scripts/bench_render.py [RUN_DIR] [--size 640x480] [--repeat 5]

Without RUN_DIR a synthetic 5 s run (the default scenario's length) is written to a temporary
folder (tests/make_fake_run.py). Prints the median over the repeats of:

* bare: ``Renderer.update_scene`` + ``render`` of the posed model, no overlays;
* frames: what ``render_run`` does per frame (pose, overlays, time stamp), no encoding;
* video: the whole ``render_run`` (frames streamed to ffmpeg/H.264), frames per wall second;

and the ratios frames/bare and video/frames measured in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import ur5_hd  # noqa: F401  (mujoco imported with OpenGL off; rendering loads the backend)
import mujoco

from ur5_hd.outputs import gl
from ur5_hd.outputs.run import load_run
from ur5_hd.outputs.video import FrameRenderer, parse_size, plan_frames, render_run


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("run", nargs="?", type=Path)
    p.add_argument("--size", default="640x480")
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    w, h = parse_size(args.size)
    tmp = None
    if args.run is None:
        sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
        from make_fake_run import write_fake_run

        tmp = tempfile.TemporaryDirectory()
        args.run = write_fake_run(Path(tmp.name) / "run", duration=5.0)
    run = load_run(args.run)
    fps = run.output.video_fps
    plan = plan_frames(run, fps, run.output.video_speed)
    n = len(plan.t)
    print(f"{gl.backend_note()}; {n} frames of {w}x{h}, {args.repeat} repeats")
    fr = FrameRenderer(run, w, h, run.output.video_camera, run.output.trace_sample)
    bare, frames, video = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        for k in range(n):
            fr.pose(plan.q[k], plan.theta[k])
            fr.renderer.update_scene(fr.data, camera=fr.camera)
            fr.renderer.render()
        bare.append(n / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for k in range(n):
            fr.render(float(plan.t[k]), plan.q[k], plan.theta[k])
        frames.append(n / (time.perf_counter() - t0))
    fr.close()
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        render_run(args.run, size=(w, h), quiet=True)
        video.append(n / (time.perf_counter() - t0))
    mb, mf, mv = (statistics.median(x) for x in (bare, frames, video))
    print(f"bare render      median {mb:7.1f} frames/s  (runs: {', '.join(f'{x:.0f}' for x in bare)})")
    print(f"frames (overlay) median {mf:7.1f} frames/s  (runs: {', '.join(f'{x:.0f}' for x in frames)})")
    print(f"video (encoded)  median {mv:7.1f} frames/s  (runs: {', '.join(f'{x:.0f}' for x in video)})")
    print(f"ratios: frames/bare {mf / mb:.2f}, video/frames {mv / mf:.2f}; target >= 60 frames/s: "
          f"{'met' if min(mf, mv) >= 60 else 'NOT met'}")
    if tmp is not None:
        tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
