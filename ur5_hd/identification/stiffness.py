"""Torsional stiffness experiment on the simulated gear, as the datasheet measures it.

Each gear size of the arm (one drive of that size, :func:`ur5_hd.model.build_drive_rig`) is
put on a rig with its **input locked** (the wave generator held at its zero angle) and a
**torque applied at the output**, ramped quasi-statically through one loop::

    T(t) = T_peak sin(5 pi/2 u(t / D)),   u(x) = x^3 (10 - 15 x + 6 x^2)   (0 <= t <= D)

i.e. 0 -> +T_peak -> -T_peak -> +T_peak in time order, with zero torque rate at the start and
at the turning points (``D`` = ``identification.stiffness_loop_time``). Two loops per size:
T_peak = TR, the repeated peak torque (all three stiffness regions: K1/K2/K3), and T_peak =
TN, the rated torque (the datasheet's hysteresis and lost-motion measurement). What is
recorded once per control period is what a stiffness rig reads: the torque on the output
[Nm] (the rig's load cell, between the rig, which has a damper against ringing, and the
output flange) and the output angle relative to the input, ``(q - q_0) - (q_w - q_w0) / N`` [rad] (both
encoders zeroed at the start; with the input locked the second term stays ~1e-10 rad).

Read-back (:func:`read_back`), from the recorded loop alone (no model function):

* the two closed branches of the loop (unloading +T -> -T, loading -T -> +T), each
  interpolated on a torque grid; their mean is the loop's centre line;
* K1, K2, K3: the inverse slopes of straight lines fitted to the centre line in the inner
  80 % of each region's torque band (0..T1, T1..T2, T2..T_peak; the datasheet's regions),
  both signs together (the curve is odd);
* hysteresis loss: the loop's width (unloading minus loading branch) at zero torque
  (datasheet: the torsion difference at zero torque after loading to +-TN);
* lost motion: the torsion swept between +TL and -TL, TL = ``lost_motion_torque`` x TN,
  taken between the loop's outer points: unloading branch at +TL minus loading branch at
  -TL. Without hysteresis it is 2 TL / K1.

``stiffness.npz`` holds for each size key ``<size>`` (``hfus20``, ``hfus14``): ``t_<size>``,
``torque_<size>`` [Nm], ``torsion_<size>`` [rad] (the TR loop), ``t_rated_<size>``,
``torque_rated_<size>``, ``torsion_rated_<size>`` (the TN loop), and the read-back
``K_<size>`` (3,) [Nm/rad], ``hysteresis_loss_<size>`` [rad], ``lost_motion_<size>`` [rad]
(the last two from the TN loop), ``lost_motion_torque_<size>`` TL [Nm].
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from ur5_hd.arm import Arm
from ur5_hd.cache import cached
from ur5_hd.config import RobotConfig, ScenarioConfig
from ur5_hd.identification import rig
from ur5_hd.io import atomic_savez
from ur5_hd.model import build_drive_rig
from ur5_hd.progress import Progress

ALGORITHM = "stiffness-1"
#: identification fields the stiffness experiment reads (its cache key: these, the robot
#: and the control period)
KEY_FIELDS = ("stiffness_loop_time", "stiffness_dwell_time", "stiffness_output_inertia",
              "lost_motion_torque")
#: share of each region's torque band left out at either end of a slope fit [1] (the
#: corners of the curve and the branches' turning points; a loop's branch sticks for a
#: while after its turning point, up to 10 slip torques with a Maxwell-slip element of
#: stiffness K1/4: 25 % of the HFUS-14's K3 band)
BAND_MARGIN = 0.25
#: radians per arcminute
ARCMIN = np.pi / (180 * 60)


class Loop(NamedTuple):
    """One quasi-static torque loop on the locked-input rig (time order).

    Attributes:
        t: Reading times [s] (n,).
        torque: Torque applied at the output [Nm] (n,).
        torsion: Output angle relative to the input, zeroed at the start [rad] (n,).
    """

    t: np.ndarray
    torque: np.ndarray
    torsion: np.ndarray


class Reading(NamedTuple):
    """What the loops give back.

    Attributes:
        K: (3,) K1, K2, K3 [Nm/rad] fitted on the TR loop.
        hysteresis_loss: Loop width at zero torque on the TN loop [rad].
        lost_motion: Torsion swept between +TL and -TL on the TN loop [rad].
    """

    K: np.ndarray
    hysteresis_loss: float
    lost_motion: float


def size_key(gear_name: str) -> str:
    """The npz/file key of a gear size: ``HFUS-20`` -> ``hfus20``."""
    return gear_name.lower().replace("-", "")


def gear_joints(robot: RobotConfig) -> dict[str, int]:
    """{gear size name: the first (0-based) joint that uses it}, in joint order."""
    out: dict[str, int] = {}
    for i, g in enumerate(robot.joint_gears):
        out.setdefault(g, i)
    return out


def loop_phases(peak: float, dwell_torques: tuple[float, ...] = ()) -> tuple[np.ndarray, np.ndarray]:
    """Knots of the loop's phase phi (T = peak sin phi, phi from 0 to 5 pi/2): (phases [rad],
    True where the loop dwells). Always the start, the turning points pi/2, 3 pi/2 and the
    end; for each torque ``dwell_torques`` [Nm] (0 <= T < peak) the phases where the two
    closed branches pass it: the unloading branch at +T and 0 (phi = pi - asin(T/peak)),
    the loading branch at -T and 0 (phi = 2 pi - asin(T/peak))."""
    knots = {0.0: False, 0.5 * np.pi: False, 1.5 * np.pi: False, 2.5 * np.pi: False}
    for T in dwell_torques:
        a = float(np.arcsin(T / peak))
        knots[np.pi - a] = True
        knots[2 * np.pi - a] = True
    phases = np.array(sorted(knots))
    return phases, np.array([knots[p] for p in phases])


def loop_torque(peak: float, duration: float, period: float,
                dwell_torques: tuple[float, ...] = (), dwell: float = 0.0) -> np.ndarray:
    """Samples at t_k = k ``period`` [s] of the loop T = peak sin phi [Nm]: phi runs through
    the knots of :func:`loop_phases` coming to rest at each (a quintic smoothstep from knot
    to knot, taking a share of ``duration`` [s] proportional to its phase span) and stays
    ``dwell`` [s] at each dwell knot. Every segment is symmetric in time, so at a given
    torque both closed branches pass at the same torque rate (a rate-dependent torque, such
    as damping, shifts them equally and opposite: the centre line keeps none of it)."""
    phases, dwells = loop_phases(peak, dwell_torques)
    span = phases[-1] - phases[0]
    seg_t = duration * np.diff(phases) / span
    n_seg = np.maximum(2, np.round(seg_t / period).astype(int))
    n_dwell = int(round(dwell / period))
    out = [np.zeros(1)]
    for k in range(len(phases) - 1):
        x = np.arange(1, n_seg[k] + 1) / n_seg[k]
        u = x**3 * (10 - 15 * x + 6 * x**2)
        out.append(phases[k] + (phases[k + 1] - phases[k]) * u)
        if dwells[k + 1] and n_dwell:
            out.append(np.full(n_dwell, phases[k + 1]))
    phi = np.concatenate(out)
    T = peak * np.sin(phi)
    T[np.isclose(phi, np.pi) | np.isclose(phi, 2 * np.pi)] = 0.0   # exact zero torque there
    return T


def stiffness_rig(robot: RobotConfig, gear_name: str, output_inertia: float) -> Arm:
    """The locked-input rig of ``gear_name`` with its output-torque actuator and the rig's
    output damper, critical on the K1 line (2 sqrt(K1 J_out) [Nm s/rad]: the output does not
    ring after the curve's corners; the lossless seed gear would ring on forever)."""
    joint = gear_joints(robot)[gear_name]
    damper = 2.0 * np.sqrt(robot.gears[gear_name].K1 * output_inertia)
    model = build_drive_rig(robot, joint, output_inertia, lock_input=True, output_torque=True,
                            output_damping=damper)
    return Arm(model, robot, "native")


def run_loop(arm: Arm, torque: np.ndarray, period: float, nsub: int,
             name: str = "stiffness loop") -> Loop:
    """Apply the torque samples ``torque`` [Nm] (k = 0..n, at the control period ``period``
    [s], ramped linearly in between by the integrating actuator) from rest, and read the
    torque on the output (the rig's load cell: the commanded torque less the rig damper's)
    and the output-to-input angle at the end of every period."""
    import mujoco

    m, d = arm.model, arm.data
    act = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "output_torque")
    adr = int(m.actuator_actadr[act])
    rig.start(arm, np.zeros(arm.n))
    d.act[adr] = torque[0]
    n = len(torque) - 1
    q0, th0 = float(arm.q[0]), float(arm.q_w[0] / arm.ratio[0])
    out_t, out_T, out_s = np.empty(n), np.empty(n), np.empty(n)
    bound = rig.torsion_bound(arm)
    for k in range(n):
        d.ctrl[act] = (torque[k + 1] - torque[k]) / period
        arm.step(nsub)
        rig.check(arm, name, (k + 1) * period, bound)
        out_t[k] = (k + 1) * period
        out_T[k] = d.actuator_force[act]
        out_s[k] = (arm.q[0] - q0) - (arm.q_w[0] / arm.ratio[0] - th0)
    d.ctrl[act] = 0.0
    return Loop(out_t, out_T, out_s)


# ---- read-back: from the recorded loop alone --------------------------------------------

def branches(loop: Loop) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """The loop's two closed branches, each as (torque [Nm], torsion [rad]) in time order:
    unloading (from the first +peak down to the -peak) and loading (-peak up to the last
    +peak). The virgin curve 0 -> +peak before them is left out."""
    T = np.asarray(loop.torque, float)
    s = np.asarray(loop.torsion, float)
    i_max = int(np.argmax(T[: max(2, len(T) // 2)]))
    i_min = i_max + int(np.argmin(T[i_max:]))
    return (T[i_max:i_min + 1], s[i_max:i_min + 1]), (T[i_min:], s[i_min:])


def _on_grid(branch, grid: np.ndarray) -> np.ndarray:
    T, s = branch
    order = np.argsort(T, kind="stable")
    return np.interp(grid, T[order], s[order])


def centre_line(loop: Loop, grid: np.ndarray) -> np.ndarray:
    """Mean of the unloading and loading branches' torsion [rad] at the torques ``grid``
    [Nm]."""
    down, up = branches(loop)
    return 0.5 * (_on_grid(down, grid) + _on_grid(up, grid))


def width(loop: Loop, torque: float | np.ndarray) -> np.ndarray:
    """Unloading minus loading branch torsion [rad] at ``torque`` [Nm] (the loop's width)."""
    down, up = branches(loop)
    g = np.atleast_1d(np.asarray(torque, float))
    return _on_grid(down, g) - _on_grid(up, g)


def torque_half_width(loop: Loop) -> float:
    """Half the loop's torque width at zero torsion [Nm] (loading minus unloading branch,
    each as torque of torsion): by how much the branches' corners are shifted in torque
    from the centre line's (0 for a lossless curve)."""
    out = []
    for T, s in branches(loop):
        order = np.argsort(s, kind="stable")
        out.append(np.interp(0.0, s[order], T[order]))
    down, up = out
    return max(0.0, 0.5 * float(up - down))


def fit_stiffness(loop: Loop, T1: float, T2: float, points: int = 400) -> np.ndarray:
    """K1, K2, K3 [Nm/rad]: inverse slopes of least-squares lines through the centre line
    (torsion against torque, both signs: sgn(T) phi against |T|) in each region's torque
    band 0..T1, T1..T2, T2..peak [Nm] (peak: the loop's smaller |turning torque|) less a
    margin at either end of :data:`BAND_MARGIN` of the band plus the loop's torque half
    width (:func:`torque_half_width`): there each branch turns its own corner, shifted by
    that much from the centre line's, and after a turning point the branch first sticks."""
    T = np.asarray(loop.torque, float)
    peak = min(T.max(), -T.min())
    half = torque_half_width(loop)
    K = []
    for lo, hi in ((0.0, T1), (T1, T2), (T2, peak)):
        margin = BAND_MARGIN * (hi - lo) + half
        if not hi - lo > 2 * margin:
            raise ValueError(f"the band {lo:g}..{hi:g} Nm is too narrow for the loop (peak "
                             f"{peak:g} Nm, torque half width {half:.3g} Nm)")
        a, b = lo + margin, hi - margin
        g = np.linspace(a, b, points)
        x = np.concatenate([g, g])
        y = np.concatenate([centre_line(loop, g), -centre_line(loop, -g)])
        slope = np.polyfit(x, y, 1)[0]
        K.append(1.0 / slope)
    return np.array(K)


def reading(branch, torque: float) -> float:
    """Torsion [rad] of a branch at ``torque`` [Nm]: the last sample of a dwell there (the
    loop held at that torque: a rate-dependent torque has died out, as in a quasi-static
    measurement), else interpolated between the samples."""
    T, s = branch
    at = np.flatnonzero(np.abs(T - torque) <= 1e-12 * max(1.0, np.abs(T).max()))
    if at.size >= 2:
        return float(s[at[-1]])
    return float(_on_grid(branch, np.array([torque]))[0])


def hysteresis_loss(loop: Loop) -> float:
    """The loop's width at zero torque [rad]: unloading minus loading branch
    (:func:`reading`)."""
    down, up = branches(loop)
    return reading(down, 0.0) - reading(up, 0.0)


def lost_motion(loop: Loop, TL: float) -> float:
    """Torsion swept between +TL and -TL [Nm] between the loop's outer points: the
    unloading branch at +TL minus the loading branch at -TL [rad] (:func:`reading`)."""
    down, up = branches(loop)
    return reading(down, TL) - reading(up, -TL)


def read_back(peak_loop: Loop, rated_loop: Loop, T1: float, T2: float, TL: float) -> Reading:
    """K1/K2/K3 from the TR loop, hysteresis loss and lost motion (at +-TL [Nm]) from the TN
    loop (break torques T1, T2 [Nm]: the datasheet's regions)."""
    return Reading(fit_stiffness(peak_loop, T1, T2), hysteresis_loss(rated_loop),
                   lost_motion(rated_loop, TL))


# ---- the experiment ----------------------------------------------------------------------

def cache_key(config: ScenarioConfig) -> str:
    """Digest of every input: the robot, the control period [s] and :data:`KEY_FIELDS`."""
    return rig.gear_experiment_key(ALGORITHM, config, KEY_FIELDS)


def _compute(config: ScenarioConfig, quiet: bool) -> dict[str, np.ndarray]:
    robot, ident = config.robot, config.identification
    period, nsub = config.control_period, rig.steps_per_period(config)
    sizes = list(gear_joints(robot))
    bar = Progress("identify stiffness", 2 * len(sizes), quiet=quiet)
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(sizes):
        gear = robot.gears[name]
        arm = stiffness_rig(robot, name, ident.stiffness_output_inertia)
        key = size_key(name)
        loops = {}
        TL = ident.lost_motion_torque * gear.rated_torque
        for tag, peak in (("", gear.repeated_peak_torque), ("rated_", gear.rated_torque)):
            # the TN loop dwells where hysteresis loss and lost motion are read
            torque = loop_torque(peak, ident.stiffness_loop_time, period,
                                 (0.0, TL) if tag else (), ident.stiffness_dwell_time)
            lp = run_loop(arm, torque, period, nsub,
                          f"{name} stiffness loop to +-{peak:g} Nm")
            loops[tag] = lp
            out[f"t_{tag}{key}"], out[f"torque_{tag}{key}"], out[f"torsion_{tag}{key}"] = lp
            bar.update(2 * j + len(loops))
        r = read_back(loops[""], loops["rated_"], gear.T1, gear.T2, TL)
        out[f"K_{key}"] = r.K
        out[f"hysteresis_loss_{key}"] = np.array(r.hysteresis_loss)
        out[f"lost_motion_{key}"] = np.array(r.lost_motion)
        out[f"lost_motion_torque_{key}"] = np.array(TL)
    bar.done()
    return out


def identify_stiffness(config: ScenarioConfig, *, use_cache: bool = True,
                       quiet: bool = True) -> dict[str, np.ndarray]:
    """Run (or read from the cache) the stiffness loops of every gear size; the arrays of
    ``stiffness.npz`` (module docstring)."""
    config = rig.at_converged_step(config)
    arrays, _ = cached("stiffness", cache_key(config), lambda: _compute(config, quiet),
                       enabled=use_cache)
    return arrays


def loops_of(arrays: dict[str, np.ndarray], key: str) -> tuple[Loop, Loop]:
    """(TR loop, TN loop) of size ``key`` from the arrays of ``stiffness.npz``."""
    return tuple(Loop(arrays[f"t_{tag}{key}"], arrays[f"torque_{tag}{key}"],
                      arrays[f"torsion_{tag}{key}"]) for tag in ("", "rated_"))


def size_keys(arrays: dict[str, np.ndarray]) -> list[str]:
    """The size keys present in the arrays of ``stiffness.npz``, in file order."""
    return [k[2:] for k in arrays if k.startswith("K_")]


def write_stiffness(directory: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``stiffness.npz`` into ``directory``."""
    return atomic_savez(Path(directory) / "stiffness.npz", **arrays)
