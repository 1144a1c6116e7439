"""Gravity experiment (seed section 6.2, Figure 15): the torques that hold the arm at rest.

Sign convention (stated once, here and in the README)::

    tau_hold(q) = G(q)      the torque each joint must apply to its link to hold the arm
                            at rest [Nm]: at standstill the link equation
                            M ddq + c + G(q) = T(s) reduces to T(s) = G(q), i.e. the
                            flexspline torque; in MuJoCo it is the bias force qfrc_bias of
                            the rigid model at zero velocity.
    tau_g(q)    = -tau_hold  the report's gravity torque *acting on the link*; it enters
                            the joint model J_i ddq_i = tau_g + k_f (q_w / N - q_i) with a
                            plus sign (seed section 5).

Model: ``tau_hold_model`` for every sample of the reference joint trajectory, by MuJoCo's
inverse dynamics at zero velocity and acceleration (:func:`hold_torque_model`).

Experiment: for ``hold_samples`` evenly spaced samples, the flexible arm (gravity on) is put
at ``q_ref`` with the torsions of an initial guess of the hold torques (``hold_start``: the
model's, or zero -- unloaded springs, the arm released) and held by the rig's
drive controller with an integral term on the link-angle error
(:mod:`ur5_hd.identification.rig`); after ``hold_time`` the flexspline torques averaged over
the last ``hold_read_window`` are the measured hold torques. The steady state does not
depend on the guess (the integral term brings the link to ``q_ref`` and ``T(s) = G(q_ref)``
at rest, whatever friction does on the motor side); the guess only shortens the settling.
With the model's guess the arm does not move at all, which checks that the flexible
model's static equilibrium is the rigid model's G(q) (axes, signs, masses); the unloaded
start (tested) shows that the hold controller finds the same torques on its own.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from ur5_hd.arm import Arm
from ur5_hd.cache import cached
from ur5_hd.config import N_JOINTS, RobotConfig, ScenarioConfig, digest
from ur5_hd.identification import rig
from ur5_hd.io import atomic_savez
from ur5_hd.model import build_model
from ur5_hd.progress import Progress

ALGORITHM = "gravity-2"
#: identification fields the gravity result provably does not depend on (the inertia
#: experiment's settings and the choice of J_i; tests/test_identification.py checks the
#: result is unchanged when they change); every other field is in the key
KEY_EXCLUDES = ("q0_deg", "slopes", "report_average", "measure_time", "measure_window",
                "fit_duration", "inertia_source") + rig.GEAR_EXPERIMENT_FIELDS


class GravityResult(NamedTuple):
    """Hold torques along the reference trajectory.

    Attributes:
        t: Sample times of the reference [s] (n,).
        q_ref: Reference joint angles [rad] (n, 6).
        tau_hold_model: Torque each joint applies to its link to hold the arm at rest,
            MuJoCo's bias force at zero velocity [Nm] (n, 6).
        t_measured: Times of the held samples [s] (m,).
        tau_hold_measured: Hold torques measured on the flexible model [Nm] (m, 6).
    """

    t: np.ndarray
    q_ref: np.ndarray
    tau_hold_model: np.ndarray
    t_measured: np.ndarray
    tau_hold_measured: np.ndarray


def hold_torque_model(robot: RobotConfig, q: np.ndarray) -> np.ndarray:
    """G(q) [Nm] (n, 6) for joint angles ``q`` [rad] (n, 6): the rigid model's bias force
    ``qfrc_bias`` at zero velocity (= ``mj_rne`` without acceleration)."""
    m = build_model(robot, flexible=False)
    d = mujoco.MjData(m)
    q = np.atleast_2d(np.asarray(q, dtype=float))
    out = np.empty_like(q)
    d.qvel[:] = 0.0
    for i, qi in enumerate(q):
        d.qpos[:] = qi
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_rne(m, d, 0, out[i])
    return out


def gravity_torque(result: GravityResult) -> np.ndarray:
    """The report's tau_g [Nm] (n, 6): gravity torque acting on each link, -tau_hold_model."""
    return -np.asarray(result.tau_hold_model)


def hold_pose(arm: Arm, config: ScenarioConfig, q_ref: np.ndarray, tau_guess: np.ndarray,
              hold_time: float | None = None,
              name: str = "gravity hold experiment") -> np.ndarray:
    """Hold the flexible arm at ``q_ref`` [rad] and return the measured hold torques [Nm].

    The arm starts at rest at ``q_ref`` with the torsions that carry ``tau_guess`` [Nm]
    (zero: unloaded springs) and the controller's integrator set for that torque; it is held
    for ``hold_time`` [s] (default ``identification.hold_time``) and the flexspline torques are
    averaged over the last ``identification.hold_read_window``. Raises
    :class:`~ur5_hd.errors.SimulationError` (naming ``name``, the time and the timestep) if
    the simulation diverges (:func:`ur5_hd.identification.rig.check`)."""
    ident = config.identification
    hold_time = ident.hold_time if hold_time is None else hold_time
    period = config.control_period
    nsub = rig.steps_per_period(config)
    gains = rig.drive_gains(arm, ident)
    ki = 2 * np.pi * ident.hold_integral_bandwidth
    q_ref = np.asarray(q_ref, dtype=float)
    tau_guess = np.asarray(tau_guess, dtype=float)
    s0 = np.array([c.torsion(tau_guess[i]) for i, c in enumerate(arm.curves)])
    rig.start(arm, q_ref, s0)
    # Motor reference theta_ref = q_ref + z; at rest the PD must supply T: z = s + T / Kp.
    z = s0 + tau_guess / gains.kp
    n = max(1, int(round(hold_time / period)))
    n_read = min(n, max(1, int(round(ident.hold_read_window / period))))
    zero = np.zeros(N_JOINTS)
    acc = np.zeros(N_JOINTS)
    bound = rig.torsion_bound(arm)
    for i in range(n):
        rig.motor_command(arm, gains, q_ref + z, zero, zero)
        arm.step(nsub)
        rig.check(arm, name, (i + 1) * period, bound)
        z = z + period * ki * (q_ref - arm.q)
        if i >= n - n_read:
            acc += arm.spring_torque
    return acc / n_read


def measured_indices(n: int, count: int) -> np.ndarray:
    """Indices of ``count`` evenly spaced samples of ``n`` (first and last included)."""
    return np.unique(np.linspace(0, n - 1, min(count, n)).round().astype(int))


def cache_key(config: ScenarioConfig, trajectory) -> str:
    """Digest of every input of the gravity result: the whole robot config, the control
    period [s], the identification section but :data:`KEY_EXCLUDES`, and the trajectory's
    t [s] and q [rad] arrays."""
    return digest(ALGORITHM, config.robot, config.control_period,
                  rig.key_fields(config.identification, KEY_EXCLUDES),
                  np.asarray(trajectory.t), np.asarray(trajectory.q))


def _compute(config: ScenarioConfig, trajectory, quiet: bool) -> dict[str, np.ndarray]:
    t = np.asarray(trajectory.t, dtype=float)
    q = np.asarray(trajectory.q, dtype=float)
    tau_model = hold_torque_model(config.robot, q)
    idx = measured_indices(len(t), config.identification.hold_samples)
    arm = rig.make_rig(config.robot, gravity=True)
    bar = Progress("identify gravity", len(idx), quiet=quiet)
    measured = np.empty((len(idx), N_JOINTS))
    unloaded = config.identification.hold_start == "unloaded"
    for j, i in enumerate(idx):
        guess = np.zeros(N_JOINTS) if unloaded else tau_model[i]
        measured[j] = hold_pose(arm, config, q[i], guess,
                                name=f"gravity hold experiment {j + 1} of {len(idx)} (the "
                                f"reference pose at t = {t[i]:g} s)")
        bar.update(j + 1)
    bar.done()
    return {"t": t, "q_ref": q, "tau_hold_model": tau_model, "t_measured": t[idx],
            "tau_hold_measured": measured}


def identify_gravity(config: ScenarioConfig, trajectory, *, use_cache: bool = True,
                     quiet: bool = True) -> GravityResult:
    """Hold torques along ``trajectory`` (a :class:`ur5_hd.ik.JointTrajectory` or anything
    with ``t`` [s] (n,) and ``q`` [rad] (n, 6)): the model's for every sample and the
    experiment's for ``identification.hold_samples`` of them."""
    arrays, _ = cached("gravity", cache_key(config, trajectory),
                       lambda: _compute(config, trajectory, quiet), enabled=use_cache)
    return GravityResult(**{k: np.asarray(arrays[k]) for k in GravityResult._fields})


def write_gravity(directory: str | Path, result: GravityResult) -> Path:
    """Write ``gravity.npz`` (t, q_ref, tau_hold_model, t_measured, tau_hold_measured)."""
    return atomic_savez(Path(directory) / "gravity.npz", **result._asdict())


def agreement(result: GravityResult) -> tuple[float, float]:
    """(largest |measured - model| [Nm], largest |model| torque [Nm]) over the held samples."""
    idx = np.searchsorted(result.t, result.t_measured)
    diff = np.abs(result.tau_hold_measured - result.tau_hold_model[idx]).max()
    return float(diff), float(np.abs(result.tau_hold_model).max())


def summary(result: GravityResult, hold_start: str = "model") -> str:
    """Human-readable comparison of experiment and model (printed by the CLI)."""
    diff, peak = agreement(result)
    start = ("each hold started with the springs carrying the model's torque (the arm stays "
             "at rest: the flexible model's equilibrium is the rigid model's G)"
             if hold_start == "model" else
             "each hold started with unloaded springs (the arm released; the controller "
             "found the torques)")
    tau = result.tau_hold_model
    lines = [f"gravity: model hold torques for {len(result.t)} samples, experiment for "
             f"{len(result.t_measured)}",
             "peak |tau_hold| per joint [Nm]: "
             + " ".join(f"{x:.4g}" for x in np.abs(tau).max(axis=0)),
             f"experiment vs model: largest difference {diff:.3g} Nm = "
             f"{100 * diff / peak:.3g} % of the largest joint torque ({peak:.4g} Nm);",
             f"  {start}",
             "sign: tau_hold is the torque the joint applies to hold its link; the report's "
             "tau_g = -tau_hold"]
    return "\n".join(lines)
