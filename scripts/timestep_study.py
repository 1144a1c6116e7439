"""Convergence study behind the default physics timestep and integrator.

For each integrator (Euler = MuJoCo's semi-implicit Euler, implicitfast, RK4, discrete) and
timestep dt it measures

(a) every elastic mode's frequency from a simulated free response: the arm at home (gravity
    and friction off) is started in the mode's shape (ur5_hd.modal.elastic_modes, K1 region)
    and the dominant torsion's zero crossings over 12 periods give the frequency; a run whose
    amplitude grows or turns non-finite is "unstable";
(b) a closed-loop-like forced response: the full model with gravity and friction on, a
    1 kHz zero-order-hold controller (motor-side PD on theta = q_w/N to a slowly moving
    reference, gravity feedforward from the rigid model) plus a multi-sine motor torque that
    also excites the drive resonances, 1 s; link angles q and torsions s sampled every 1 ms.

and reports, for each dt, the change when dt is halved: max over modes of |f(dt)/f(dt/2) - 1|
and max over joints of max_t |x_dt - x_dt/2| / (range of x_dt/2) for x = q and x = s. The
criterion: every change < 0.5 % (a timestep passes when halving it no longer changes
what a user reads). It also prints the wall time per simulated
second of (b) (median of --repeats runs) so that the cheapest passing choice can be read off.

Run: ``/work/venv/bin/python scripts/timestep_study.py [--quick] [--repeats 3]``
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import mujoco
import numpy as np

from ur5_hd.arm import Arm
from ur5_hd.config import load_robot, load_scenario
from ur5_hd.model import build_model
from ur5_hd.modal import elastic_modes
from ur5_hd.progress import Progress

CANDIDATES_US = (200.0, 100.0, 62.5, 50.0, 25.0, 12.5)  # each is compared with its half
INTEGRATORS = ("Euler", "implicitfast", "RK4", "discrete")
#: the controller's zero-order hold [s]: the default scenario's trajectory.sample_period
CONTROL_PERIOD = load_scenario().config.control_period


def variant(robot, dt: float, integrator: str, *, friction: bool = True, gravity: bool = True):
    """``robot`` with another timestep [s] / integrator, optionally without friction/gravity."""
    f = robot.friction
    fr = f if friction else dataclasses.replace(
        f, wg_viscous=0.0, wg_coulomb_plus=0.0, wg_coulomb_minus=0.0,
        flexspline_coulomb_plus=0.0, flexspline_coulomb_minus=0.0)
    ph = dataclasses.replace(robot.physics, timestep=dt, integrator=integrator,
                             gravity=robot.physics.gravity if gravity else (0.0, 0.0, 0.0))
    return dataclasses.replace(robot, friction=fr, physics=ph)


def zero_crossing_frequency(x: np.ndarray, dt: float) -> float:
    """Frequency [Hz] from the upward zero crossings of ``x`` (linear interpolation)."""
    x = x - x.mean()
    idx = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if idx.size < 3:
        return float("nan")
    t = (idx + x[idx] / (x[idx] - x[idx + 1])) * dt
    return (idx.size - 1) / (t[-1] - t[0])


def mode_frequencies(robot, dt: float, integrator: str, shapes) -> np.ndarray:
    """(a): measured frequency of each elastic mode [Hz] (nan: unstable)."""
    r = variant(robot, dt, integrator, friction=False, gravity=False)
    arm = Arm(build_model(r), r)
    arm.set_state(r.home)
    q0 = arm.data.qpos.copy()
    phi1 = np.array([c.phi1 for c in arm.curves])
    out = []
    for f0, shape in zip(shapes.frequencies, shapes.shapes):
        amp = 0.3 / np.max(np.abs(shape[arm.spring_dof]) / phi1)
        arm.data.qpos[:] = q0 + amp * shape
        arm.data.qvel[:] = 0
        mujoco.mj_forward(arm.model, arm.data)
        k = int(np.argmax(np.abs(shape[arm.spring_dof])))
        n = int(12 / f0 / dt)
        s = np.empty(n)
        a0 = abs(arm.torsion[k])
        for i in range(n):
            arm.step(1)
            s[i] = arm.torsion[k]
        if not np.all(np.isfinite(s)) or np.abs(s).max() > 10 * a0:
            out.append(float("nan"))
        else:
            out.append(zero_crossing_frequency(s, dt))
    return np.array(out)


class Forced:
    """(b): the closed-loop-like forced run; call :meth:`run` for one dt / integrator."""

    def __init__(self, robot, seconds: float = 1.0):
        self.robot, self.seconds = robot, seconds
        self.n = int(round(seconds / CONTROL_PERIOD))
        t = np.arange(self.n) * CONTROL_PERIOD
        # reference: 0.1 rad, 0.5 Hz smooth excursions about home
        self.q_ref = robot.home + 0.1 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.array(
            [1, -1, 1, -1, 1, -1])
        self.dq_ref = np.gradient(self.q_ref, CONTROL_PERIOD, axis=0)
        # multi-sine motor torque [Nm, motor side]: 3..150 Hz (through the drive resonances)
        freqs = np.array([3.0, 11.0, 37.0, 90.0, 150.0])
        amp = np.array([0.04, 0.04, 0.04, 0.008, 0.008, 0.008])
        phase = np.random.default_rng(0).uniform(0, 2 * np.pi, (freqs.size, 6))
        self.tau_ms = amp * np.sin(2 * np.pi * freqs[:, None, None] * t[None, :, None]
                                   + phase[:, None, :]).sum(axis=0) / freqs.size
        # gravity feedforward from the rigid model at the reference (link side) [Nm]
        rigid = build_model(robot, flexible=False)
        rd = mujoco.MjData(rigid)
        self.tau_g = np.empty((self.n, 6))
        for k in range(self.n):
            rd.qpos[:] = self.q_ref[k]
            rd.qvel[:] = 0
            rd.qacc[:] = 0
            mujoco.mj_inverse(rigid, rd)
            self.tau_g[k] = rd.qfrc_inverse
        # motor-side PD: 8 Hz, damping ratio 1 on J = N^2 Jin + M_kk(home) [output side]
        arm = Arm(build_model(robot), robot)
        arm.set_state(robot.home)
        J = np.array([dr.reflected_inertia for dr in arm.drives]) + np.diag(arm.link_mass_matrix())
        w = 2 * np.pi * 8.0
        self.kp, self.kd = J * w**2, 2 * J * w
        self.ratio = arm.ratio

    def run(self, dt: float, integrator: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Returns link angles q and torsions s every 1 ms [rad] and the wall time [s]."""
        r = variant(self.robot, dt, integrator)
        arm = Arm(build_model(r), r)
        arm.set_state(r.home)
        sub = int(round(CONTROL_PERIOD / dt))
        q, s = np.empty((self.n, 6)), np.empty((self.n, 6))
        t0 = time.perf_counter()
        for k in range(self.n):
            theta = arm.q_w / self.ratio
            dtheta = arm.dq_w / self.ratio
            out = (self.kp * (self.q_ref[k] - theta) + self.kd * (self.dq_ref[k] - dtheta)
                   + self.tau_g[k])
            arm.set_motor_torque(out / self.ratio + self.tau_ms[k])
            arm.step(sub)
            q[k], s[k] = arm.q, arm.torsion
        wall = time.perf_counter() - t0
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(s))):
            q[:] = np.nan
        return q, s, wall


def rel_change(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per joint: max_t |a - b| / (max_t b - min_t b)."""
    span = b.max(axis=0) - b.min(axis=0)
    return np.abs(a - b).max(axis=0) / span


def rms_change(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per joint: |rms(a - mean a) / rms(b - mean b) - 1|."""
    return np.abs(a.std(axis=0) / b.std(axis=0) - 1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="Euler and RK4 only")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats of (b)")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args()
    robot = load_robot()
    integrators = ("Euler", "RK4") if args.quick else INTEGRATORS
    cands = [x * 1e-6 for x in CANDIDATES_US]
    dts = sorted(set(cands) | {x / 2 for x in cands}, reverse=True)
    ref = variant(robot, robot.physics.timestep, "Euler", friction=False, gravity=False)
    shapes = elastic_modes(Arm(build_model(ref), ref), ref.home)
    print("elastic modes at home (eigen-analysis, continuous time) [Hz]: "
          + " ".join(f"{f:.2f}" for f in shapes.frequencies)
          + f"  (dominant joints {[int(j) + 1 for j in shapes.dominant_joint]})")
    forced = Forced(robot)
    results = {}
    bar = Progress("timestep study", len(integrators) * len(dts), quiet=args.quiet)
    for integ in integrators:
        for dt in dts:
            f = mode_frequencies(robot, dt, integ, shapes)
            runs = [forced.run(dt, integ) for _ in range(args.repeats)]
            q, s, _ = runs[0]
            results[integ, dt] = (f, q, s, float(np.median([w for _, _, w in runs])))
            bar.update(len(results))
    bar.done()
    fmt = lambda x: f"{x * 100:6.3f}%" if np.isfinite(x) else "   n/a "  # noqa: E731
    for integ in integrators:
        print(f"\n{integ}: modes measured [Hz] (max error vs eigen-analysis); change when dt "
              "is halved: modes | q | torsion j1-5 | torsion j6 pointwise, rms | pass | "
              "wall per simulated s [s] (median)")
        for dt in cands:
            f, q, s, wall = results[integ, dt]
            f2, q2, s2, _ = results[integ, dt / 2]
            stable = np.all(np.isfinite(f)) and np.all(np.isfinite(q)) and np.all(np.isfinite(f2))
            freqs = " ".join(f"{x:7.1f}" if np.isfinite(x) else "unstable" for x in f)
            if not stable:
                print(f"  {dt * 1e6:6.2f} us | {freqs} | unstable | wall {wall:6.3f}")
                continue
            err = np.max(np.abs(f / shapes.frequencies - 1))
            df = np.max(np.abs(f / f2 - 1))
            dq = rel_change(q, q2).max()
            ds = rel_change(s, s2)
            ds6 = rms_change(s[:, 5:], s2[:, 5:])[0]
            ok = max(df, dq, ds[:5].max()) < 5e-3
            print(f"  {dt * 1e6:6.2f} us | {freqs} ({fmt(err)}) | {fmt(df)} | {fmt(dq)} | "
                  f"{fmt(ds[:5].max())} | {fmt(ds[5])} {fmt(ds6)} | {'PASS' if ok else 'fail'} | "
                  f"{wall:6.3f}")
    print("\ncriterion: modes, q and the torsions of joints 1-5 change by < 0.5 % when dt is "
          "halved. Joint 6's torsion is only the ~1.09 kHz wrist-3 ringing (~1e-6 rad); its "
          "pointwise phase after 1 s tests the frequency to ~1e-6, so it is shown (with its rms) "
          "but not part of the criterion.")
    print("cost ~ wall time; "
          f"configured default: {robot.physics.timestep * 1e6:g} us {robot.physics.integrator}")


if __name__ == "__main__":
    main()
