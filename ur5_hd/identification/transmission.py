"""Transmission-error experiment on the simulated gear, as the datasheet measures it.

Datasheet (transmission accuracy): the linearity error between input and output angle over
one complete output turn, measured without direction reversal; its value is the sum of the
largest positive and negative deviations, the peak-to-peak of::

    error(q_w) = q - q_w / N        [rad, output side]

(``q`` the output angle, ``q_w`` the input (wave-generator) angle, both from their encoders).

Each gear size (one drive of that size, :func:`ur5_hd.model.build_drive_rig`) runs with its
**output unloaded** (only a flange of inertia ``transmission_output_inertia`` [kg m^2]) and
its input driven by the rig's drive controller (:mod:`ur5_hd.identification.rig`, the PD on
the gear-output angle) at a **slow constant speed**: one output turn in
``transmission_turn_time`` [s], reached from rest with a quintic smoothstep in speed over
``transmission_ramp_time`` [s]. The constant-speed part covers the input angles
q_w / N in [-pi, pi) (the motor joint's range is +-2 pi), one output turn, recorded once per
control period.

The turn is run once each way and the two readings averaged (:func:`both_ways`): at a
finite speed the flexspline's damper, which acts on the MuJoCo torsion q_w/N - q, lags the
output behind the kinematic error by (c / K1) de/dt (0.24 ms on the HFUS-20: 7 % of the
twice-per-wave-generator-turn component at 4 s per turn); the lag changes sign with the
direction, the kinematic error does not.

``transmission.npz`` holds for each size key (``hfus20``, ``hfus14``) ``motor_angle_<size>``
[rad, motor side] (increasing, one output turn: N wave-generator turns) and
``error_<size>`` [rad, output side] (both directions averaged), ``error_forward_<size>``
(the forward turn alone, on the same angles), ``motor_angle_backward_<size>`` /
``error_backward_<size>`` (the backward turn), plus ``peak_to_peak_<size>`` [rad] of
``error_<size>``.
:func:`error_map` turns a measured table into the periodic map the controller interpolates.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ur5_hd.arm import Arm
from ur5_hd.cache import cached
from ur5_hd.config import RobotConfig, ScenarioConfig
from ur5_hd.identification import rig
from ur5_hd.identification.stiffness import ARCMIN, gear_joints, size_key
from ur5_hd.io import atomic_savez
from ur5_hd.model import build_drive_rig
from ur5_hd.progress import Progress

ALGORITHM = "transmission-2"
#: identification fields the experiment reads (its cache key: these, the robot and the
#: control period)
KEY_FIELDS = ("transmission_turn_time", "transmission_ramp_time",
              "transmission_output_inertia", "drive_bandwidth", "drive_damping")


class Turn(NamedTuple):
    """One output turn at constant speed, unloaded.

    Attributes:
        motor_angle: Input angle q_w [rad, motor side] (n,), increasing.
        error: q - q_w / N [rad, output side] (n,).
    """

    motor_angle: np.ndarray
    error: np.ndarray


def reference(t: float, speed: float, ramp: float, start: float) -> tuple[float, float, float]:
    """Gear-output reference angle, speed, acceleration [rad, rad/s, rad/s^2] at ``t`` [s]:
    from rest at ``start`` [rad], speed rising as a quintic smoothstep over ``ramp`` [s] to
    ``speed`` [rad/s], then constant."""
    if t >= ramp:
        return start + speed * (0.5 * ramp + (t - ramp)), speed, 0.0
    u = t / ramp
    return (start + speed * ramp * (2.5 * u**4 - 3 * u**5 + u**6),
            speed * u**3 * (10 - 15 * u + 6 * u**2), speed / ramp * 30 * u**2 * (1 - u)**2)


def transmission_rig(robot: RobotConfig, gear_name: str, output_inertia: float) -> Arm:
    """The unloaded drive rig of ``gear_name`` (input free, driven by its motor)."""
    joint = gear_joints(robot)[gear_name]
    return Arm(build_drive_rig(robot, joint, output_inertia), robot, "native")


def run_turn(arm: Arm, config: ScenarioConfig, name: str = "transmission turn",
             direction: float = 1.0) -> Turn:
    """Drive the rig's input through one output turn (module docstring) in ``direction``
    (+1: q_w increasing from -pi N, -1: decreasing from +pi N) and record the input angle
    and the error at the end of every control period of the turn (returned with the input
    angle increasing)."""
    ident = config.identification
    period, nsub = config.control_period, rig.steps_per_period(config)
    gains = rig.drive_gains(arm, ident)
    speed = direction * 2 * np.pi / ident.transmission_turn_time
    ramp = ident.transmission_ramp_time
    start = -direction * np.pi - 0.5 * speed * ramp   # the constant speed begins at -+pi
    rig.start(arm, np.array([start]))
    n_ramp = int(np.ceil(ramp / period))
    # the input lags its reference by a constant at constant speed: run on until it has
    # covered one whole turn, with a margin of one period
    n = n_ramp + int(np.ceil(ident.transmission_turn_time / period)) + 2
    N = float(arm.ratio[0])
    qw, err = np.empty(n), np.empty(n)
    bound = rig.torsion_bound(arm)
    for k in range(n):
        th, dth, ddth = reference(k * period, speed, ramp, start)
        rig.motor_command(arm, gains, np.array([th]), np.array([dth]), np.array([ddth]))
        arm.step(nsub)
        rig.check(arm, name, (k + 1) * period, bound)
        qw[k] = arm.q_w[0]
        err[k] = arm.q[0] - arm.q_w[0] / N
    if direction < 0:
        qw, err = -qw, err                             # walk the turn as if increasing
    first = n_ramp + int(np.argmax(qw[n_ramp:] >= -np.pi * N))
    last = first + int(np.searchsorted(qw[first:], qw[first] + 2 * np.pi * N))
    qw, err = qw[first:last].copy(), err[first:last].copy()
    if direction < 0:
        qw, err = -qw[::-1], err[::-1]
    return Turn(qw, err)


def both_ways(forward: Turn, backward: Turn) -> Turn:
    """The error of the two directions averaged on the forward turn's input angles (the
    backward turn interpolated there, periodically): the rate-dependent part of a slow
    turn's reading -- the damper's lag (c / K1) de/dt, of opposite sign in the two
    directions -- cancels, the kinematic error stays."""
    N_period = forward.motor_angle[-1] - forward.motor_angle[0]
    x = backward.motor_angle
    period = 2 * np.pi * round(N_period / (2 * np.pi))
    back = np.interp(np.mod(forward.motor_angle - x[0], period), x - x[0], backward.error,
                     period=period)
    return Turn(forward.motor_angle, 0.5 * (forward.error + back))


def peak_to_peak(turn: Turn) -> float:
    """The datasheet's transmission accuracy: largest minus smallest error over the turn
    [rad, output side]."""
    return float(np.max(turn.error) - np.min(turn.error))


# ---- the controller's use of the table ---------------------------------------------------

class ErrorMap(NamedTuple):
    """A measured transmission error as a periodic map of the input angle: one output turn
    (period 2 pi N in q_w), the mean removed (a constant offset of the output is no
    transmission error: at zero torque it cannot be told from the hysteresis' residual
    torsion), interpolated by a periodic cubic spline (so that its slope de/dq_w, with which
    the spring acts back on the rotor, is continuous).

    Attributes:
        ratio: N [1]; spline: the scipy ``CubicSpline`` on q_w in [0, 2 pi N].
    """

    ratio: float
    spline: object

    def __call__(self, q_w, nu: int = 0) -> np.ndarray:
        """e(q_w) [rad, output side] (``nu`` = 1: de/dq_w [1]; 2: [1/rad]) at ``q_w`` [rad]."""
        period = 2 * np.pi * self.ratio
        return self.spline(np.mod(np.asarray(q_w, float), period), nu)


def error_map(motor_angle, error, ratio: float) -> ErrorMap:
    """:class:`ErrorMap` of a measured table (``motor_angle`` [rad] increasing over one output
    turn, ``error`` [rad]) of a gear of ratio N = ``ratio``."""
    from scipy.interpolate import CubicSpline

    period = 2 * np.pi * ratio
    x = np.mod(np.asarray(motor_angle, float), period)
    e = np.asarray(error, float) - np.mean(error)
    order = np.argsort(x, kind="stable")
    x, e = x[order], e[order]
    keep = np.concatenate([[True], np.diff(x) > 0])
    x, e = x[keep], e[keep]
    xs = np.concatenate([x, [x[0] + period]])
    es = np.concatenate([e, [e[0]]])
    return ErrorMap(float(ratio), CubicSpline(xs, es, bc_type="periodic"))


def joint_maps(arrays: dict[str, np.ndarray], robot: RobotConfig) -> list[ErrorMap]:
    """The measured map of each joint's gear size (6 maps) from ``transmission.npz``."""
    maps = {}
    out = []
    for g in robot.joint_gears:
        if g not in maps:
            key = size_key(g)
            maps[g] = error_map(arrays[f"motor_angle_{key}"], arrays[f"error_{key}"],
                                robot.gears[g].ratio)
        out.append(maps[g])
    return out


# ---- the experiment ----------------------------------------------------------------------

def cache_key(config: ScenarioConfig) -> str:
    """Digest of every input: the robot, the control period [s] and :data:`KEY_FIELDS`."""
    return rig.gear_experiment_key(ALGORITHM, config, KEY_FIELDS)


def _compute(config: ScenarioConfig, quiet: bool) -> dict[str, np.ndarray]:
    robot, ident = config.robot, config.identification
    sizes = list(gear_joints(robot))
    bar = Progress("identify transmission", len(sizes), quiet=quiet)
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(sizes):
        arm = transmission_rig(robot, name, ident.transmission_output_inertia)
        fwd = run_turn(arm, config, f"{name} transmission-error turn (forward)", 1.0)
        bwd = run_turn(arm, config, f"{name} transmission-error turn (backward)", -1.0)
        turn = both_ways(fwd, bwd)
        key = size_key(name)
        out[f"motor_angle_{key}"], out[f"error_{key}"] = turn
        out[f"error_forward_{key}"] = fwd.error
        out[f"motor_angle_backward_{key}"], out[f"error_backward_{key}"] = bwd
        out[f"peak_to_peak_{key}"] = np.array(peak_to_peak(turn))
        bar.update(j + 1)
    bar.done()
    return out


def identify_transmission(config: ScenarioConfig, *, use_cache: bool = True,
                          quiet: bool = True) -> dict[str, np.ndarray]:
    """Run (or read from the cache) one unloaded output turn of every gear size; the arrays
    of ``transmission.npz`` (module docstring)."""
    config = rig.at_converged_step(config)
    arrays, _ = cached("transmission", cache_key(config), lambda: _compute(config, quiet),
                       enabled=use_cache)
    return arrays


def size_keys(arrays: dict[str, np.ndarray]) -> list[str]:
    """The size keys present in the arrays of ``transmission.npz``, in file order."""
    return [k[len("peak_to_peak_"):] for k in arrays if k.startswith("peak_to_peak_")]


def write_transmission(directory: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``transmission.npz`` into ``directory``."""
    return atomic_savez(Path(directory) / "transmission.npz", **arrays)
