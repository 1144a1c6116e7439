"""Cost of one physics step of the full flexible model.

Prints the median over repeated runs of:

* ``bare``     -- ``mujoco.mj_step(m, d)`` in a Python loop, no callback (the native model:
  the exact curve as joint stiffness K1 + two dead-band tendon springs per joint);
* ``k1_only``  -- the same with the tendon springs zeroed (linear K1 springs only: what the
  tendons cost);
* ``callback`` -- the same loop with the exact-curve passive-force callback installed
  (``Arm(spring="callback")``);
* ``native``   -- ``Arm.step(20)`` once per 1 ms control period (the default mode), per
  physics step;
* ``c_loop``   -- ``mj_step(m, d, nstep=20)`` (MuJoCo's own loop), per physics step;

and the ratios measured in the same run. Target: callback / bare < 2.0 (the exact-curve
callback may at most double the cost of a step).

Run: ``/work/venv/bin/python scripts/bench_model.py [--repeats 7] [--steps 4000]``
"""

from __future__ import annotations

import argparse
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


def _time_loop(fn, nstep: int) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) / nstep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=4000, help="physics steps per timed run")
    args = ap.parse_args()
    robot = load_robot()
    rng = np.random.default_rng(0)
    n = args.steps - args.steps % 20
    native = Arm(build_model(robot), robot, "native")
    callback = Arm(build_model(robot), robot, "callback")
    k1 = Arm(build_model(robot), robot, "native")
    k1.model.tendon_stiffness[:] = 0.0
    res = {k: [] for k in ("bare", "k1_only", "callback", "native", "c_loop")}

    def bare_loop():
        m, d = native.model, native.data
        for _ in range(n):
            mujoco.mj_step(m, d)

    def k1_loop():
        m, d = k1.model, k1.data
        for _ in range(n):
            mujoco.mj_step(m, d)

    def cb_loop():
        m, d = callback.model, callback.data
        with callback.stepping():
            for _ in range(n):
                mujoco.mj_step(m, d)

    def native_loop():
        for _ in range(n // 20):
            native.step(20)

    def c_loop():
        mujoco.mj_step(native.model, native.data, nstep=n)

    for _ in range(args.repeats):
        for key, arm, fn in (("bare", native, bare_loop), ("k1_only", k1, k1_loop),
                             ("callback", callback, cb_loop),
                             ("native", native, native_loop), ("c_loop", native, c_loop)):
            _excite(arm, rng)
            res[key].append(_time_loop(fn, n))
    med = {k: float(np.median(v)) for k, v in res.items()}
    ratios = {k: float(np.median(np.array(res[k]) / np.array(res["bare"]))) for k in res}
    print(f"full flexible model, {n} steps per run, {args.repeats} runs, "
          f"timestep {robot.physics.timestep * 1e6:g} us {robot.physics.integrator}")
    for k in res:
        print(f"  {k:9s} median {med[k] * 1e6:7.2f} us/step   ratio to bare {ratios[k]:.2f}")
    verdict = "meets" if ratios["callback"] < 2.0 else "misses"
    print(f"callback/bare = {ratios['callback']:.2f} ({verdict} the target < 2.0); "
          f"native Arm.step(20)/bare = {ratios['native']:.2f}")


if __name__ == "__main__":
    main()
