"""Figures of merit of a closed-loop run (written to ``metrics.json``).

Tracking errors: per joint ``e = q - q_des`` [rad]; workspace position error
``|ee_pos - ee_pos_des|`` [mm]; orientation error, the angle of ``R_des^T R`` [mrad]; each as
max and RMS over the whole run and over the steady-state window (``steady_state`` is null
without one, :func:`steady_state_window`). Bookkeeping against the
gears and the arm: peak flexspline torque per joint vs the datasheet's repeated peak torque
TR and momentary peak torque TM, peak motor (input) speed vs the maximum input speed, peak
joint speed vs the UR5 speed limit and peak flexspline torque vs the UR5 joint torque limit;
every exceeded limit adds a line to ``warnings``.
"""

from __future__ import annotations

import numpy as np

from ur5_hd.config import RobotConfig, ScenarioConfig
from ur5_hd.rotations import rotation_angles


def _stats(x: np.ndarray, axis=0) -> dict:
    return {"max": np.abs(x).max(axis=axis).tolist(), "rms": np.sqrt((x**2).mean(axis=axis)).tolist()}


def tracking(results: dict, mask: np.ndarray) -> dict:
    """Errors of the samples selected by boolean ``mask`` (joint [rad], position [mm],
    orientation [mrad])."""
    e = results["q"][mask] - results["q_des"][mask]
    pos = 1e3 * np.linalg.norm(results["ee_pos"][mask] - results["ee_pos_des"][mask], axis=1)
    ang = 1e3 * rotation_angles(results["ee_rot"][mask], results["ee_rot_des"][mask])
    return {
        "joint_error_rad": _stats(e),
        "position_error_mm": {"max": float(pos.max()), "rms": float(np.sqrt((pos**2).mean()))},
        "orientation_error_mrad": {"max": float(ang.max()), "rms": float(np.sqrt((ang**2).mean()))},
    }


def limits(results: dict, robot: RobotConfig) -> tuple[dict, list[str]]:
    """Peak torques and speeds against the gears' and the arm's limits, and warnings."""
    T = np.abs(results["tau_spring"]).max(axis=0)
    w = np.abs(results["dq_w"]).max(axis=0)
    v = np.abs(results["dq"]).max(axis=0)
    tau_w = np.abs(results["tau_w"]).max(axis=0)
    TR = robot.gear_array("repeated_peak_torque")
    TM = robot.gear_array("momentary_peak_torque")
    w_max = robot.gear_array("max_input_speed")
    v_max = robot.limits.speed
    T_arm = np.array(robot.limits.torque)
    gear = robot.joint_gears
    # (peak, limit, what, unit, whose limit); TM is checked before TR so only one is reported
    checks = [(T, TM, "peak flexspline torque", "Nm", "the momentary peak torque TM of {g}"),
              (T, TR, "peak flexspline torque", "Nm", "the repeated peak torque TR of {g}"),
              (w, w_max, "peak input speed", "rad/s", "the maximum input speed of {g}"),
              (v, v_max, "peak joint speed", "rad/s", "the UR5 speed limit"),
              (T, T_arm, "peak joint torque", "Nm", "the UR5 torque limit")]
    warnings = []
    for i in range(len(TR)):
        said_torque = False
        for peak, lim, what, unit, whose in checks:
            if peak[i] <= lim[i] or (said_torque and whose.startswith("the repeated")):
                continue
            said_torque |= whose.startswith("the momentary")
            warnings.append(f"joint {i + 1}: {what} {peak[i]:.4g} {unit} exceeds "
                            f"{whose.format(g=gear[i])} = {lim[i]:.4g} {unit}")
    table = {
        "flexspline_torque_peak_Nm": T.tolist(),
        "repeated_peak_torque_TR_Nm": TR.tolist(),
        "momentary_peak_torque_TM_Nm": TM.tolist(),
        "motor_torque_peak_Nm": tau_w.tolist(),
        "input_speed_peak_rad_s": w.tolist(),
        "max_input_speed_rad_s": w_max.tolist(),
        "joint_speed_peak_rad_s": v.tolist(),
        "joint_speed_limit_rad_s": v_max.tolist(),
        "joint_torque_limit_Nm": T_arm.tolist(),
    }
    return table, warnings


def compute(results: dict, robot: RobotConfig,
            steady_window: tuple[float, float] | None) -> dict:
    """All tracking and limit figures of a run. The steady state is the samples with
    ``start <= t <= end`` of ``steady_window`` [s]; ``steady_state`` is None (JSON null)
    when there is no window (None; the caller says why:
    :func:`steady_state_window`) or it holds no sample."""
    t = results["t"]
    out = {"whole_run": tracking(results, np.ones_like(t, dtype=bool)), "steady_state": None}
    if steady_window is not None:
        start, end = steady_window
        steady = (t >= start - 1e-12) & (t <= end + 1e-12)
        if steady.any():
            out["steady_state"] = tracking(results, steady)
    table, warnings = limits(results, robot)
    out["limits"] = table
    out["warnings"] = warnings
    return out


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
