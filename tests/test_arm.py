"""The Arm state API and the flexible dynamics: state round trips, the link-side mass matrix
against the rigid model, energy conservation / dissipation, and the native spring against
the exact-curve passive callback."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ur5_hd.arm import Arm, make_arm
from ur5_hd.errors import ConfigError, ModelError
from ur5_hd.model import build_drive_rig, build_model

N = 100.0


def test_set_state_round_trip(seed_robot):
    arm = make_arm(seed_robot)
    rng = np.random.default_rng(4)
    q, s = rng.uniform(-3, 3, 6), rng.uniform(-2e-3, 2e-3, 6)
    dq, dq_w = rng.uniform(-1, 1, 6), rng.uniform(-100, 100, 6)
    arm.set_state(q, torsion=s, dq=dq, dq_w=dq_w)
    np.testing.assert_allclose(arm.q, q, rtol=0, atol=1e-15)
    np.testing.assert_allclose(arm.torsion, s, rtol=0, atol=1e-18)
    np.testing.assert_allclose(arm.q_w, N * (q + s), rtol=1e-15)  # s = q_w/N - q
    np.testing.assert_allclose(arm.dq, dq, rtol=0, atol=1e-14)
    np.testing.assert_allclose(arm.dq_w, dq_w, rtol=1e-15)
    np.testing.assert_allclose(arm.spring_torque, [c.torque(x) for c, x in zip(arm.curves, s)],
                               rtol=1e-14)
    arm.set_state(q, dq=dq)  # default: no torsion, motors follow (dq_w = N dq)
    np.testing.assert_allclose(arm.dq_w, N * dq, rtol=1e-14)
    np.testing.assert_array_equal(arm.torsion, np.zeros(6))


def test_motor_torque_is_multiplied_by_the_gear(robot, variant):
    """From rest with zero torsion, gravity and friction off: the rotor accelerates at
    N tau_w / (N^2 Jin) at the first instant (the spring is still relaxed; seed fidelity:
    no transmission error winds it)."""
    r = variant(robot, viscous=False, coulomb=False, gravity=False, fidelity="seed")
    arm = make_arm(r)
    arm.set_state(r.home)
    tau = np.array([0.01, -0.02, 0.03, -0.004, 0.005, -0.006])
    arm.set_motor_torque(tau)
    mujoco.mj_forward(arm.model, arm.data)
    Jin = np.array([0.404e-4] * 3 + [0.091e-4] * 3)
    np.testing.assert_allclose(arm.data.qacc[arm.motor_dof], N * tau / (N**2 * Jin), rtol=1e-9)


def test_link_mass_matrix_equals_the_rigid_model(robot):
    arm = make_arm(robot)
    rigid = build_model(robot, flexible=False)
    d = mujoco.MjData(rigid)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = rng.uniform(-3, 3, 6)
        arm.set_state(q)
        d.qpos[:] = q
        mujoco.mj_forward(rigid, d)
        M = np.zeros((6, 6))
        mujoco.mj_fullM(rigid, d, M)
        np.testing.assert_allclose(arm.link_mass_matrix(), M, rtol=1e-9, atol=1e-12)


def test_arm_drives_a_single_joint_rig(robot):
    arm = Arm(build_drive_rig(robot, 4, 0.01), robot)
    assert arm.n == 1 and list(arm.joints) == [4]
    arm.set_state([0.2], torsion=[1e-4])
    assert arm.q[0] == pytest.approx(0.2) and arm.torsion[0] == 1e-4
    assert arm.drives[0].gear is robot.gear(4)


def test_bad_arm_arguments(robot):
    with pytest.raises(ConfigError, match="spring"):
        Arm(build_model(robot), robot, spring="exact")
    with pytest.raises(ModelError, match="flexible"):
        Arm(build_model(robot, flexible=False), robot)


# ---- energy -------------------------------------------------------------------------------

def _energy_run(arm: Arm, seconds: float):
    """Step ``seconds`` one step at a time. Returns (E, E_leapfrog) per step [J]:
    E_k = 1/2 v_k' M(q_k) v_k + U(q_k) and the symplectic-Euler invariant
    E~_k = 1/2 v_k' M(q_k) v_{k+1} + U(q_k) (leapfrog: v_k, v_{k+1} are the half-step
    velocities around q_k; for a linear system E~ is conserved exactly)."""
    m, d = arm.model, arm.data
    n = int(round(seconds / m.opt.timestep))
    M = np.zeros((m.nv, m.nv))
    E, Et = np.empty(n), np.empty(n)
    v_prev, U_prev = d.qvel.copy(), arm.spring_energy()
    for k in range(n):
        arm.step(1)  # afterwards d.qM is M(q_k) of the state the step started from
        mujoco.mj_fullM(m, d, M)
        E[k] = 0.5 * v_prev @ M @ v_prev + U_prev
        Et[k] = 0.5 * v_prev @ M @ d.qvel + U_prev
        v_prev, U_prev = d.qvel.copy(), arm.spring_energy()
    return E, Et


def _excited(r, rng):
    arm = make_arm(r)
    phi2 = np.array([c.phi2 for c in arm.curves])
    arm.set_state(r.home + rng.uniform(-0.3, 0.3, 6), torsion=rng.uniform(-1.5, 1.5, 6) * phi2,
                  dq=rng.uniform(-0.5, 0.5, 6))
    return arm


def test_energy_has_no_secular_drift_without_friction(robot, variant):
    """Gravity and friction off, torsions through all three regions, 2 s: the mean energy
    over the last 0.1 s equals that over the first 0.1 s within 0.1 % (the raw energy
    oscillates by ~0.5 % at the wrist-3 frequency: symplectic Euler's bounded error)."""
    r = variant(robot, viscous=False, coulomb=False, gravity=False, fidelity="seed")
    arm = _excited(r, np.random.default_rng(1))
    E, Et = _energy_run(arm, 2.0)
    w = int(0.1 / arm.model.opt.timestep)
    drift = (E[-w:].mean() - E[:w].mean()) / E[0]
    assert abs(drift) < 1e-3
    assert (E.max() - E.min()) / E[0] < 0.02  # bounded
    assert abs(Et[-w:].mean() - Et[:w].mean()) / E[0] < 1e-4
    # independent check of the spring energy: MuJoCo's own potential (joint + tendon springs)
    m, d = arm.model, arm.data
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    mujoco.mj_forward(m, d)
    assert d.energy[0] == pytest.approx(arm.spring_energy(), rel=1e-10)


def test_viscous_friction_dissipates_energy_monotonically(robot, variant):
    """Viscous friction on (Coulomb and gravity off): the symplectic-Euler invariant E~
    decreases at every single step; the raw energy E is only monotone on average (it
    oscillates within a step), so its 10 ms window means are checked."""
    r = variant(robot, coulomb=False, gravity=False, fidelity="seed")
    arm = _excited(r, np.random.default_rng(1))
    E, Et = _energy_run(arm, 0.5)
    assert np.all(np.diff(Et) < 0)
    assert Et[-1] < 0.5 * Et[0]
    w = int(0.01 / arm.model.opt.timestep)
    means = E[: E.size // w * w].reshape(-1, w).mean(axis=1)
    assert np.all(np.diff(means) < 0)


# ---- native spring == the plugin's curve --------------------------------------------------

def _torque_program(k: int) -> np.ndarray:
    """Closed motor-torque profile [Nm] for control period k (1 ms): a 5 Hz sine per joint
    large enough to drive every flexspline through K1, K2 and K3, both signs."""
    amp = np.array([1.2, 1.2, 1.2, 0.25, 0.25, 0.25])
    return amp * np.sin(2 * np.pi * 5 * k * 1e-3 + np.arange(6))


@pytest.mark.parametrize("fidelity", ["seed", "full"])
def test_native_spring_equals_the_callback(robot, variant, fidelity):
    """Both spring realisations (MuJoCo's spring, the plugin's curve) give the same motion
    (with ``full``: with the damping, the hysteresis elements and the transmission error,
    which both share)."""
    r = variant(robot, gravity=False, fidelity=fidelity)
    native, callback = make_arm(r, "native"), make_arm(r, "callback")
    assert mujoco.get_mjcb_passive() is None
    # start wound into K3 (the wrists' links are too light for the motor torque alone to
    # load their springs beyond T2), then drive
    s0 = 1.5 * np.array([c.phi2 for c in native.curves]) * np.array([1, -1, 1, -1, 1, -1])
    for arm in (native, callback):
        arm.set_state(r.home, torsion=s0)
    visited = np.zeros((6, 3), dtype=bool)
    for k in range(300):
        tau = _torque_program(k)
        for arm in (native, callback):
            arm.set_motor_torque(tau)
            arm.step(20)
        visited[np.arange(6), native.regions] = True
        np.testing.assert_allclose(native.data.qpos, callback.data.qpos, rtol=0, atol=1e-12)
    # every joint went through all three regions (with full, joint 6's flexspline damping,
    # zeta 12 % at 1.1 kHz, settles the start's K3 torsion within the first period)
    assert visited[: 6 if fidelity == "seed" else 5].all(), visited
    np.testing.assert_allclose(native.data.qvel, callback.data.qvel, rtol=0, atol=1e-8)
    assert mujoco.get_mjcb_passive() is None


def test_callback_mode_has_no_native_spring(robot, variant):
    """Sanity of the reference: the callback-mode model has no MuJoCo spring (no joint
    stiffness, no tendons), and its plugin applies the whole curve."""
    r = variant(robot, gravity=False, fidelity="seed")
    arm = make_arm(r, "callback")
    assert arm.model.ntendon == 0 and np.all(arm.model.jnt_stiffness == 0)
    s = np.array([c.phi2 for c in arm.curves]) * 2
    arm.set_state(r.home, torsion=s)
    np.testing.assert_allclose(-arm.data.qfrc_passive[arm.spring_dof], arm.spring_torque, rtol=1e-14)


def test_full_arm_below_breakaway_stays_exactly_at_rest(robot, variant):
    """Six coupled frictionloss constraints (gravity off): motor torques below each joint's
    breakaway (|tau_w| < 0.011 Nm motor side) leave the whole arm at rest for 0.5 s; 20 %
    above breakaway on one joint, that joint moves (seed fidelity: the transmission error
    would wind the springs at rest)."""
    r = variant(robot, gravity=False, fidelity="seed")
    arm = make_arm(r)
    rng = np.random.default_rng(0)
    tau = rng.uniform(-0.0105, 0.0105, 6)
    arm.set_state(r.home)
    q0 = arm.data.qpos.copy()
    arm.set_motor_torque(tau)
    arm.step(10000)
    assert np.abs(arm.data.qpos - q0).max() < 1e-15
    assert np.abs(arm.data.qvel).max() < 1e-15
    tau[2] = 1.2 * 0.012
    arm.set_motor_torque(tau)
    arm.step(2000)
    assert arm.q_w[2] - N * q0[arm.motor_qpos[2]] > 1e-3
