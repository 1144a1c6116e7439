"""The closed-loop simulation and ``ur5-hd simulate`` (issue 5).

Pipeline: the reference trajectory (:mod:`ur5_hd.ik`, cached) and the identification
(:mod:`ur5_hd.identification`, cached) give q_des, J_i and tau_g; the controller design
(:mod:`ur5_hd.control`) gives the offline feedforward and the per-joint LQR gains, checked on
the coupled sampled plant; then the full nonlinear flexible model runs under the 1 kHz
controller: every control period the controller reads the encoders, sets the motor torques
and the physics takes ``period / timestep`` steps with the torques held (zero-order hold).

Run folder DIR: ``results.npz`` (control-rate time series), ``metrics.json``,
``config.yaml`` (the fully resolved scenario: rerunning it reproduces the run bit for bit),
copies of ``trajectory.npz``, ``inertia.npz``, ``inertia.csv``, ``gravity.npz``, and unless
``--no-plots`` or ``output.figures: false`` the ``figures/`` and ``report.md`` (plus
``video.mp4`` with ``--video``, sized by ``output.video_*``). Everything is written into a
hidden staging sibling, figures and video included, and renamed into place at the end: an
interrupted run leaves no DIR, never one that looks complete. A diverged run leaves DIR
with ``metrics.json`` status ``diverged``, the finite samples before the divergence and a
``PARTIAL`` marker (no figures), and raises :class:`~ur5_hd.errors.SimulationError`.

Steady state (:func:`steady_state_window`): from the end of the start ramp plus
``simulation.steady_state_after_laps`` laps to the end of the run, at least one lap long;
a shorter window gives ``steady_state: null`` and a warning saying why.
"""

from __future__ import annotations

import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np
import yaml

from ur5_hd import metrics as metrics_mod
from ur5_hd.arm import UNSTABLE_WARNINGS, Arm
from ur5_hd.config import N_JOINTS, Scenario, ScenarioConfig, load_scenario
from ur5_hd.control import feedforward as ffm
from ur5_hd.control import lqr
from ur5_hd.control.controller import Controller
from ur5_hd.control.linear_model import joint_models
from ur5_hd.errors import ConfigError, SimulationError
from ur5_hd.identification.rig import steps_per_period  # one definition for rig and loop
from ur5_hd.io import (atomic_savez, atomic_write_json, atomic_write_text, check_output_dir,
                       mark_output_dir, replace_output_dir, timestamped)
from ur5_hd.model import build_model
from ur5_hd.progress import Progress, say

#: MuJoCo warnings that mean the integration went wrong: the instability warnings, and a
#: NaN/Inf motor torque (the controller's output)
_BAD_WARNINGS = UNSTABLE_WARNINGS + (mujoco.mjtWarning.mjWARN_BADCTRL,)


class Design(NamedTuple):
    """Everything the loop needs, computed before it runs.

    Attributes:
        trajectory: The reference (:class:`ur5_hd.ik.JointTrajectory`).
        J: (6,) link inertias used by the controller [kg m^2].
        tau_g: (n, 6) identified gravity torques on the links [Nm] (seed sign).
        feedforward: The offline :class:`~ur5_hd.control.feedforward.Feedforward`.
        gains: Per-joint :class:`~ur5_hd.control.lqr.JointGain` designs.
        coupled: :class:`~ur5_hd.control.lqr.CoupledCheck` of the full plant.
        nsub: Physics steps per control period.
        inertia, gravity: The identification results (for the run folder).
    """

    trajectory: object
    J: np.ndarray
    tau_g: np.ndarray
    feedforward: ffm.Feedforward
    gains: tuple
    coupled: lqr.CoupledCheck
    nsub: int
    inertia: object
    gravity: object

    @property
    def K(self) -> np.ndarray:
        """(6, 4) gains for u_fb = -K (x - x_des)."""
        return lqr.gain_matrix(self.gains)


class LoopResult(NamedTuple):
    """Raw output of :func:`closed_loop`.

    Attributes:
        z: (n, nq + nv) MuJoCo state [qpos, qvel] at the start of each period.
        tau_w: (n, 6) commanded motor torques held over each period [Nm].
        n: Periods completed (== len(z)).
        wall: Wall time of the loop [s].
        failure: None, or (time [s], joint 1..6, reason) of a divergence.
    """

    z: np.ndarray
    tau_w: np.ndarray
    n: int
    wall: float
    failure: tuple | None


def steady_state_start(config: ScenarioConfig) -> float:
    """Start of the steady-state window [s]: after the start ramp and the first
    ``simulation.steady_state_after_laps`` laps at speed."""
    from ur5_hd.trajectory import ramp_time

    tc = config.trajectory
    return ramp_time(tc) + config.simulation.steady_state_after_laps * 2 * np.pi / tc.angular_velocity


def steady_state_window(config: ScenarioConfig, t_end: float) -> tuple[dict, str | None]:
    """The steady-state window of a run whose last sample is at ``t_end`` [s]: from
    :func:`steady_state_start` to ``t_end``, and it must last at least one lap
    (2 pi / ``trajectory.angular_velocity`` [s], less half a sample period for rounding);
    otherwise there are no steady-state statistics. Returns the metrics.json description
    (``start``/``end`` [s], or None for both when there is no window) and None, or the
    warning that says why there is no window."""
    tc = config.trajectory
    lap = 2 * np.pi / tc.angular_velocity
    start = steady_state_start(config)
    after = config.simulation.steady_state_after_laps
    info = {"start": start, "end": float(t_end),
            "definition": f"after the start ramp and the first {after:g} lap(s) at speed, "
                          "to the end of the run; at least one lap long",
            "minimum_length_s": lap}
    if t_end - start >= lap - 0.5 * config.control_period:
        return info, None
    info["start"] = info["end"] = None
    why = (f"no steady-state statistics (steady_state: null): the window from t = {start:g} s "
           f"(after the start ramp and {after:g} lap(s)) to the end of the run at t = "
           f"{t_end:g} s is shorter than one lap ({lap:g} s); run at least trajectory.laps = "
           f"{after + 1:g} laps (or lower simulation.steady_state_after_laps)")
    return info, why


def check_length(config: ScenarioConfig) -> None:
    """Raise :class:`ConfigError` (``trajectory.laps``) when the reference is too short for
    the feedforward's derivative stencils (``STENCIL_POINTS`` samples)."""
    from ur5_hd.trajectory import ramp_time, sample_times

    tc = config.trajectory
    need = ffm.STENCIL_POINTS
    if len(sample_times(tc)) >= need:
        return
    lap = 2 * np.pi / tc.angular_velocity
    least = max((need - 1) * tc.sample_period - ramp_time(tc), 0.0) / lap
    raise ConfigError("trajectory.laps.value", tc.laps,
                      f"at least {least:.3g} laps with start: {tc.start} (the feedforward's "
                      f"derivative stencils need {need} samples of trajectory.sample_period = "
                      f"{tc.sample_period:g} s)")


def design_gains(config: ScenarioConfig, J, *, use_cache: bool = True) -> tuple:
    """Per-joint dlqr designs for inertias ``J`` (6,) [kg m^2]; the gains are cached by the
    model matrices, weights and period (python-control is only imported on a miss)."""
    from ur5_hd.cache import cached
    from ur5_hd.config import digest
    from ur5_hd.harmonic_drive import drives

    cc = config.control
    models = joint_models(drives(config.robot), J)
    key = digest(np.array([m.A for m in models]), np.array([m.B for m in models]),
                 np.array(cc.lqr_q), np.array(cc.lqr_r), np.array(cc.link_feedback, float),
                 np.array([config.control_period]))

    def compute():
        g = lqr.design(models, cc.lqr_q, cc.lqr_r, config.control_period, cc.link_feedback)
        return {"K": lqr.gain_matrix(g)}

    arrays, _ = cached("lqr", key, compute, enabled=use_cache)
    return tuple(lqr.analyse(m, k, config.control_period) for m, k in zip(models, arrays["K"]))


def coupled_problems(c: lqr.CoupledCheck) -> list[str]:
    """What fails the stability gate in the coupled check ``c`` of a loop with feedback:
    a mode the controller acts on (either friction state) with |z| >= 1, or the wrist-3
    spring mode (above the Nyquist frequency: it cannot be damped) made worse than with
    the controller off. The spring mode of a link on a stuck rotor is reported by
    :func:`coupled_notes` instead (the controller reaches it only through the arm's coupling;
    its frozen |z| exceeds 1 at some poses even with the controller off)."""
    out = []
    if c.largest_controlled >= 1.0:
        k = int(np.argmax(c.max_controlled))
        out.append(f"the coupled sampled closed loop is unstable: largest pole of the modes the "
                   f"controller acts on |z| = {c.largest_controlled:.6f} at t = {c.times[k]:.3f} s"
                   "; lower control.lqr_q / raise control.lqr_r")
    if c.wrist3_excess > 0.0:
        k = int(np.argmax(c.wrist3 - c.wrist3_open))
        out.append(f"the controller excites the wrist-3 spring mode: |z| = {c.wrist3[k]:.7f} "
                   f"against {c.wrist3_open[k]:.7f} open loop at t = {c.times[k]:.3f} s; keep "
                   "control.link_feedback false for joint 6 / lower its weights")
    return out


def coupled_notes(c: lqr.CoupledCheck, feedback: bool) -> list[str]:
    """Warnings about the coupled check for the printout and metrics.json: feedback off
    (the check then shows the open-loop plant and is not gated), and a link spring mode on
    a stuck rotor that grows on average along the path."""
    if not feedback:
        return [f"control.feedback is false: the coupled check shows the open-loop plant "
                f"(largest |z| = {c.largest:.6f}) and is not gated"]
    if not c.any_locked or not c.locked_growth > 0:
        return []
    k = int(np.nanargmax(c.locked_mode))
    joints = ", ".join(str(j) for j in c.locked_joints)
    return [f"joint(s) {joints} run with the rotor stuck on its Coulomb friction (reference at "
            f"standstill, torque below breakaway): the link's spring mode "
            f"({c.locked_frequency[k]:.0f} Hz) has no drive damping and the other joints' "
            f"feedback, through the arm's coupling, moves its pole to |z| <= "
            f"{np.nanmax(c.locked_mode):.6f} (controller off: {np.nanmax(c.locked_mode_open):.6f})"
            f"; mean growth {c.locked_growth:.3g} 1/s (e-folding {1 / c.locked_growth:.3g} s; "
            f"controller off {c.locked_growth_open:.3g} 1/s). Tiny in a short run, but it grows "
            "(README 'Feedback gains')"]


def design(config: ScenarioConfig, trajectory, J, tau_g, *, inertia=None,
           gravity=None, use_cache: bool = True) -> Design:
    """Controller design for a reference, link inertias ``J`` (6,) [kg m^2] and gravity
    torques ``tau_g`` (n, 6) [Nm]: feedforward, per-joint dlqr, coupled-plant check."""
    robot, cc = config.robot, config.control
    nsub = steps_per_period(config)
    arm = Arm(build_model(robot), robot)
    rigid = build_model(robot, flexible=False) if cc.feedforward == "inverse_dynamics" else None
    ff = ffm.compute(trajectory, arm.drives, mode=cc.feedforward, torsion=cc.torsion_mode,
                     J=J, tau_g=tau_g, rigid_model=rigid, friction=cc.compensate_friction,
                     smoothing_speed=cc.friction_smoothing_speed, hold=cc.hold)
    gains = design_gains(config, J, use_cache=use_cache)
    K = lqr.gain_matrix(gains) * (1.0 if cc.feedback else 0.0)
    n = len(trajectory.t)
    idx = np.unique(np.linspace(0, n - 1, cc.check_points).round().astype(int))
    states = [(ff.q_des[k], ff.s_des[k], ff.dq_des[k], ff.dq_w_des[k], ff.u_ff[k]) for k in idx]
    stuck = [lqr.standstill(arm, ff.dq_w_des[k], ff.u_ff[k], ff.tau_link[k],
                            cc.friction_smoothing_speed) for k in idx]
    # The check is the plant's stability with this controller, independent of how fast the
    # loop is simulated: it linearises the converged physics step (simulation.accuracy:
    # fast may use RK4, which mjd_transitionFD cannot linearise, or the discrete integrator,
    # whose numerical damping ~ omega h / 2 would hide the lightly damped spring modes).
    check_robot = robot.converged_physics()
    check_arm, check_nsub = arm, nsub
    if check_robot is not robot:
        check_arm = Arm(build_model(check_robot), check_robot)
        check_nsub = int(round(config.control_period / check_robot.physics.timestep))
    coupled = lqr.coupled_check(check_arm, K, check_nsub, config.control_period, states,
                                ff.t[idx], locked=stuck)
    problems = coupled_problems(coupled) if cc.feedback else []
    if cc.stability_check != "ignore" and problems:
        msg = ("; ".join(problems) + " (see README 'Feedback gains'), or set "
               "control.stability_check=warn to run anyway")
        if cc.stability_check == "error":
            raise SimulationError(msg)
        say("warning: " + msg)
    return Design(trajectory, np.asarray(J, float), np.asarray(tau_g, float), ff, gains,
                  coupled, nsub, inertia, gravity)


def closed_loop(arm: Arm, controller: Controller, nsub: int, divergence_error: float,
                progress: Progress | None = None, n: int | None = None) -> LoopResult:
    """Run the controller on ``arm`` for ``n`` periods (default: the whole reference).

    Each period k: read z = [qpos, qvel] (the encoders), command
    tau_w = offset[k] - Kc z, hold it for ``nsub`` physics steps. Stops at the first
    non-finite torque, MuJoCo warning, or joint error above ``divergence_error`` [rad]."""
    m, d = arm.model, arm.data
    nq = m.nq
    n = len(controller.offset) if n is None else n
    Z = np.empty((n, nq + m.nv))
    U = np.empty((n, N_JOINTS))
    offset, Kc = controller.offset, controller.Kc
    act = arm.actuator
    ctrl_slice = (slice(int(act[0]), int(act[0]) + N_JOINTS)
                  if np.array_equal(act, np.arange(act[0], act[0] + N_JOINTS)) else act)
    q_des = controller.ff.q_des
    mq, sq = arm.motor_qpos, arm.spring_qpos
    warn = [d.warning[w] for w in _BAD_WARNINGS]
    failure = None
    every = max(1, n // 200)
    # the per-period work is a few small array operations: written into preallocated rows
    # (no temporaries), with the arm's buffers bound once -- at a 200 us physics step
    # (simulation.accuracy: fast) Python is a third of the period's cost
    qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
    Kz = np.empty(N_JOINTS)
    mj_step, matmul, subtract = mujoco.mj_step, np.matmul, np.subtract
    t0 = time.perf_counter()
    with arm.stepping():
        for k in range(n):
            z = Z[k]
            z[:nq] = qpos
            z[nq:] = qvel
            u = U[k]
            subtract(offset[k], matmul(Kc, z, out=Kz), out=u)
            if k % 10 == 0:
                e = np.abs(z[mq] - z[sq] - q_des[k])
                us = float(u.sum())
                if not (-1e12 < us < 1e12) or not (e.max() < divergence_error) \
                        or any(w.number for w in warn):
                    failure = _failure(k, controller.ff.t[k], e, u, warn, divergence_error)
                    break
            ctrl[ctrl_slice] = u
            mj_step(m, d, nsub)             # arm.stepping() installed a callback spring
            if progress is not None and k % every == 0:
                progress.update(k)
    wall = time.perf_counter() - t0
    done = n if failure is None else failure[3]
    return LoopResult(Z[:done], U[:done], done, wall, failure and failure[:3])


def _failure(k, t, e, u, warn, limit):
    finite = np.isfinite(e) & np.isfinite(u)
    if not finite.all():
        j = int(np.argmin(finite))
        reason = "non-finite state or torque"
    elif any(w.number for w in warn):
        j = int(np.argmax(np.where(np.isfinite(e), e, np.inf)))
        reason = "MuJoCo reported an integration warning (bad qacc/qvel/qpos/ctrl)"
    else:
        j = int(np.argmax(e))
        reason = f"tracking error {e[j]:.3g} rad above simulation.divergence_error = {limit} rad"
    # keep only samples that are certainly finite and before the fault
    last_good = max(0, k - 10)
    return (float(t), j + 1, reason, last_good)


def results_from(arm: Arm, loop: LoopResult, ff: ffm.Feedforward, trajectory) -> dict:
    """The results.npz arrays of a loop (first ``loop.n`` samples)."""
    n = loop.n
    m = arm.model
    nq = m.nq
    qpos, qvel = loop.z[:, :nq], loop.z[:, nq:]
    th, s = qpos[:, arm.motor_qpos], qpos[:, arm.spring_qpos]
    dth, ds = qvel[:, arm.motor_dof], qvel[:, arm.spring_dof]
    N = arm.ratio
    tau_spring = np.column_stack([c.torque(s[:, i]) for i, c in enumerate(arm.curves)])
    d = mujoco.MjData(m)
    ee_pos = np.empty((n, 3))
    ee_rot = np.empty((n, 3, 3))
    site = arm.flange_site
    for k in range(n):
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(m, d)
        ee_pos[k] = d.site_xpos[site]
        ee_rot[k] = d.site_xmat[site].reshape(3, 3)
    tau_ff = ff.u_hold[:n].copy()
    return {
        "t": ff.t[:n].copy(),
        "q": th - s, "dq": dth - ds,
        "q_des": ff.q_des[:n].copy(), "dq_des": ff.dq_des[:n].copy(),
        "q_w": N * th, "dq_w": N * dth, "q_w_des": ff.q_w_des[:n].copy(),
        "tau_w": loop.tau_w.copy(), "tau_ff": tau_ff, "tau_fb": loop.tau_w - tau_ff,
        "tau_spring": tau_spring,
        "ee_pos": ee_pos, "ee_pos_des": np.asarray(trajectory.pos_des, float)[:n].copy(),
        "ee_rot": ee_rot, "ee_rot_des": np.asarray(trajectory.rot_des, float)[:n].copy(),
    }


def initial_state(arm: Arm, ff: ffm.Feedforward, how: str) -> None:
    """Put the arm on the reference at t = 0. ``reference``: link angle and speed of the
    reference, and the torsion and torsion rate the arm's real K1/K2/K3 springs need for
    the feedforward's link torque (:func:`~ur5_hd.control.feedforward.plant_torsion`; with
    ``torsion: linear`` the report's K1-only s_des = tau / K1 would start the arm twisted
    off its equilibrium outside the K1 region), motor speed N (dq + ds). ``rest``: zero
    torsion."""
    if how == "reference":
        s0, ds0 = ffm.plant_torsion(arm.drives, ff.tau_link[0], ff.dtau_link[0])
        arm.set_state(ff.q_des[0], s0, ff.dq_des[0], arm.ratio * (ff.dq_des[0] + ds0))
    else:
        arm.set_state(ff.q_des[0], np.zeros(N_JOINTS), ff.dq_des[0])


def simulate(config: ScenarioConfig, des: Design, *, quiet: bool = True):
    """Run the closed loop of a design; returns ``(results, loop)``."""
    robot = config.robot
    arm = Arm(build_model(robot), robot, config.simulation.spring)
    ctl = Controller(arm, des.K, des.feedforward, config.control.feedback)
    initial_state(arm, des.feedforward, config.simulation.initial_state)
    bar = Progress("simulate", len(des.feedforward.t), quiet=quiet)
    loop = closed_loop(arm, ctl, des.nsub, config.simulation.divergence_error, bar)
    if loop.failure is None:
        bar.done()
    elif not quiet:
        sys.stderr.write("\n")
    return results_from(arm, loop, des.feedforward, des.trajectory), loop


def design_summary(des: Design, J_identified=None) -> dict:
    """K, per-joint poles/damping and the coupled check, JSON-ready (with the identified
    inertias ``J_identified`` [kg m^2] when given, and which joints use the fallback)."""
    out = {"sign_convention": "u_fb = -K (x - x_des), x = [q_w, dq_w, q, dq]; the report's "
                              "u_fb = K e has K_report = -K",
           "K": des.K.tolist(), "J_design_kg_m2": des.J.tolist(), "joints": []}
    if J_identified is not None:
        out["J_identified_kg_m2"] = np.asarray(J_identified, float).tolist()
        out["J_magnitude_fallback_joints"] = [int(i) + 1 for i in
                                              np.flatnonzero(~(np.asarray(J_identified) > 0))]
    for i, g in enumerate(des.gains):
        out["joints"].append({
            "joint": i + 1,
            "poles_z": [[float(p.real), float(p.imag)] for p in g.poles],
            "pole_magnitude": np.abs(g.poles).tolist(),
            "damping": g.damping.tolist(), "frequency_Hz": g.frequency.tolist()})
    c = des.coupled
    out["coupled_check"] = {
        "largest_pole_magnitude": c.largest,
        "largest_pole_magnitude_without_wrist3_spring_mode": c.largest_controlled,
        "times_s": c.times.tolist(),
        "max_magnitude": c.max_magnitude.tolist(), "worst_frequency_Hz": c.worst_frequency.tolist(),
        "max_magnitude_controlled": c.max_controlled.tolist(),
        "wrist3_spring_mode": {"closed_loop": c.wrist3.tolist(), "open_loop": c.wrist3_open.tolist()},
        "stuck_rotor_joints": c.locked_joints,
        "stuck_rotor_poses": c.locked.sum(axis=0).tolist()}
    if c.any_locked:
        nan = lambda x: [None if not np.isfinite(v) else float(v) for v in x]  # noqa: E731
        out["coupled_check"]["stuck_rotor_spring_mode"] = {
            "closed_loop": nan(c.locked_mode), "open_loop": nan(c.locked_mode_open),
            "frequency_Hz": nan(c.locked_frequency),
            "mean_growth_rate_per_s": c.locked_growth,
            "mean_growth_rate_open_loop_per_s": c.locked_growth_open}
    return out


def format_design(des: Design, J_identified=None) -> str:
    """Human-readable K, poles and damping, and the coupled-plant check; a joint whose
    identified inertia ``J_identified[i]`` [kg m^2] is not positive is marked (fallback
    |J_i|, see :func:`controller_inertias`)."""
    lines = ["controller (u_fb = -K (x - x_des), x = [q_w, dq_w, q, dq]; report's K = -K):"]
    for i, g in enumerate(des.gains):
        K = " ".join(f"{x:10.4g}" for x in g.K)
        keep = g.poles.imag >= 0                                  # one of each conjugate pair
        poles = ", ".join(f"{p.real:+.5f}{p.imag:+.5f}j (|z|={abs(p):.5f}, zeta={z:.3f}, "
                          f"{f:.1f} Hz)" for p, z, f in zip(g.poles[keep], g.damping[keep],
                                                             g.frequency[keep]))
        fb = ("" if J_identified is None or J_identified[i] > 0 else
              f" (= |identified {J_identified[i]:.4g}|: fallback, see warnings)")
        lines.append(f"  joint {i + 1}: J={des.J[i]:.4g} kg m^2{fb}  K=[{K}]")
        lines.append(f"           poles: {poles}")
    c = des.coupled
    k = int(np.argmax(c.max_magnitude))
    lines.append(f"coupled sampled closed loop (full flexible plant, {len(c.times)} poses): largest "
                 f"|z| = {c.largest:.6f} ({c.worst_frequency[k]:.1f} Hz at t = {c.times[k]:.2f} s"
                 + ("" if c.max_controlled[k] >= c.max_magnitude[k] else
                    ": the wrist-3 spring mode, aliased from above the Nyquist frequency")
                 + f"); largest of the modes the controller acts on |z| = "
                 f"{c.largest_controlled:.6f} (free and stuck rotors); wrist-3 spring mode "
                 f"{c.wrist3.max():.7f} (controller off {c.wrist3_open.max():.7f})")
    for j in c.locked_joints:
        n = int(c.locked[:, j - 1].sum())
        lines.append(f"  joint {j}: rotor stuck on its Coulomb friction at {n}/{len(c.times)} poses "
                     "(reference at standstill, torque below breakaway): checked locked; its "
                     f"link's spring mode |z| <= {np.nanmax(c.locked_mode):.6f} (controller off "
                     f"{np.nanmax(c.locked_mode_open):.6f}), mean growth {c.locked_growth:.3g} 1/s")
    return "\n".join(lines)


# ---- the command ---------------------------------------------------------------------

def default_out(config: ScenarioConfig) -> Path:
    """Default run folder ``runs/<scenario name>-<UTC time stamp>``."""
    return timestamped(config.name)


def _inputs(config: ScenarioConfig, use_cache: bool, quiet: bool):
    from ur5_hd import identification as ident
    from ur5_hd import ik

    traj = ik.solve_trajectory(config, use_cache=use_cache, quiet=quiet)
    inertia = ident.identify_inertia(config, use_cache=use_cache, quiet=quiet)
    gravity = ident.identify_gravity(config, traj, use_cache=use_cache, quiet=quiet)
    J_identified = np.asarray(ident.joint_inertias(config, inertia), dtype=float)
    J, note = controller_inertias(J_identified, config.identification.inertia_source)
    notes = [] if note is None else [note]
    tau_g = np.asarray(ident.gravity_torque(gravity), dtype=float)
    if tau_g.shape != traj.q.shape:
        raise SimulationError(f"gravity identification has shape {tau_g.shape}, the trajectory "
                              f"{traj.q.shape}: the cached identification is stale")
    return traj, inertia, gravity, J, J_identified, tau_g, notes


def controller_inertias(J_identified, source: str) -> tuple[np.ndarray, str | None]:
    """The link inertias [kg m^2] the controller uses, from the identified ``J_identified``
    (6,) of ``identification.inertia_source`` = ``source``, and a warning or None.

    Fallback (documented in the design printout and metrics.json ``warnings``): a
    non-positive identified J_i is replaced by its magnitude |J_i|. The report's per-joint
    protocol ratio tau_k / ddq_k is biased by the coupling terms and can come out negative
    for a weakly loaded joint (J_5 with the default protocol); the report's Table 3 lists
    magnitudes. A zero or non-finite J_i is a ConfigError."""
    J = np.asarray(J_identified, dtype=float)
    bad = np.flatnonzero(~(J > 0))
    if not bad.size:
        return J, None
    used = np.abs(J)
    if not (used > 0).all() or not np.isfinite(used).all():
        raise ConfigError("identification.inertia_source", source,
                          "a source giving finite non-zero inertias (least_squares, model); "
                          f"got J = {J.tolist()} kg m^2")
    listed = ", ".join(f"J_{i + 1} = {J[i]:.4g}" for i in bad)
    note = (f"identified inertia{'s' if bad.size > 1 else ''} {listed} kg m^2 "
            f"(identification.inertia_source = {source}) not positive: the controller uses "
            f"the magnitude{'s' if bad.size > 1 else ''} |J_i| (fallback; inertia_source "
            "least_squares or model gives positive inertias)")
    return used, note


def run_folder(sc: Scenario, out: Path | None = None, *, overwrite: bool = False,
               use_cache: bool = True, quiet: bool = False, plots: bool = True,
               video: bool = False) -> Path:
    """The whole pipeline into the run folder ``out``; returns its path."""
    config = sc.config
    out = Path(out) if out is not None else default_out(config)
    check_output_dir(out, overwrite)  # before computing (parent, --overwrite, ur5-hd marker)
    check_length(config)
    traj, inertia, gravity, J, J_identified, tau_g, notes = _inputs(config, use_cache, quiet)
    des = design(config, traj, J, tau_g, inertia=inertia, gravity=gravity, use_cache=use_cache)
    if not quiet:
        print(format_design(des, J_identified))
    results, loop = simulate(config, des, quiet=quiet)
    sim_time = loop.n * config.control_period
    t_end = float(results["t"][-1]) if loop.n else 0.0
    window, why = steady_state_window(config, t_end)
    m = (metrics_mod.compute(results, config.robot,
                             None if why else (window["start"], window["end"]))
         if loop.n >= 2 else {})
    m = {"status": "complete" if loop.failure is None else "diverged",
         "scenario": config.name,
         "feedforward": config.control.feedforward, "torsion": config.control.torsion_mode,
         "friction_compensation": config.control.compensate_friction,
         "hold": config.control.hold,
         "steady_state_window_s": window,
         **m,
         "timing": {"loop_wall_s": loop.wall, "simulated_s": sim_time,
                    "real_time_factor": sim_time / loop.wall if loop.wall > 0 else None,
                    "physics_steps_per_period": des.nsub,
                    "physics_timestep_s": config.robot.physics.timestep},
         "controller": design_summary(des, J_identified)}
    m["warnings"] = (notes + coupled_notes(des.coupled, config.control.feedback)
                     + ([why] if why else []) + m.get("warnings", []))
    partial = loop.failure is not None
    if partial:
        t, j, reason = loop.failure
        m["error"] = (f"the simulation diverged at t = {t:.4f} s, joint {j}: {reason}. Hint: a "
                      f"smaller robot.physics.timestep ({config.robot.physics.timestep:g} s now) or "
                      "smaller gains (control.lqr_q / control.lqr_r); check the coupled-plant pole "
                      "magnitude printed above")
        for w in m["warnings"]:
            say("warning: " + w)
    else:
        print(format_metrics(m))
    figures = plots and config.output.figures
    _write(out, overwrite, sc, results, m, traj, inertia, gravity, partial=partial,
           finish=None if partial else (lambda stage: _draw_outputs(stage, figures, video, quiet)))
    if partial:
        raise SimulationError(m["error"] + f"; partial result in '{out}' (marked PARTIAL)")
    return out


def _draw_outputs(stage: Path, figures: bool, video: bool, quiet: bool) -> None:
    """Figures, video and report.md of the complete run staged in ``stage``, drawn before
    the folder is renamed into place (an interrupt leaves no folder that looks complete).
    The drawing functions run quiet: their messages would name the temporary folder."""
    if figures:
        from ur5_hd.outputs.plots import plot_run

        say("plot: drawing the figures", quiet)
        plot_run(stage, quiet=True)
    if video:
        from ur5_hd.outputs.video import render_run

        say("render: video.mp4 (output.video_* of the run's config)", quiet)
        render_run(stage, quiet=True)
    if figures:
        from ur5_hd.outputs.report import write_report

        write_report(stage)                                   # after the video: links it


def _write(out: Path, overwrite: bool, sc: Scenario, results: dict, metrics: dict, traj,
           inertia, gravity, partial: bool, finish=None) -> None:
    """Write the folder into a hidden staging sibling, let ``finish(folder)`` add the
    figures/report/video there, and rename it into place: an interrupted run leaves no
    folder, a finished one a complete folder."""
    from ur5_hd import identification as ident
    from ur5_hd import ik

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    stage = tmp / out.name                  # same name as the run: the report titles it
    try:
        stage.mkdir()
        mark_output_dir(stage, "run")  # --overwrite may replace only marked folders
        atomic_savez(stage / "results.npz", **results)
        atomic_write_text(stage / "config.yaml", yaml.safe_dump(sc.resolved, sort_keys=False))
        ik.write_trajectory(stage / "trajectory.npz", traj)
        ident.write_inertia(stage, inertia)
        ident.write_gravity(stage, gravity)
        if partial:
            atomic_write_text(stage / "PARTIAL", "This run diverged; the files hold the samples "
                              "before the divergence only. See metrics.json 'error'.\n")
        atomic_write_json(stage / "metrics.json", metrics)
        if finish is not None:
            finish(stage)
        replace_output_dir(stage, out, overwrite)  # an existing out: only if marked
        tmp.rmdir()
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def format_metrics(m: dict) -> str:
    """Summary lines of metrics.json."""
    lines = []
    for part in ("whole_run", "steady_state"):
        if m.get(part) is None:                 # steady_state null: see the warning
            continue
        x = m[part]
        e = np.array(x["joint_error_rad"]["rms"])
        lines.append(f"{part.replace('_', ' ')}: position error max {x['position_error_mm']['max']:.4f} mm, "
                     f"RMS {x['position_error_mm']['rms']:.4f} mm; orientation max "
                     f"{x['orientation_error_mrad']['max']:.4f} mrad; joint RMS [mrad] "
                     + " ".join(f"{1e3 * v:.4f}" for v in e))
    tm = m["timing"]
    lines.append(f"loop: {tm['loop_wall_s']:.2f} s wall for {tm['simulated_s']:.2f} s simulated "
                 f"(real-time factor {tm['real_time_factor']:.2f})")
    for w in m.get("warnings", []):
        lines.append("warning: " + w)
    return "\n".join(lines)


def cli_simulate(args) -> int:
    """``ur5-hd simulate``: see :func:`run_folder`."""
    sc = load_scenario(args.config, args.overrides)
    out = run_folder(sc, args.out, overwrite=args.overwrite, use_cache=not args.no_cache,
                     quiet=args.quiet, plots=not args.no_plots, video=args.video)
    extra = [f"{len(list((out / 'figures').glob('*.png')))} figures"] \
        if (out / "figures").is_dir() else []
    extra += [f for f in ("report.md", "video.mp4") if (out / f).is_file()]
    print(f"wrote {out}" + (f" (with {', '.join(extra)})" if extra else ""))
    return 0
