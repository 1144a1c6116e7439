"""The ``ur5-hd`` command line.

Every command prints errors as one line ``error: ...`` (exit status 2) instead of a
traceback -- ur5-hd's own errors and the operating system's (``cannot write '<path>': ...``).
See ``ur5-hd --help`` and the README.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from ur5_hd.errors import Ur5HdError


def _scenario_args(p: argparse.ArgumentParser, computes: bool = True) -> None:
    """--config and --set; for a command that computes and writes (``computes``) also --out,
    --overwrite, --quiet and --no-cache."""
    p.add_argument("--config", type=Path, default=None,
                   help="scenario YAML (default: configs/default.yaml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set control.feedforward=inverse_dynamics "
                        "(repeatable; quantities keep their unit)")
    if computes:
        p.add_argument("--out", type=Path, default=None, help="output folder")
        p.add_argument("--overwrite", action="store_true",
                       help="replace the output folder if it exists")
        p.add_argument("--quiet", action="store_true", help="no progress output")
        p.add_argument("--no-cache", action="store_true",
                       help="recompute instead of reading the cache")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ur5-hd",
        description="UR5 with Harmonic Drive joints in MuJoCo: model, IK, identification, "
                    "closed-loop control, figures and video.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("model", help="regenerate the MJCF model (models/ur5.xml)")
    p.add_argument("--config", type=Path, default=None, help="robot YAML (default configs/ur5.yaml)")
    p.add_argument("--out", type=Path, default=None, help="MJCF file (default models/ur5.xml)")
    p.add_argument("--check", action="store_true",
                   help="only check that the file is up to date (exit 1 if not)")
    p.set_defaults(handler="ur5_hd.cli:cmd_model")

    p = sub.add_parser("info", help="inspect the model: masses, gears, natural frequencies")
    _scenario_args(p, computes=False)
    p.set_defaults(handler="ur5_hd.cli:cmd_info")

    p = sub.add_parser("ik", help="desired trajectory and its inverse kinematics")
    _scenario_args(p)
    p.set_defaults(handler="ur5_hd.ik:cli_ik")

    p = sub.add_parser("identify", help="identification experiments (inertia, gravity)")
    p.add_argument("experiment", choices=["inertia", "gravity"])
    _scenario_args(p)
    p.set_defaults(handler="ur5_hd.identification:cli_identify")

    p = sub.add_parser("simulate", help="the whole pipeline: closed-loop simulation and results")
    _scenario_args(p)
    p.add_argument("--no-plots", action="store_true", help="skip the figures")
    p.add_argument("--video", action="store_true", help="also render DIR/video.mp4")
    p.set_defaults(handler="ur5_hd.simulation:cli_simulate")

    from ur5_hd.sweep.cli import add_parser as add_sweep

    add_sweep(sub)

    p = sub.add_parser("plot", help="figures of a run into RUN/figures/")
    p.add_argument("--run", type=Path, required=True, help="a run folder written by simulate")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(handler="ur5_hd.outputs.cli:cli_plot")

    p = sub.add_parser("render", help="headless video of a run (RUN/video.mp4)")
    p.add_argument("--run", type=Path, required=True)
    p.add_argument("--fps", type=int, default=None,
                   help="frames per second (default: the run's output.video_fps, 30)")
    p.add_argument("--size", default=None,
                   help="WIDTHxHEIGHT in pixels (default: output.video_size_px, 640x480)")
    p.add_argument("--camera", default=None,
                   help="camera name in the model (default: output.video_camera, overview)")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(handler="ur5_hd.outputs.cli:cli_render")

    p = sub.add_parser("view", help="replay a run in MuJoCo's interactive viewer")
    p.add_argument("--run", type=Path, required=True)
    p.set_defaults(handler="ur5_hd.outputs.cli:cli_view")
    return parser


def cmd_model(args) -> int:
    from ur5_hd.config import is_scenario, load_robot, read_yaml, resolve_raw, scenario_robot_file
    from ur5_hd.model import REPO_MODEL, to_xml, write_xml

    if args.config is not None and is_scenario(raw := read_yaml(args.config)):
        # a scenario file (e.g. configs/default.yaml): the robot it names
        rfile = scenario_robot_file(raw, args.config)
        print(f"{args.config} is a scenario file: using its robot "
              f"({rfile or 'inline robot: mapping'})", file=sys.stderr)
        robot = load_robot(rfile or args.config, resolve_raw(args.config)[0]["robot"])
    else:
        robot = load_robot(args.config)
    out = args.out or REPO_MODEL
    if args.check:
        current = Path(out).read_text() if Path(out).exists() else ""
        if current != to_xml(robot):
            print(f"{out} is out of date: run `ur5-hd model` to regenerate it")
            return 1
        print(f"{out} is up to date")
        return 0
    write_xml(out, robot)
    print(f"wrote {out}")
    return 0


def cmd_info(args) -> int:
    import numpy as np

    from ur5_hd.arm import make_arm
    from ur5_hd.config import load_scenario
    from ur5_hd.modal import modes

    sc = load_scenario(args.config, args.overrides)
    robot = sc.robot
    arm = make_arm(robot)
    m = arm.model
    print(f"model {robot.name}: nq={m.nq} nv={m.nv} nu={m.nu}, timestep {m.opt.timestep * 1e6:.1f} us "
          f"({robot.physics.integrator})")
    total = sum(link.mass for link in robot.links)
    print(f"link masses [kg]: {[link.mass for link in robot.links]} (total {total:.4f} kg)")
    for i, dr in enumerate(arm.drives):
        c = dr.curve
        print(f"joint {i + 1}: {robot.joint_gears[i]} N={dr.ratio:g} Jin={dr.rotor_inertia:.3g} kg m^2 "
              f"(reflected {dr.reflected_inertia:.4g}), K1/K2/K3={c.K1:g}/{c.K2:g}/{c.K3:g} Nm/rad, "
              f"phi1={c.phi1:.4g} phi2={c.phi2:.4g} rad")
    md = modes(arm, robot.home)
    np.set_printoptions(precision=1, suppress=True)
    print(f"natural frequencies at home [Hz]: {md.frequencies}")
    print(f"two-mass estimates per joint with J = M_kk(home) [Hz]: {md.two_mass}")
    print(f"wrist-3 spring against link 6's own inertia: {md.wrist_local:.1f} Hz")
    return 0


def _resolve(handler: str):
    module, func = handler.split(":")
    return getattr(importlib.import_module(module), func)


def _renders(args) -> bool:
    """True when the command renders offscreen (the OpenGL backend is loaded first, so that a
    bad MUJOCO_GL fails before any computing)."""
    return args.command == "render" or (args.command == "simulate" and args.video)


def os_error_message(exc: OSError) -> str:
    """``cannot write '<path>': <reason>`` for an OSError (the path it names, if any)."""
    path = exc.filename if exc.filename is not None else exc.filename2
    reason = exc.strerror or str(exc)
    return f"cannot write '{path}': {reason}" if path is not None else f"cannot write: {reason}"


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if _renders(args):
            from ur5_hd.outputs import gl

            gl.activate()
        return int(_resolve(args.handler)(args) or 0)
    except Ur5HdError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `ur5-hd info | head`
        sys.stderr.close()
        return 0
    except OSError as exc:
        print(f"error: {os_error_message(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
