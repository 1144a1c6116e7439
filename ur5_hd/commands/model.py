"""``ur5-hd model`` (the committed MJCF, models/ur5.xml) and ``ur5-hd info`` (the model's
masses, gears and natural frequencies)."""

from __future__ import annotations

import sys
from pathlib import Path


def cli_model(args) -> int:
    """Write the MJCF model of the robot config (or check it with ``--check``)."""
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
            from ur5_hd.errors import ModelError

            raise ModelError(f"{out} is out of date with the model builder and the robot "
                             "config: run `ur5-hd model` to regenerate it")
        print(f"{out} is up to date")
        return 0
    write_xml(out, robot)
    print(f"wrote {out}")
    return 0


def cli_info(args) -> int:
    """Print masses, gears and natural frequencies of the scenario's model."""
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
