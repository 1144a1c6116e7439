#!/usr/bin/env python
"""Speed of the closed-loop simulation (targets: ratio to bare MuJoCo stepping <= 1.15 at
both accuracies, real-time factor >= 20 with ``--set simulation.accuracy=fast``, best of the
repeats; see the README's table of measured figures).

Prints, for the default scenario (the start ramp + 2 laps), the median over ``--repeat`` runs
of the wall time of the closed-loop loop, its real-time factor, and the ratio to bare MuJoCo
stepping of the same model along the same path: the loop's own motor torques replayed, one
``mj_step(m, d, nsub)`` call per control period with the period's torques written into
``ctrl`` and no controller (so the physics, the friction constraints' sticking and sliding
included, is the loop's step for step), measured in the same run. Inputs (trajectory,
identification) come from the cache; the design is not timed.

``--compare key=value`` (repeatable) also times a second loop, the scenario with those
overrides added (e.g. the encoders, Kalman filter and delay:
``--compare control.sensors=realistic --compare control.delay_samples=1``), interleaved
with the first in every repeat, and prints the ratio of the two loops' wall times
(per repeat and of the medians).

``--clock cpu`` times with the process's CPU time instead of the wall clock: on a machine
shared with other work the wall clock counts the time the scheduler gives to others, the
CPU time only this process's own work (both loops are single-threaded).

    python scripts/bench_simulate.py [--repeat 5] [--set key=value ...] [--compare key=value ...]
"""

from __future__ import annotations

import argparse
import statistics
import time

import mujoco
import numpy as np

from ur5_hd import pipeline
from ur5_hd import simulation as S
from ur5_hd.config import load_scenario
from ur5_hd.control.design import design


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--compare", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall")
    args = ap.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    sc = load_scenario(None, args.overrides)
    cfg = sc.config
    inp = pipeline.inputs(cfg)
    traj = inp.trajectory
    des = design(cfg, traj, inp.J, inp.gravity_used.tau_g, tau_g_rates=inp.gravity_used.rates,
                 transmission_maps=inp.transmission_maps)
    if args.compare:
        cfg2 = load_scenario(None, args.overrides + args.compare).config
        des2 = design(cfg2, traj, inp.J, inp.gravity_used.tau_g,
                      tau_g_rates=inp.gravity_used.rates,
                      transmission_maps=pipeline.inputs(cfg2).transmission_maps)
    n = len(traj.t)
    loop_t, bare_t, cmp_t = [], [], []

    def run_loop(c, d):
        arm, ctl = S.loop_controller(c, d)
        S.initial_state(arm, d.feedforward, c.simulation.initial_state)
        t0 = clock()
        res = S.closed_loop(arm, ctl, d.nsub, c.simulation.divergence_error,
                            lead=S.velocity_lead(c.robot.physics))
        t = clock() - t0
        assert res.failure is None, res.failure
        return (res.wall if args.clock == "wall" else t), res, arm

    for _ in range(args.repeat):
        t, res, arm = run_loop(cfg, des)
        loop_t.append(t)
        if args.compare:
            cmp_t.append(run_loop(cfg2, des2)[0])
        # bare MuJoCo: the loop's model, start and torques, replayed without a controller
        arm2, _ = S.loop_controller(cfg, des)
        S.initial_state(arm2, des.feedforward, cfg.simulation.initial_state)
        m, d = arm2.model, arm2.data
        ctrl, act, nsub, step = d.ctrl, arm2.actuator, des.nsub, mujoco.mj_step
        tau = res.tau_w
        t0 = clock()
        for k in range(n):
            ctrl[act] = tau[k]
            step(m, d, nsub)
        bare_t.append(clock() - t0)
        assert np.array_equal(d.qpos, arm.data.qpos)     # the same path, step for step
    sim_time = n * cfg.control_period
    lm, bm = statistics.median(loop_t), statistics.median(bare_t)
    ratios = [a / b for a, b in zip(loop_t, bare_t)]
    print(f"default scenario: {n} control periods x {des.nsub} physics steps "
          f"({cfg.robot.physics.timestep * 1e6:g} us) = {sim_time:.3f} s simulated; "
          f"{args.repeat} repeats, {args.clock} clock")
    print(f"closed loop     median {lm:.3f} s  (min {min(loop_t):.3f}, max {max(loop_t):.3f})"
          f"  real-time factor {sim_time / lm:.2f} (best {sim_time / min(loop_t):.2f})")
    print(f"bare mj_step    median {bm:.3f} s  real-time factor {sim_time / bm:.2f}"
          f"  ({bm / (n * des.nsub) * 1e6:.2f} us per physics step)")
    print(f"ratio loop / bare: median {statistics.median(ratios):.3f} "
          f"(per-run {', '.join(f'{r:.3f}' for r in ratios)})")
    print(f"Python overhead per control period: {(lm - bm) / n * 1e6:.1f} us")
    if args.compare:
        cm = statistics.median(cmp_t)
        r2 = [b / a for a, b in zip(loop_t, cmp_t)]
        print(f"with {' '.join(args.compare)}: median {cm:.3f} s (min {min(cmp_t):.3f}, max "
              f"{max(cmp_t):.3f}); ratio to the first loop: medians {cm / lm:.3f}, per repeat "
              f"median {statistics.median(r2):.3f} ({', '.join(f'{r:.3f}' for r in r2)})")


if __name__ == "__main__":
    main()
