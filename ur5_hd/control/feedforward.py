"""Feedforward of seed section 6.1 and its two extensions, computed offline for the path.

Every mode reduces to the same three steps per joint, with ``tau_link`` [Nm] the torque the
flexspline must apply to the link along the reference:

1. ``tau_link`` --
   * ``report`` (seed 6.1): ``tau_link = J_i ddq_des - tau_g`` with the identified inertia
     J_i and the identified gravity torque tau_g on the link (seed sign: J_i ddq_i = tau_g +
     k_f s). With ``torsion: linear`` this *is* the report's scheme:
     ``q_w_des = N q_des + N J_i ddq_des / k_f - N tau_g / k_f``.
   * ``inverse_dynamics``: ``tau_link = tau_id(q_des, dq_des, ddq_des)``, the rigid
     multibody inverse dynamics (``mj_inverse``; coupling, Coriolis and gravity included).
2. torsion ``s_des`` [rad] that produces it: ``tau_link / k_f`` (``torsion: linear``, k_f =
   K1) or the inverse of the whole K1/K2/K3 curve (``torsion: nonlinear``); its time
   derivatives by the chain rule ``ds = dtau / (dT/ds)``, ``dds = ddtau / (dT/ds)`` (the
   curve is piecewise linear, so dT/ds is the current region's K).
3. wave-generator reference and motor torque (theta = q_w / N)::

       q_w_des   = N (q_des + s_des)
       u_ff      = tau_link / N + B_mw dq_w_des + J_mw ddq_w_des + f_c(dq_w_des / N) / N

   For ``report`` + ``linear`` the first term is ``k_f q_w_des / N^2 - k_f q_des / N``: the
   seed's ``u_ff = k_f q_w_des / N^2 + B_mw dq_w_des - k_f q_des / N + J_mw ddq_w_des``.
   ``f_c`` [Nm, gear output] is the optional Coulomb compensation: the model's asymmetric
   Coulomb torque (wave generator reflected + flexspline), smoothed near zero speed as
   ``c_sym tanh(v / v_s) + (C+ + C-) / 2``.

Derivatives of ``tau_link`` need d3q, d4q (from the trajectory's exact derivatives) and the
time derivatives of tau_g / tau_id along the path. The measured gravity (the default) is a
phase fit whose time derivatives are exact (``tau_g_rates``). The model's gravity and the
inverse dynamics are smooth, exactly computed samples (machine precision), so 7-point (6th
order) finite-difference stencils of the samples are accurate to ~1e-9 of their size; they
are not differences of noisy data.

Zero-order hold: the controller holds each torque for a control period. ``hold: average``
holds the mean of the feedforward over the period (trapezoid of its two end samples, error
O(T^2)), removing the half-period lag that holding the start-of-period sample (``hold:
sample``, the plain ZOH) would put on the feedforward.
"""

from __future__ import annotations

import math
from typing import Literal, NamedTuple

import mujoco
import numpy as np

from ur5_hd.harmonic_drive import HarmonicDrive

FeedforwardMode = Literal["report", "inverse_dynamics"]
TorsionMode = Literal["linear", "nonlinear"]


class Feedforward(NamedTuple):
    """The offline feedforward along the reference (all (n, 6) unless noted).

    Attributes:
        t: (n,) sample times [s].
        q_des, dq_des, ddq_des: link reference [rad, rad/s, rad/s^2].
        tau_link: flexspline torque the reference needs on each link [Nm].
        s_des, ds_des: flexspline torsion reference and its rate [rad, rad/s].
        q_w_des, dq_w_des, ddq_w_des: wave-generator reference [rad, rad/s, rad/s^2].
        u_ff: motor torque at the samples [Nm, motor side].
        u_hold: motor torque held over period k, from t_k to t_k+1 [Nm, motor side].
        friction: Coulomb compensation included in u_ff [Nm, motor side].
        dtau_link: rate of ``tau_link`` [Nm/s].
    """

    t: np.ndarray
    q_des: np.ndarray
    dq_des: np.ndarray
    ddq_des: np.ndarray
    tau_link: np.ndarray
    s_des: np.ndarray
    ds_des: np.ndarray
    q_w_des: np.ndarray
    dq_w_des: np.ndarray
    ddq_w_des: np.ndarray
    u_ff: np.ndarray
    u_hold: np.ndarray
    friction: np.ndarray
    dtau_link: np.ndarray

    @property
    def x_des(self) -> np.ndarray:
        """(n, 6, 4) reference state [q_w, dq_w, q, dq] of every joint."""
        return np.stack([self.q_w_des, self.dq_w_des, self.q_des, self.dq_des], axis=-1)


def fd_weights(offsets: np.ndarray, order: int) -> np.ndarray:
    """Finite-difference weights for the ``order``-th derivative on integer ``offsets``
    (unit spacing), exact for polynomials of degree < len(offsets)."""
    offsets = np.asarray(offsets, dtype=float)
    V = np.vander(offsets, increasing=True).T
    b = np.zeros(len(offsets))
    b[order] = math.factorial(order)
    return np.linalg.solve(V, b)


#: samples of the finite-difference stencils of :func:`sample_derivatives`: a feedforward
#: needs a reference of at least this many samples
STENCIL_POINTS = 7


def sample_derivatives(y: np.ndarray, dt: float, points: int = STENCIL_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives of smooth samples ``y`` (n, ...) spaced ``dt`` [s]:
    central ``points``-point stencils inside, one-sided stencils of the same size near the
    ends (order points-1 for the first derivative, points-2 for the second)."""
    y = np.asarray(y, dtype=float)
    n = len(y)
    if n < points:
        raise ValueError(f"need at least {points} samples for the derivative stencils, got {n}")
    h = points // 2
    d1, d2 = np.empty_like(y), np.empty_like(y)
    c = np.arange(-h, h + 1)
    w1, w2 = fd_weights(c, 1), fd_weights(c, 2)
    for j, off in enumerate(c):
        seg = y[h + off:n - h + off]
        if j == 0:
            d1[h:n - h], d2[h:n - h] = w1[0] * seg, w2[0] * seg
        else:
            d1[h:n - h] += w1[j] * seg
            d2[h:n - h] += w2[j] * seg
    for i in list(range(h)) + list(range(n - h, n)):
        start = min(max(i - h, 0), n - points)
        offs = np.arange(start, start + points) - i
        d1[i] = np.tensordot(fd_weights(offs, 1), y[start:start + points], 1)
        d2[i] = np.tensordot(fd_weights(offs, 2), y[start:start + points], 1)
    return d1 / dt, d2 / dt**2


def inverse_dynamics(rigid_model: mujoco.MjModel, q, dq, ddq) -> np.ndarray:
    """Joint torques of the rigid arm along (q, dq, ddq) (n, 6) [Nm] (``mj_inverse``)."""
    d = mujoco.MjData(rigid_model)
    out = np.empty_like(np.asarray(q, dtype=float))
    for k in range(len(q)):
        d.qpos[:], d.qvel[:], d.qacc[:] = q[k], dq[k], ddq[k]
        mujoco.mj_inverse(rigid_model, d)
        out[k] = d.qfrc_inverse
    return out


def coulomb_compensation(drives, dtheta: np.ndarray, smoothing_speed: float) -> np.ndarray:
    """Torque at the gear output [Nm] that cancels the model's Coulomb friction at output
    speed ``dtheta`` = dq_w / N [rad/s]: ``c_sym tanh(v / v_s) + (C+ + C-) / 2`` with
    C+ = N B_mw+ + B_f+ and C- = N B_mw- + B_f- (equal to C+ / C- away from v = 0)."""
    c_sym = np.array([d.coulomb_symmetric for d in drives])
    mean = np.array([0.5 * (d.output_coulomb_plus + d.output_coulomb_minus) for d in drives])
    return c_sym * np.tanh(dtheta / smoothing_speed) + mean


def compute(traj, drives: tuple[HarmonicDrive, ...], *, mode: FeedforwardMode,
            torsion: TorsionMode, J=None, tau_g=None, tau_g_rates=None, rigid_model=None,
            friction: bool = False, smoothing_speed: float | None = None,
            hold: Literal["average", "sample"] = "average") -> Feedforward:
    """The feedforward along ``traj`` (a :class:`~ur5_hd.trajectory.JointTrajectory`).

    Args:
        traj: Reference with t, q, dq, ddq, d3q, d4q (1 sample per control period).
        drives: The six joints' gears.
        mode: ``report`` (needs ``J`` (6,) [kg m^2] and ``tau_g`` (n, 6) [Nm]) or
            ``inverse_dynamics`` (needs ``rigid_model``).
        tau_g_rates: ``(dtau_g, ddtau_g)`` (n, 6) [Nm/s, Nm/s^2] when tau_g comes from a
            function of time with exact derivatives (the measured gravity's phase fit);
            None: the stencils of :func:`sample_derivatives` on the samples.
        torsion: ``linear`` (k_f = K1) or ``nonlinear`` (inverse K1/K2/K3 curve).
        friction: Add the Coulomb compensation.
        smoothing_speed: v_s of the compensation [rad/s at the gear output]
            (``control.friction_smoothing_speed``; required with ``friction``).
        hold: ``average`` or ``sample`` (module docstring).
    """
    t = np.asarray(traj.t, dtype=float)
    dt = float(t[1] - t[0])
    q, dq, ddq = (np.asarray(a, dtype=float) for a in (traj.q, traj.dq, traj.ddq))
    if mode == "report":
        if J is None or tau_g is None:
            raise ValueError("the report feedforward needs J and tau_g")
        J = np.asarray(J, dtype=float)
        tau_g = np.asarray(tau_g, dtype=float)
        dg, ddg = (sample_derivatives(tau_g, dt) if tau_g_rates is None
                   else (np.asarray(r, dtype=float) for r in tau_g_rates))
        tau = J * ddq - tau_g
        dtau = J * np.asarray(traj.d3q) - dg
        ddtau = J * np.asarray(traj.d4q) - ddg
    elif mode == "inverse_dynamics":
        if rigid_model is None:
            raise ValueError("the inverse-dynamics feedforward needs the rigid model")
        tau = inverse_dynamics(rigid_model, q, dq, ddq)
        dtau, ddtau = sample_derivatives(tau, dt)
    else:
        raise ValueError(f"unknown feedforward mode {mode!r}")
    N = np.array([d.ratio for d in drives])
    Jm = np.array([d.rotor_inertia for d in drives])
    Bm = np.array([d.friction.wg_viscous for d in drives])
    if torsion == "linear":
        k = np.array([d.gear.K1 for d in drives])
        s = tau / k
        slope = np.broadcast_to(k, tau.shape)
    elif torsion == "nonlinear":
        s = np.column_stack([d.curve.torsion(tau[:, i]) for i, d in enumerate(drives)])
        slope = np.column_stack([d.curve.slope(s[:, i]) for i, d in enumerate(drives)])
    else:
        raise ValueError(f"unknown torsion mode {torsion!r}")
    ds, dds = dtau / slope, ddtau / slope
    q_w = N * (q + s)
    dq_w = N * (dq + ds)
    ddq_w = N * (ddq + dds)
    if friction and smoothing_speed is None:
        raise ValueError("the friction compensation needs smoothing_speed "
                         "(control.friction_smoothing_speed)")
    fc = (coulomb_compensation(drives, dq_w / N, smoothing_speed) / N if friction
          else np.zeros_like(tau))
    u = tau / N + Bm * dq_w + Jm * ddq_w + fc
    if hold == "average":
        u_hold = u.copy()
        u_hold[:-1] = 0.5 * (u[:-1] + u[1:])
    elif hold == "sample":
        u_hold = u.copy()
    else:
        raise ValueError(f"unknown hold {hold!r}")
    return Feedforward(t, q, dq, ddq, tau, s, ds, q_w, dq_w, ddq_w, u, u_hold, fc, dtau)


def plant_torsion(drives, tau_link, dtau_link) -> tuple[np.ndarray, np.ndarray]:
    """Torsion [rad] and torsion rate [rad/s] the *real* K1/K2/K3 curve needs for the link
    torque ``tau_link`` (..., 6) [Nm] and its rate ``dtau_link`` [Nm/s]: ``s = phi(tau)``,
    ``ds = dtau / (dT/ds)(s)``. Equal to ``s_des, ds_des`` of ``torsion: nonlinear``; with
    ``torsion: linear`` the feedforward's ``s_des = tau / K1`` differs from it outside the
    K1 region (the report scheme's error), but the plant itself twists by this much."""
    tau = np.asarray(tau_link, dtype=float)
    s = np.stack([d.curve.torsion(tau[..., i]) for i, d in enumerate(drives)], axis=-1)
    slope = np.stack([d.curve.slope(s[..., i]) for i, d in enumerate(drives)], axis=-1)
    return s, np.asarray(dtau_link, dtype=float) / slope
