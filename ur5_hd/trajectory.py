"""The desired workspace trajectory (seed section 3): an ellipse at fixed height and
orientation, traversed with a phase profile phi(t).

Path (geometric, depends on the phase only)::

    p(phi) = (cx + a cos phi, cy + b sin phi, h)            [m]
    R      = Rz(yaw) Ry(pitch) Rx(roll)                      (fixed)
    d^k p / dphi^k = (a cos(phi + k pi/2), b sin(phi + k pi/2), 0)

Phase profile (``phi0`` the start phase, ``s = +-1`` the direction, ``w`` the angular
velocity, ``T`` the ramp time, ``u = t / T``)::

    abrupt:  dphi/dt = s w                                    for t >= 0 (the seed report)
    smooth:  dphi/dt = s w g(u),  g(u) = 126u^5 - 420u^6 + 540u^7 - 315u^8 + 70u^9  (u < 1)
             phi     = phi0 + s w T G(u),  G(u) = int_0^u g = 21u^6 - 60u^7 + 67.5u^8 - 35u^9 + 7u^10
             and dphi/dt = s w after the ramp (G(1) = 1/2, so phi = phi0 + s w (t - T/2)).

``g`` is the degree-9 smoothstep: g(0) = 0, g(1) = 1 and g', g'', g''', g'''' vanish at both
ends, so phi is C^5 and the joint trajectory's 4th derivative (used by the feedforward) is
continuous. The run lasts ``T + laps * 2 pi / w`` (``laps * 2 pi / w`` for abrupt), sampled
every ``sample_period`` from t = 0 to the end inclusive.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.polynomial import Polynomial

from ur5_hd.config import TrajectoryConfig

#: Degree-9 smoothstep g(u) (coefficients of u^0..u^9) and its antiderivative G.
SMOOTHSTEP = Polynomial([0, 0, 0, 0, 0, 126, -420, 540, -315, 70])
SMOOTHSTEP_INTEGRAL = SMOOTHSTEP.integ()


class JointTrajectory(NamedTuple):
    """Desired joint trajectory sampled at ``t`` (see :func:`ur5_hd.ik.solve_trajectory`)."""

    t: np.ndarray        #: (n,) sample times [s]
    q: np.ndarray        #: (n, 6) joint angles [rad]
    dq: np.ndarray       #: (n, 6) joint velocities [rad/s]
    ddq: np.ndarray      #: (n, 6) joint accelerations [rad/s^2]
    d3q: np.ndarray      #: (n, 6) joint jerks [rad/s^3]
    d4q: np.ndarray      #: (n, 6) 4th derivatives [rad/s^4]
    pos_des: np.ndarray  #: (n, 3) desired flange position [m]
    rot_des: np.ndarray  #: (n, 3, 3) desired flange orientation (world <- flange)


class Phase(NamedTuple):
    """Phase phi(t) [rad] and its time derivatives [rad/s^k], each (n,)."""

    phi: np.ndarray
    d1: np.ndarray
    d2: np.ndarray
    d3: np.ndarray
    d4: np.ndarray


class DesiredPath(NamedTuple):
    """Samples of the desired flange motion."""

    t: np.ndarray          #: (n,) sample times [s]
    phase: Phase           #: phase and its derivatives
    pos: np.ndarray        #: (n, 3) flange position [m]
    rot: np.ndarray        #: (3, 3) fixed flange orientation (world <- flange)


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """Rotation ``Rz(yaw) Ry(pitch) Rx(roll)`` for ``rpy = (roll, pitch, yaw)`` [rad]."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def ramp_time(cfg: TrajectoryConfig) -> float:
    """Duration of the start ramp [s] (0 for ``start: abrupt``)."""
    return cfg.ramp_time if cfg.start == "smooth" else 0.0


def duration(cfg: TrajectoryConfig) -> float:
    """Total duration: the start ramp plus ``laps`` laps at speed [s]."""
    return ramp_time(cfg) + cfg.laps * 2 * np.pi / cfg.angular_velocity


def sample_count(cfg: TrajectoryConfig) -> int:
    """Number of samples from t = 0 to :func:`duration` inclusive."""
    return int(np.floor(duration(cfg) / cfg.sample_period + 1e-9)) + 1


def sample_times(cfg: TrajectoryConfig, count: int | None = None) -> np.ndarray:
    """Sample times ``k * sample_period`` from 0 to :func:`duration` inclusive [s], or the
    first ``count`` of them (the same values)."""
    n = sample_count(cfg) if count is None else count
    return np.arange(n) * cfg.sample_period


def phase(cfg: TrajectoryConfig, t: np.ndarray) -> Phase:
    """Phase profile phi(t) and its first four time derivatives (module docstring)."""
    t = np.asarray(t, dtype=float)
    sw = cfg.sign * cfg.angular_velocity
    phi0 = cfg.start_phase
    T = ramp_time(cfg)
    phi = phi0 + sw * (t - T / 2)
    d1 = np.full_like(t, sw)
    d2, d3, d4 = np.zeros_like(t), np.zeros_like(t), np.zeros_like(t)
    if T > 0:
        ramp = t < T
        u = np.clip(t[ramp] / T, 0.0, 1.0)
        phi[ramp] = phi0 + sw * T * SMOOTHSTEP_INTEGRAL(u)
        d1[ramp] = sw * SMOOTHSTEP(u)
        d2[ramp] = sw / T * SMOOTHSTEP.deriv(1)(u)
        d3[ramp] = sw / T ** 2 * SMOOTHSTEP.deriv(2)(u)
        d4[ramp] = sw / T ** 3 * SMOOTHSTEP.deriv(3)(u)
    return Phase(phi, d1, d2, d3, d4)


def ellipse_position(cfg: TrajectoryConfig, phi: np.ndarray, order: int = 0) -> np.ndarray:
    """``d^order p / dphi^order`` at phases ``phi`` [rad]: (n, 3) [m/rad^order]."""
    phi = np.asarray(phi, dtype=float)
    (cx, cy), (a, b) = cfg.center, cfg.semi_axes
    ang = phi + order * np.pi / 2
    out = np.empty(phi.shape + (3,))
    out[..., 0] = a * np.cos(ang) + (cx if order == 0 else 0.0)
    out[..., 1] = b * np.sin(ang) + (cy if order == 0 else 0.0)
    out[..., 2] = cfg.height if order == 0 else 0.0
    return out


def orientation(cfg: TrajectoryConfig) -> np.ndarray:
    """The fixed desired flange orientation (3, 3), world <- flange."""
    return rpy_matrix(cfg.orientation_rpy)


def desired_path(cfg: TrajectoryConfig, count: int | None = None) -> DesiredPath:
    """Sample the desired flange motion at :func:`sample_times` (the first ``count``)."""
    t = sample_times(cfg, count)
    ph = phase(cfg, t)
    return DesiredPath(t, ph, ellipse_position(cfg, ph.phi), orientation(cfg))
