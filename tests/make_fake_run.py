"""A small synthetic but self-consistent run folder, for the outputs tests.

The arm follows ``q_des(t) = home + a sin(2 pi t / T)`` (period T = the duration, at least LAP);
the "actual" link angles add a decaying error and the flexsplines a small torsion. Every
derived array comes from the real model: ``q_w = N (q + s)``, ``tau_spring = T(s)`` (the gear's
K1/K2/K3 curve), ``ee_pos``/``ee_rot`` from the flexible model's kinematics at (q, s),
``ee_pos_des`` at (q_des, 0), the gravity torques from MuJoCo's inverse dynamics of the rigid
model, the inertia rows from its mass matrix. metrics.json has the layout ``ur5-hd simulate``
writes (status, steady_state_window_s, whole_run / steady_state / limits / warnings from
:func:`ur5_hd.metrics.compute` on these arrays, timing, controller), the steady state being
the second half of the run. Not a simulation: nothing here is meant to be physically
tracked, only consistent.
"""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import yaml

from ur5_hd.arm import Arm
from ur5_hd.config import load_scenario
from ur5_hd.identification import InertiaResult, write_inertia
from ur5_hd import metrics as metrics_mod
from ur5_hd.io import atomic_savez, atomic_write_json, atomic_write_text
from ur5_hd.model import build_model

AMPLITUDE = np.array([0.4, 0.25, -0.3, 0.2, 0.3, 0.5])  # [rad]
LAP = 2.0  # [s] shortest period of the sinusoids (speeds stay below the UR5 limits)


def write_fake_run(run_dir: Path, duration: float = 1.0, dt: float = 1e-3,
                   overrides: list[str] | None = None, status: str = "complete",
                   joint_path: dict | None = None) -> Path:
    """Write the run folder ``run_dir`` (created) for ``duration`` [s] sampled every ``dt``
    [s]; ``overrides`` are ``--set`` strings applied to the default scenario. ``joint_path``
    (keys t, q, dq, ddq, d3q, d4q; e.g. a real IK trajectory) replaces the sinusoids."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    sc = load_scenario(None, overrides or [])
    robot = sc.robot
    if joint_path is None:
        n = int(round(duration / dt)) + 1
        t = np.arange(n) * dt
        w = 2 * np.pi / max(duration, LAP)
        ph = w * t[:, None]
        q_des = robot.home + AMPLITUDE * np.sin(ph)
        derivs = [AMPLITUDE * w**k * f(ph) for k, f in
                  ((1, np.cos), (2, lambda x: -np.sin(x)), (3, lambda x: -np.cos(x)),
                   (4, np.sin))]
        dq_des, ddq_des, d3q, d4q = derivs
    else:
        t = np.asarray(joint_path["t"], dtype=float)
        n, duration = len(t), float(t[-1] - t[0])
        ph = 2 * np.pi / duration * t[:, None]
        q_des, dq_des, ddq_des, d3q, d4q = (np.asarray(joint_path[k], dtype=float)
                                           for k in ("q", "dq", "ddq", "d3q", "d4q"))
    err = 3e-3 * np.exp(-t / 0.15)[:, None] * np.cos(3 * ph + np.arange(6)) \
        + 2e-4 * np.sin(5 * ph)
    derr = np.gradient(err, t, axis=0)
    q, dq = q_des + err, dq_des + derr
    s = 4e-4 * np.sin(ph + 0.3 * np.arange(6))  # torsion [rad]
    ds = np.gradient(s, t, axis=0)

    arm = Arm(build_model(robot), robot)
    N = arm.ratio
    q_w, dq_w = N * (q + s), N * (dq + ds)
    q_w_des = N * (q_des + 0.9 * s)
    tau_spring = np.array([arm.spring_torque_of(si) for si in s])
    tau_ff = tau_spring / N + 0.01 * np.sin(2 * ph)
    tau_fb = 0.02 * np.exp(-t / 0.15)[:, None] * np.cos(3 * ph + np.arange(6))
    tau_w = tau_ff + tau_fb

    def flange(qs, ss):
        pos, rot = np.empty((n, 3)), np.empty((n, 3, 3))
        for k in range(n):
            arm.set_state(qs[k], ss[k])
            pos[k], rot[k] = arm.flange_pose()
        return pos, rot

    ee_pos, ee_rot = flange(q, s)
    ee_pos_des, ee_rot_des = flange(q_des, np.zeros_like(s))

    atomic_savez(run_dir / "results.npz", t=t, q=q, dq=dq, q_des=q_des, dq_des=dq_des, q_w=q_w,
                 dq_w=dq_w, q_w_des=q_w_des, tau_w=tau_w, tau_ff=tau_ff, tau_fb=tau_fb,
                 tau_spring=tau_spring, ee_pos=ee_pos, ee_pos_des=ee_pos_des, ee_rot=ee_rot,
                 ee_rot_des=ee_rot_des)
    atomic_savez(run_dir / "trajectory.npz", t=t, q=q_des, dq=dq_des, ddq=ddq_des, d3q=d3q,
                 d4q=d4q, pos_des=ee_pos_des, rot_des=ee_rot_des)

    rigid = build_model(robot, flexible=False)
    d = mujoco.MjData(rigid)
    hold = np.empty((n, 6))
    for k in range(n):
        d.qpos[:] = q_des[k]
        d.qvel[:] = 0
        mujoco.mj_forward(rigid, d)
        hold[k] = d.qfrc_bias
    idx = np.arange(0, n, 50)
    atomic_savez(run_dir / "gravity.npz", t=t, q_ref=q_des, tau_hold_model=hold,
                 t_measured=t[idx], tau_hold_measured=hold[idx] * (1 + 0.01 * np.cos(t[idx]))[:, None])

    d.qpos[:] = robot.home
    mujoco.mj_forward(rigid, d)
    full = np.zeros((6, 6))
    mujoco.mj_fullM(rigid, d, full)
    m_model = np.diag(full).copy()
    slopes = 0.2 + 0.25 * ((np.arange(48).reshape(8, 6) * 7) % 8)
    protocol = m_model * (1 + 0.05 * np.sin(np.arange(48).reshape(8, 6)))
    m_fit = full * 1.001  # (6, 6) like the real fit
    report_avg = np.array([3.66, 4.07, 2.48, 0.12, 0.02, 5.66e-4])  # seed Table 3 "Average"
    write_inertia(run_dir, InertiaResult(robot.home, slopes, protocol, m_fit, full, report_avg))

    _fake_gear_experiments(run_dir, robot)

    results = dict(np.load(run_dir / "results.npz"))
    steady = 0.5 * duration
    m = metrics_mod.compute(results, robot, (steady, float(t[-1])))
    poles = [[[0.99, 0.05], [0.99, -0.05], [0.9, 0.0], [0.002 * (i + 1), 0.0]] for i in range(6)]
    metrics = {
        "status": status, "scenario": sc.config.name, "feedforward": "report",
        "torsion": "linear", "friction_compensation": False, "hold": "average",
        "steady_state_window_s": {"start": steady, "end": float(t[-1]),
                                  "definition": "second half of the fake run"},
        **m,
        "timing": {"loop_wall_s": 0.1, "simulated_s": duration,
                   "real_time_factor": duration / 0.1, "physics_steps_per_period": 20,
                   "physics_timestep_s": robot.physics.timestep},
        "controller": {
            "sign_convention": "u_fb = -K (x - x_des)",
            "K": [[2.5 + i, 0.04, 138.4, 0.57] for i in range(6)],
            "J_design_kg_m2": m_model.tolist(),
            "joints": [{"joint": i + 1, "poles_z": poles[i],
                        "pole_magnitude": [float(np.hypot(*z)) for z in poles[i]]}
                       for i in range(6)],
            "coupled_check": {"largest_pole_magnitude": 0.9999458,
                              "times_s": np.linspace(0, duration, 16).tolist(),
                              "max_magnitude": (0.99994 + 1e-6 * np.arange(16)).tolist()}},
    }
    atomic_write_json(run_dir / "metrics.json", metrics)
    atomic_write_text(run_dir / "config.yaml", yaml.safe_dump(sc.resolved, sort_keys=False))
    return run_dir


def _fake_gear_experiments(run_dir: Path, robot) -> None:
    """stiffness.npz / transmission.npz in their layout: loops on each gear size's K1/K2/K3
    curve with a small width, and a two-per-wave-generator-turn transmission error."""
    from ur5_hd.harmonic_drive import StiffnessCurve
    from ur5_hd.identification.stiffness import gear_joints, loop_torque, size_key

    st, tr = {}, {}
    for name in gear_joints(robot):
        g = robot.gears[name]
        key = size_key(name)
        c = StiffnessCurve.of(g)
        for tag, peak in (("", g.repeated_peak_torque), ("rated_", g.rated_torque)):
            T = loop_torque(peak, 1.0, 1e-3)[1:]
            s = c.torsion(T) + 2e-5 * np.sign(-np.gradient(T))
            st[f"t_{tag}{key}"], st[f"torque_{tag}{key}"], st[f"torsion_{tag}{key}"] = (
                np.arange(1, len(T) + 1) * 1e-3, T, s)
        st[f"K_{key}"] = np.array([c.K1, c.K2, c.K3])
        st[f"hysteresis_loss_{key}"] = np.array(4e-5)
        st[f"lost_motion_{key}"] = np.array(2e-4)
        st[f"lost_motion_torque_{key}"] = np.array(0.04 * g.rated_torque)
        qw = np.linspace(-np.pi, np.pi, 4001)[:-1] * g.ratio
        tr[f"motor_angle_{key}"] = qw
        tr[f"error_{key}"] = 1e-4 * np.sin(2 * qw)
        tr[f"peak_to_peak_{key}"] = np.array(2e-4)
    atomic_savez(run_dir / "stiffness.npz", **st)
    atomic_savez(run_dir / "transmission.npz", **tr)


if __name__ == "__main__":
    import sys

    print(write_fake_run(Path(sys.argv[1]), float(sys.argv[2]) if len(sys.argv) > 2 else 1.0))
