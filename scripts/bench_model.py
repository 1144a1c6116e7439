"""Cost of one physics step of the flexible model, per fidelity.

Prints the median over repeated runs of:

* ``bare``     -- the ``seed`` model (the report's: the exact curve as joint stiffness K1 +
  two dead-band tendon springs per joint), ``mujoco.mj_step(m, d)`` in a Python loop, no
  callback: the reference of every ratio;
* ``k1_only``  -- the same with the tendon springs zeroed (linear K1 springs only: what the
  tendons cost);
* ``callback`` -- the ``seed`` model built with the curve in the gear plugin instead
  (``build_model(robot, spring="callback")``);
* ``native``   -- the ``seed`` model through ``Arm.step(20)`` once per 1 ms control period;
* ``c_loop``   -- the ``seed`` model through ``mj_step(m, d, nstep=20)`` (MuJoCo's own loop);
* ``full_no_te`` -- the ``full`` model without the transmission error (native damping, the
  hysteresis elements' forces from the gear plugin), ``mj_step`` loop;
* ``full``     -- the ``full`` model (default fidelity: damping, hysteresis, transmission
  error through the gear plugin), ``mj_step`` loop;
* ``full_c_loop`` -- the ``full`` model through ``Arm.step(20)`` (how the closed loop steps);

and the ratios to ``bare`` measured in the same run (per run, then the median). Targets:
callback / bare < 2.0, full / bare <= 1.3.

Run: ``python scripts/bench_model.py [--repeats 7] [--steps 4000] [--clock wall|cpu]``
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from ur5_hd.arm import Arm
from ur5_hd.config import load_robot
from ur5_hd.model import build_model


def _excite(arm: Arm, rng: np.random.Generator) -> None:
    """Home pose with torsions in all three regions of the curves, motor torques on."""
    phi2 = np.array([c.phi2 for c in arm.curves])
    arm.set_state(arm.robot.home, torsion=rng.uniform(-1.5, 1.5, arm.n) * phi2)
    arm.set_motor_torque(rng.uniform(-0.05, 0.05, arm.n))


def _time_loop(fn, nstep: int, clock=time.perf_counter) -> float:
    t0 = clock()
    fn()
    return (clock() - t0) / nstep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=4000, help="physics steps per timed run")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="cpu: the process's CPU time (a machine shared with other work)")
    args = ap.parse_args()
    clock = time.perf_counter if args.clock == "wall" else time.process_time
    full_robot = load_robot()
    robot = dataclasses.replace(full_robot, fidelity="seed")
    no_te = dataclasses.replace(full_robot, hd_effects=dataclasses.replace(
        full_robot.hd_effects, transmission_error=False))
    rng = np.random.default_rng(0)
    n = args.steps - args.steps % 20
    native = Arm(build_model(robot), robot, "native")
    callback = Arm(build_model(robot, spring="callback"), robot, "callback")
    k1 = Arm(build_model(robot), robot, "native")
    k1.model.tendon_stiffness[:] = 0.0
    full_no_te = Arm(build_model(no_te), no_te)
    full = Arm(build_model(full_robot), full_robot)
    full2 = Arm(build_model(full_robot), full_robot)

    def py_loop(arm):
        def run():
            m, d = arm.model, arm.data
            for _ in range(n):
                mujoco.mj_step(m, d)
        return run

    def native_loop():
        for _ in range(n // 20):
            native.step(20)

    def full_c_loop():
        for _ in range(n // 20):
            full2.step(20)

    def c_loop():
        mujoco.mj_step(native.model, native.data, nstep=n)

    cases = (("bare", native, py_loop(native)), ("k1_only", k1, py_loop(k1)),
             ("callback", callback, py_loop(callback)), ("native", native, native_loop),
             ("c_loop", native, c_loop), ("full_no_te", full_no_te, py_loop(full_no_te)),
             ("full", full, py_loop(full)), ("full_c_loop", full2, full_c_loop))
    res = {k: [] for k, _, _ in cases}
    for _ in range(args.repeats):
        for key, arm, fn in cases:
            _excite(arm, rng)
            res[key].append(_time_loop(fn, n, clock))
    med = {k: float(np.median(v)) for k, v in res.items()}
    ratios = {k: float(np.median(np.array(res[k]) / np.array(res["bare"]))) for k in res}
    print(f"flexible model, {n} steps per run, {args.repeats} runs, {args.clock} clock, "
          f"timestep {robot.physics.timestep * 1e6:g} us {robot.physics.integrator}")
    for k in res:
        print(f"  {k:12s} median {med[k] * 1e6:7.2f} us/step   ratio to bare {ratios[k]:.2f}")
    for key, target in (("callback", 2.0), ("full", 1.3)):
        verdict = "meets" if ratios[key] <= target else "misses"
        print(f"{key}/bare = {ratios[key]:.2f} ({verdict} the target <= {target})")
    print(f"native Arm.step(20)/bare = {ratios['native']:.2f}")


if __name__ == "__main__":
    main()
