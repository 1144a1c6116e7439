"""The controller as it runs on the arm's drives: encoders -> estimator -> LQR -> delay ->
torque limit (and the drive's current loop).

Each control period k the :class:`DigitalController` reads the twelve encoders
(:mod:`ur5_hd.control.sensors`: quantised, noisy q_w and q only), updates the joints'
Kalman filters (:mod:`ur5_hd.control.estimator`; or takes MuJoCo's exact states with
``estimator: exact``), computes the feedback torque from the estimate, stores it for
``control.delay_samples`` periods, and applies::

    tau_w[k] = clip(u_hold[k] + u_fb,act[k], -tau_max, tau_max),   tau_max = limits.torque / N

(the feedforward of period k is known in advance; only the feedback is delayed). The filter
is driven by the torque that really acts (after the limit), as a drive knows it.

The current loop (``control.current_loop_bandwidth`` f_c [Hz], optional): the torque the
motor produces follows the command through a first-order lag of time constant 1/(2 pi f_c),
realised as MuJoCo actuator dynamics (``filterexact``: exact at every physics step, and part
of the state ``mjd_transitionFD`` linearises); :func:`drive_model`.
"""

from __future__ import annotations

import mujoco
import numpy as np
import scipy.linalg

from ur5_hd.control.estimator import JointEstimator
from ur5_hd.control.lqr import measurement_matrix
from ur5_hd.control.sensors import Encoders


def drive_model(robot, current_loop_bandwidth: float | None) -> mujoco.MjModel:
    """The flexible model; with a current-loop bandwidth [Hz] the motor actuators get the
    first-order lag (``filterexact`` dynamics, one activation state each)."""
    from ur5_hd.model import build_model, build_spec

    if current_loop_bandwidth is None:
        return build_model(robot)
    spec = build_spec(robot, flexible=True)
    for i in range(len(robot.joint_gears)):
        act = spec.actuator(f"motor{i + 1}")
        act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        act.dynprm = [1.0 / (2 * np.pi * current_loop_bandwidth)] + [0.0] * 9
    return spec.compile()


def limit_torques(arm, tau_max: np.ndarray | None) -> None:
    """Let MuJoCo clamp the motor commands at ``tau_max`` (6,) [Nm, motor side] (None: no
    limit)."""
    if tau_max is None:
        return
    m = arm.model
    m.actuator_ctrllimited[arm.actuator] = 1
    m.actuator_ctrlrange[arm.actuator] = np.column_stack([-tau_max, tau_max])


class DigitalController:
    """Encoders + Kalman filters (or exact states) + LQR + delay + torque limit.

    Args:
        arm: The flexible :class:`~ur5_hd.arm.Arm` (coordinate layout).
        K: (6, 4 + delay) gains (:func:`ur5_hd.control.lqr.design` with the delay).
        ff: The offline feedforward.
        estimators: Per joint :class:`~ur5_hd.control.estimator.JointEstimator`, or None
            for exact states.
        enc: The :class:`~ur5_hd.control.sensors.Encoders`.
        delay: Periods of input delay.
        tau_max: (6,) torque limits [Nm, motor side] or None.
        feedback: False runs the feedforward alone (the encoders are still read).
    """

    digital = True

    def __init__(self, arm, K, ff, estimators, enc: Encoders, delay: int,
                 tau_max=None, feedback: bool = True):
        K = np.asarray(K, float) * (1.0 if feedback else 0.0)
        self.ff, self.enc, self.delay = ff, enc, int(delay)
        n = len(ff.t)
        self.u_hold = ff.u_hold
        self.y_des = np.concatenate([ff.x_des[:, :, 0], ff.x_des[:, :, 2]], axis=1)  # (n, 12)
        self.x_des = ff.x_des.reshape(n, -1)                                      # (n, 24)
        self.noise = enc.noise(n)
        self.tau_max = (np.full(6, np.inf) if tau_max is None else np.asarray(tau_max, float))
        nq = arm.model.nq
        self._mq, self._sq, self._N = arm.motor_qpos, arm.spring_qpos, arm.ratio
        self.exact = estimators is None
        C = measurement_matrix(arm)                      # tangent z -> x (qpos part = qpos)
        self.C_exact = C.reshape(24, -1)[:, :nq + arm.model.nv] if self.exact else None
        d = self.delay
        self.Ku = K[:, 4:4 + d]                          # (6, d) on the stored commands
        if self.exact:
            self.Kx = scipy.linalg.block_diag(*[K[i, :4][None, :] for i in range(6)])  # (6, 24)
            self.n_est = 0
            self.expand = np.eye(24)
        else:
            ests: tuple[JointEstimator, ...] = tuple(estimators)
            self.rows = np.concatenate([[i, 6 + i] if not e.rigid else [i]
                                        for i, e in enumerate(ests)]).astype(int)
            self.F = scipy.linalg.block_diag(*[np.eye(e.n) - e.M @ e.C for e in ests])
            self.M = scipy.linalg.block_diag(*[e.M for e in ests])
            self.Ad = scipy.linalg.block_diag(*[e.Ad for e in ests])
            self.Bd = scipy.linalg.block_diag(*[e.Bd for e in ests])
            self.expand = scipy.linalg.block_diag(*[e.expand for e in ests])   # (24, ne)
            self.Kx = scipy.linalg.block_diag(*[K[i, :4][None, :] for i in range(6)]) @ self.expand
            self.n_est = self.F.shape[0]
        self.prior = np.zeros(self.n_est)
        self.post = np.zeros(self.n_est if not self.exact else 24)
        self.stored = np.zeros((d, 6))                   # oldest first
        #: (n, 12) encoder readings [rad]; (n, 24 or ne) posterior error estimates
        self.readings = np.zeros((n, 12))
        self.estimates = np.zeros((n, self.post.size))
        #: (6,) periods each joint's command exceeded its torque limit
        self.saturated = np.zeros(6, dtype=np.int64)
        self.n = n

    def reset(self) -> None:
        """Start state: estimates on the reference, no stored commands (zero feedback)."""
        self.prior[:] = 0.0
        self.stored[:] = 0.0
        self.saturated[:] = 0

    def torque(self, k: int, z: np.ndarray) -> np.ndarray:
        """Motor torques tau_w (6,) [Nm, motor side] acting in period k, from the state
        z = [qpos, qvel] (only the encoder readings of it unless ``estimator: exact``)."""
        if self.exact:
            post = self.C_exact @ z - self.x_des[k]
            self.readings[k, :6] = post[0::4] + self.y_des[k, :6]
            self.readings[k, 6:] = post[2::4] + self.y_des[k, 6:]
        else:
            th = z[self._mq]
            x = np.concatenate([self._N * th, th - z[self._sq]])
            r = self.enc.read(x, self.noise[k])
            self.readings[k] = r
            post = self.F @ self.prior + self.M @ (r - self.y_des[k])[self.rows]
        self.estimates[k] = post
        u_cmd = -(self.Kx @ post)
        if self.delay:
            u_cmd -= (self.Ku * self.stored.T).sum(axis=1)
            u_act = self.stored[0].copy()
            self.stored[:-1] = self.stored[1:]
            self.stored[-1] = u_cmd
        else:
            u_act = u_cmd
        u = self.u_hold[k] + u_act
        over = np.abs(u) > self.tau_max
        if over.any():
            self.saturated += over
            u = np.clip(u, -self.tau_max, self.tau_max)
        if not self.exact:
            self.prior = self.Ad @ post + self.Bd @ (u - self.u_hold[k])
        return u


def velocity_estimates(ctl: DigitalController, n: int) -> np.ndarray:
    """(n, 6, 4) the controller's posterior estimates of [q_w, dq_w, q, dq] over the first n
    periods (reference + estimated error) [rad, rad/s]."""
    post = ctl.estimates[:n] @ ctl.expand.T if not ctl.exact else ctl.estimates[:n]
    return ctl.ff.x_des[:n] + post.reshape(n, 6, 4)


def sensor_metrics(ctl: DigitalController, results: dict, estimators, period: float) -> dict:
    """metrics.json ``sensors``: per encoder the resolution and the RMS of the rounding
    error over the run (reading - (true angle + noise)) against step / sqrt(12); per joint
    the RMS error of the speed estimates [rad/s] against the filter's predicted sqrt(Pf)."""
    n = len(results["t"])
    if n == 0:
        return {}
    true = np.concatenate([results["q_w"], results["q"]], axis=1)
    rounding = ctl.readings[:n] - (true + ctl.noise[:n])
    step = ctl.enc.step
    est = velocity_estimates(ctl, n)
    err_w = est[:, :, 1] - results["dq_w"]
    err_q = est[:, :, 3] - results["dq"]
    rms = lambda x: np.sqrt(np.mean(x ** 2, axis=0)).tolist()  # noqa: E731
    out = {"encoder_step_rad": {"motor": step[:6].tolist(), "output": step[6:].tolist()},
           "rounding_error_rms_rad": {"motor": rms(rounding[:, :6]), "output": rms(rounding[:, 6:])},
           "rounding_error_rms_expected_rad": (step / np.sqrt(12)).reshape(2, 6).tolist(),
           "noise_std_rad": ctl.enc.noise_std.reshape(2, 6).tolist(),
           "speed_estimate_error_rms": {"motor_rad_s": rms(err_w), "link_rad_s": rms(err_q)}}
    if estimators is not None:
        sd = np.array([e.velocity_std for e in estimators])
        out["speed_estimate_error_predicted"] = {"motor_rad_s": sd[:, 0].tolist(),
                                                 "link_rad_s": sd[:, 1].tolist()}
    return out
