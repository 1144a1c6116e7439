"""Velocity estimation from the encoders: a steady-state Kalman filter per joint, and the
joint's whole digital law (estimator + LQR gain + input delay) as a linear system.

Model (seed section 5, ZOH at the control period T, in error coordinates e = x - x_des:
the reference satisfies the model with the feedforward, so the error obeys the same model
driven by the feedback torque alone)::

    e[k+1] = Ad e[k] + Bd_u u_fb[k] + Bd w[k],     w = [w_motor, w_link] [Nm]
    y[k]   = C e[k] + v[k],                        y = [q_w, q] - [q_w_des, q_des] [rad]

``w`` is white process noise, a torque held over each period on the motor (std
``process_noise_motor_torque`` [Nm, motor side]) and on the link (std
``process_noise_link_torque`` [Nm]): what the per-joint model leaves out (friction, the
other joints' coupling, gravity and inertia errors). ``v`` is the encoders' noise, variance
step^2 / 12 + std^2 (:mod:`ur5_hd.control.sensors`). ``control.dlqe`` gives the predictor
gain L and the a-priori covariance P; the filter runs in the current-estimate form (the
torque of period k uses the reading of sample k)::

    e_prior[k] = Ad e_post[k-1] + Bd_u u_act[k-1]
    e_post[k]  = e_prior[k] + M (y[k] - C e_prior[k]),    M = P C' (C P C' + R)^-1 (L = Ad M)

with the posterior covariance ``Pf = (I - M C) P`` (its [1, 1] and [3, 3] entries are the
predicted variances of the motor and link speed errors [rad^2/s^2]). A joint designed
without link feedback (``control.link_feedback`` false: spring mode above the Nyquist
frequency) is estimated as the rigid joint on ``[q_w, dq_w]`` from its motor encoder alone.

Delay: with ``d = control.delay_samples`` the torque computed from sample k acts in period
k + d; the controller stores the last d commands, the LQR gain has d more entries on them
(:func:`ur5_hd.control.lqr.delay_augmented`) and the estimator is driven by the torque that
acts (the oldest stored one).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.linalg

from ur5_hd.control.linear_model import JointModel, zoh
from ur5_hd.control.lqr import rigid_zoh, s_plane


class JointEstimator(NamedTuple):
    """Steady-state Kalman filter of one joint.

    Attributes:
        Ad: (ne, ne) ZOH state matrix of the estimator's model; Bd: (ne, 1) its torque input.
        G: (ne, 2) process-noise input of ``[w_motor, w_link]`` [per Nm].
        C: (ny, ne) measurement matrix (rows: q_w, then q if read).
        Qn: (2, 2) process noise covariance [Nm^2]; Rn: (ny, ny) measurement noise [rad^2].
        L: (ne, ny) predictor gain (``control.dlqe``); M: (ne, ny) filter gain, L = Ad M.
        P: (ne, ne) a-priori error covariance; Pf: (ne, ne) posterior error covariance.
        poles: (ne,) estimator poles eig(Ad - L C) (discrete).
        rigid: True for the rigid-joint estimator on [q_w, dq_w].
        N: Gear ratio [1].
    """

    Ad: np.ndarray
    Bd: np.ndarray
    G: np.ndarray
    C: np.ndarray
    Qn: np.ndarray
    Rn: np.ndarray
    L: np.ndarray
    M: np.ndarray
    P: np.ndarray
    Pf: np.ndarray
    poles: np.ndarray
    rigid: bool
    N: float

    @property
    def n(self) -> int:
        """Number of estimator states (4, or 2 for the rigid joint)."""
        return self.Ad.shape[0]

    @property
    def velocity_std(self) -> np.ndarray:
        """(2,) predicted RMS error of the posterior motor and link speed estimates
        [rad/s] (sqrt of Pf; rigid joint: dq = dq_w / N)."""
        if self.rigid:
            s = np.sqrt(self.Pf[1, 1])
            return np.array([s, s / self.N])
        return np.sqrt(np.array([self.Pf[1, 1], self.Pf[3, 3]]))

    @property
    def expand(self) -> np.ndarray:
        """(4, ne) map from the estimator's states to [q_w, dq_w, q, dq] (rigid: q = q_w / N)."""
        if not self.rigid:
            return np.eye(4)
        return np.array([[1.0, 0.0], [0.0, 1.0], [1.0 / self.N, 0.0], [0.0, 1.0 / self.N]])


def design_joint(model: JointModel, period: float, motor_var: float, output_var: float,
                 motor_torque_std: float, link_torque_std: float,
                 link_feedback: bool = True) -> JointEstimator:
    """Kalman filter of one joint (see the module docstring).

    Args:
        model: Section 5's model with the controller's J_i.
        period: Control period T [s].
        motor_var, output_var: Measurement noise variances of q_w and q [rad^2].
        motor_torque_std: Process noise on the motor [Nm, motor side], held per period.
        link_torque_std: Process noise on the link [Nm], held per period.
        link_feedback: False: the rigid joint on [q_w, dq_w], motor encoder only.
    """
    import control  # python-control: imported on use (slow import)

    Qn = np.diag([motor_torque_std ** 2, link_torque_std ** 2])
    if link_feedback:
        Ad, Bfull = zoh(model.A, model.B, period)          # inputs [tau_w, tau_g]
        Bd, G = Bfull[:, :1], Bfull
        C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
        Rn = np.diag([motor_var, output_var])
    else:
        Ad, Bd = rigid_zoh(model, period)
        G = Bd @ np.array([[1.0, 1.0 / model.N]])          # link torque reflected: / N
        C = np.array([[1.0, 0.0]])
        Rn = np.array([[motor_var]])
    W = G @ Qn @ G.T                                        # process noise on the states
    L, P, _ = control.dlqe(Ad, np.eye(Ad.shape[0]), C, 0.5 * (W + W.T), Rn)
    L, P = np.asarray(L, float), np.asarray(P, float)
    S = C @ P @ C.T + Rn
    M = scipy.linalg.solve(S, C @ P, assume_a="pos").T      # P C' S^-1
    Pf = (np.eye(Ad.shape[0]) - M @ C) @ P
    Pf = 0.5 * (Pf + Pf.T)
    poles = np.linalg.eigvals(Ad - L @ C)
    poles = poles[np.argsort(-np.abs(poles), kind="stable")]
    return JointEstimator(Ad, Bd, G, C, Qn, Rn, L, M, P, Pf, poles, not link_feedback,
                          float(model.N))


def design(models, sensors, period: float, link_feedback) -> tuple[JointEstimator, ...]:
    """The six joints' filters for the ``control.sensors`` section ``sensors``."""
    return tuple(design_joint(m, period, sensors.motor_variance, sensors.output_variance,
                              sensors.process_noise_motor_torque[i],
                              sensors.process_noise_link_torque[i], bool(link_feedback[i]))
                 for i, m in enumerate(models))


# ---- the joint's digital law as a linear system ---------------------------------------

class Law(NamedTuple):
    """A discrete linear controller ``xi' = Ac xi + Bc y``, ``u = Cc xi + Dc y``: input the
    joint's reading error y, output the torque that acts in the period (feedback part).

    Attributes:
        Ac, Bc, Cc, Dc: the matrices (xi: estimator prior then the stored commands).
        rows: which of [q_w, dq_w, q, dq] the input y is (exact: all four; Kalman: q_w, q;
            rigid Kalman: q_w).
    """

    Ac: np.ndarray
    Bc: np.ndarray
    Cc: np.ndarray
    Dc: np.ndarray
    rows: tuple


def joint_law(K: np.ndarray, est: JointEstimator | None, delay: int) -> Law:
    """The law of one joint: gain ``K`` (4 + delay,) for u_fb = -K [e; stored commands],
    filter ``est`` (None: exact states, y = e), ``delay`` periods (module docstring)."""
    K = np.asarray(K, float)
    Kx, Ku = K[:4], K[4:]
    d = int(delay)
    if est is None:                                     # y = e = [q_w, dq_w, q, dq]
        ne, ny, rows = 0, 4, (0, 1, 2, 3)
        Ke = np.zeros((1, 0))
        Ky = Kx[None, :]                                # u_cmd = -Ky y - Ku b
        F = np.zeros((0, 0))
        Mg = np.zeros((0, ny))
        Ae, Be = np.zeros((0, 0)), np.zeros((0, 1))
    else:
        ne = est.n
        rows = (0, 2) if not est.rigid else (0,)
        ny = len(rows)
        Kxe = Kx[None, :] @ est.expand                  # gain on the estimator's states
        F = np.eye(ne) - est.M @ est.C
        Mg = est.M
        Ke = Kxe @ F                                    # u_cmd = -Ke prior - Ky y - Ku b
        Ky = Kxe @ Mg
        Ae, Be = est.Ad, est.Bd
    nx = ne + d
    Ac = np.zeros((nx, nx))
    Bc = np.zeros((nx, ny))
    Cc = np.zeros((1, nx))
    Dc = np.zeros((1, ny))
    if d == 0:
        Cc[:, :ne] = -Ke
        Dc[:] = -Ky
        Ac[:ne, :ne] = Ae @ F + Be @ Cc[:, :ne]
        Bc[:ne] = Ae @ Mg + Be @ Dc
    else:
        Cc[0, ne] = 1.0                                 # acts: the oldest stored command
        Ac[:ne, :ne] = Ae @ F
        Ac[:ne, ne:ne + 1] = Be
        Bc[:ne] = Ae @ Mg
        Ac[ne:nx - 1, ne + 1:nx] = np.eye(d - 1)        # shift the stored commands
        Ac[nx - 1, :ne] = -Ke[0]                        # newest = u_cmd
        Ac[nx - 1, ne:] = -Ku
        Bc[nx - 1] = -Ky[0]
    return Law(Ac, Bc, Cc, Dc, rows)


def arm_law(laws, C: np.ndarray):
    """The six joint laws on MuJoCo's tangent state z: ``(Ac, Bc, Cc, Dc)`` with
    y_i = C[i, rows_i] z (``C``: (6, 4, nz) from :func:`ur5_hd.control.lqr.measurement_matrix`),
    block-diagonal over the joints; the form :func:`ur5_hd.control.lqr.coupled_check` takes."""
    Ac = scipy.linalg.block_diag(*[lw.Ac for lw in laws])
    Cc = scipy.linalg.block_diag(*[lw.Cc for lw in laws])
    nz = C.shape[2]
    Cy = [C[i, list(lw.rows)] for i, lw in enumerate(laws)]
    Bc = np.vstack([lw.Bc @ c for lw, c in zip(laws, Cy)]) if Ac.size else np.zeros((0, nz))
    Dc = np.vstack([lw.Dc @ c for lw, c in zip(laws, Cy)])
    if not Ac.size:
        Ac = np.zeros((0, 0))
        Cc = np.zeros((len(laws), 0))
    return Ac, Bc, Cc, Dc


def format_estimators(ests, period: float) -> list[str]:
    """Printout lines of the filters: gains, poles, predicted speed errors."""
    lines = ["velocity estimator (steady-state Kalman filter, control.dlqe on the ZOH model; "
             "e_post = e_prior + M (y - C e_prior)):"]
    for i, e in enumerate(ests):
        zeta, f = s_plane(e.poles, period)
        keep = e.poles.imag >= 0
        poles = ", ".join(f"|z|={abs(p):.5f} ({fr:.1f} Hz, zeta={z:.2f})"
                          for p, z, fr in zip(e.poles[keep], zeta[keep], f[keep]))
        M = np.array2string(e.M, precision=4, max_line_width=200).replace("\n", "")
        sd = e.velocity_std
        lines.append(f"  joint {i + 1}{' (rigid, motor encoder)' if e.rigid else ''}: M={M}")
        lines.append(f"           poles: {poles}; predicted speed error RMS: motor "
                     f"{sd[0]:.3g} rad/s, link {sd[1]:.3g} rad/s")
    return lines
