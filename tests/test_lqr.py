"""Per-joint discrete LQR and the coupled-plant check, against independent results."""

from __future__ import annotations

import control
import mujoco
import numpy as np
import pytest
import scipy.linalg

from ur5_hd.arm import Arm
from ur5_hd.config import load_scenario
from ur5_hd.control import lqr
from ur5_hd.control.linear_model import JointModel, joint_model, joint_models, zoh
from ur5_hd.harmonic_drive import drives
from ur5_hd.model import build_model
from ur5_hd.identification.rig import steps_per_period

@pytest.fixture(scope="module")
def scenario():
    return load_scenario().config


@pytest.fixture(scope="module")
def control_cfg(scenario):
    return scenario.control


@pytest.fixture(scope="module")
def period(scenario):
    """Control period [s] (the trajectory's sample period)."""
    return scenario.control_period


@pytest.fixture(scope="module")
def nsub(scenario):
    """Physics steps per control period, from the config."""
    return steps_per_period(scenario)


@pytest.fixture(scope="module")
def J_design(scenario):
    """The link inertias the controller is designed with: the identification's protocol
    averages (seed Table 3 protocol; a non-positive one enters by its magnitude, as in
    the controller's fallback)."""
    from ur5_hd import identification as ident

    J = np.asarray(ident.joint_inertias(scenario, ident.identify_inertia(scenario)), float)
    return np.abs(J)


def test_gain_solves_the_discrete_riccati_equation(robot):
    """K from design_joint equals (R + Bd' P Bd)^-1 Bd' P Ad with P from scipy's DARE."""
    m = joint_model(drives(robot)[1], 4.07)
    Q, R, T = np.array([100.0, 1e-2, 1e4, 1e-3]), 1e-2, 1e-3
    g = lqr.design_joint(m, Q, R, T)
    Ad, Bd = zoh(m.A, m.B_u, T)
    P = scipy.linalg.solve_discrete_are(Ad, Bd, np.diag(Q), np.array([[R]]))
    K = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad).ravel()
    np.testing.assert_allclose(g.K, K, rtol=1e-6)
    assert np.abs(g.poles).max() < 1
    np.testing.assert_allclose(np.sort_complex(g.poles),
                               np.sort_complex(np.linalg.eigvals(Ad - Bd @ K[None, :])), rtol=1e-6)


def _scalar_plant(alpha: float, beta: float) -> JointModel:
    """A first-order continuous plant x' = alpha x + beta u in JointModel form (design_joint
    reads A and B_u only)."""
    return JointModel(np.array([[alpha]]), np.array([[beta, 0.0]]), 0.0, 0.0, 0.0, 1.0, 1.0)


def _scalar_dlqr(a: float, b: float, q: float, r: float) -> tuple[float, float]:
    """Closed form of the scalar discrete LQR x+ = a x + b u, cost sum q x^2 + r u^2: the
    DARE P = q + a^2 P - (a b P)^2 / (r + b^2 P) is the quadratic
    b^2 P^2 + (r - a^2 r - q b^2) P - q r = 0, whose positive root is the stabilising
    solution; K = a b P / (r + b^2 P). Returns (K, P)."""
    c2, c1, c0 = b**2, r - a**2 * r - q * b**2, -q * r
    P = (-c1 + np.sqrt(c1**2 - 4 * c2 * c0)) / (2 * c2)
    return a * b * P / (r + b**2 * P), P


@pytest.mark.parametrize("alpha", [20.0, 0.0, -50.0])   # unstable, integrator, stable [1/s]
def test_design_joint_equals_the_scalar_closed_form(alpha):
    """The package's design (ZOH + discrete LQR + pole analysis) on x' = alpha x + beta u:
    the ZOH is a = e^(alpha T), b = beta (e^(alpha T) - 1) / alpha (b = beta T for
    alpha = 0), K and the pole a - b K follow from the closed-form DARE. Two limits that do
    not use the closed form: cheap control (r -> 0) is dead-beat, K -> a / b, pole -> 0;
    expensive control (r -> oo) mirrors an unstable pole into the unit circle,
    K -> (a - 1/a) / b, pole -> 1 / a, and leaves a stable plant nearly alone,
    K -> a b q / (r (1 - a^2)). With x = b^2 P / r the DARE reads
    x^2 + (1 - a^2 - e) x - e = 0, e = q b^2 / r, so the expensive limits hold to relative
    order e / (a^2 - 1)^2 (1e-6 at r = 1e4, alpha = 20 /s) and the cheap one to order r."""
    beta, T, q, r = 3.0, 1e-3, 2.0, 0.5
    a = np.exp(alpha * T)
    b = beta * T if alpha == 0 else beta * (a - 1) / alpha
    K, _ = _scalar_dlqr(a, b, q, r)
    g = lqr.design_joint(_scalar_plant(alpha, beta), [q], r, T)
    assert g.K.shape == (1,)
    assert g.K[0] == pytest.approx(K, rel=1e-9)
    assert g.poles[0] == pytest.approx(a - b * K, rel=1e-9)
    assert abs(g.poles[0]) < 1
    cheap = lqr.design_joint(_scalar_plant(alpha, beta), [q], 1e-12, T)
    assert cheap.K[0] == pytest.approx(a / b, rel=1e-6) and abs(cheap.poles[0]) < 1e-6
    if alpha != 0:       # (an integrator's expensive limit is K -> 0 at a pole -> 1)
        dear = lqr.design_joint(_scalar_plant(alpha, beta), [q], 1e4, T)
        if a > 1:
            assert dear.K[0] == pytest.approx((a - 1 / a) / b, rel=1e-5)
            assert dear.poles[0] == pytest.approx(1 / a, rel=1e-5)
        else:
            assert dear.K[0] == pytest.approx(a * b * q / (1e4 * (1 - a**2)), rel=1e-3)
            assert dear.poles[0] == pytest.approx(a, rel=1e-5)


def test_s_plane_of_known_poles():
    T = 1e-3
    s = -2 * np.pi * 50 * 0.3 + 1j * 2 * np.pi * 50 * np.sqrt(1 - 0.3**2)
    zeta, f = lqr.s_plane(np.exp(np.array([s]) * T), T)
    assert np.isclose(zeta[0], 0.3, rtol=1e-10) and np.isclose(f[0], 50.0, rtol=1e-10)


def test_continuous_gain_at_1khz_is_unstable_but_dlqr_is_stable(robot, control_cfg, period,
                                                                 J_design):
    """The continuous lqr gain, held at the 1 ms period, destabilises the sampled loop of
    the wrist joints; the dlqr gain on the ZOH model does not."""
    c = control_cfg
    for i in (3, 4, 5):
        m = joint_model(drives(robot)[i], J_design[i])
        Kc, _, _ = control.lqr(m.A, m.B_u, np.diag(c.lqr_q[i]), np.array([[c.lqr_r[i]]]))
        assert np.linalg.eigvals(m.A - m.B_u @ Kc).real.max() < 0     # fine in continuous time
        Ad, Bd = zoh(m.A, m.B_u, period)
        assert np.abs(np.linalg.eigvals(Ad - Bd @ Kc)).max() > 1.0    # unstable when sampled
        g = lqr.design_joint(m, c.lqr_q[i], c.lqr_r[i], period, c.link_feedback[i])
        assert np.abs(g.poles).max() < 1.0


def test_motor_only_design_has_no_link_gain(robot):
    m = joint_model(drives(robot)[5], 5.6e-4)
    g = lqr.design_joint(m, [1.0, 1e-4, 0.0, 0.0], 1e-2, 1e-3, link_feedback=False)
    assert g.K[2] == 0 and g.K[3] == 0 and g.K[0] > 0 and g.K[1] > 0
    # the rigid design's loop: motor + link inertia as one body (independent 2x2 check)
    Jt = 0.091e-4 + 5.6e-4 / 100**2
    Ar = np.array([[0, 1], [0, -6.4e-4 / Jt]])
    Ad, Bd = zoh(Ar, np.array([[0], [1 / Jt]]), 1e-3)
    assert np.abs(np.linalg.eigvals(Ad - Bd @ g.K[None, :2])).max() < 1


@pytest.fixture(scope="module")
def arm(robot):
    return Arm(build_model(robot), robot)


def test_measurement_matrix_reads_the_encoders(arm):
    rng = np.random.default_rng(1)
    arm.set_state(rng.normal(size=6), 1e-4 * rng.normal(size=6), rng.normal(size=6),
                  100 * rng.normal(size=6))
    z = np.concatenate([arm.data.qpos, arm.data.qvel])
    x = np.einsum("ijk,k->ij", lqr.measurement_matrix(arm), z)
    np.testing.assert_allclose(x[:, 0], arm.q_w, rtol=1e-14)
    np.testing.assert_allclose(x[:, 1], arm.dq_w, rtol=1e-14)
    np.testing.assert_allclose(x[:, 2], arm.q, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(x[:, 3], arm.dq, rtol=1e-14, atol=1e-15)


def test_sampled_plant_predicts_a_held_period(robot, nsub):
    """The linear held-period map from mjd_transitionFD^nsub (linearised with the friction
    loss removed) predicts a small perturbation of the real model, Coulomb friction on,
    over one period while every rotor slides (sliding friction is a constant torque)."""
    m = build_model(robot)
    a = Arm(m, robot)
    q = robot.home + 0.1
    a.set_state(q, np.full(6, 1e-4), np.full(6, 0.2))
    tau = np.full(6, 0.01)
    a.set_motor_torque(tau)
    A, B = lqr.sampled_plant(a, nsub)
    d0 = mujoco.MjData(m)
    mujoco.mj_copyData(d0, m, a.data)

    def run(dz, du):
        d = mujoco.MjData(m)
        mujoco.mj_copyData(d, m, d0)
        d.qpos[:] += dz[:m.nq]
        d.qvel[:] += dz[m.nq:]
        d.ctrl[a.actuator] = tau + du
        mujoco.mj_step(m, d, nstep=nsub)
        return np.concatenate([d.qpos, d.qvel])

    base = run(np.zeros(24), np.zeros(6))
    rng = np.random.default_rng(0)
    dz = 1e-6 * rng.normal(size=24)
    du = 1e-4 * rng.normal(size=6)
    pred = A @ dz + B @ du
    got = run(dz, du) - base
    assert np.abs(got - pred).max() < 1e-3 * np.abs(got).max()


def _states(arm, robot, n=4):
    poses = [robot.home + 0.2 * np.sin(np.arange(6) + k) for k in range(n)]
    return [(q, np.zeros(6), np.zeros(6), None, np.zeros(6)) for q in poses], np.arange(n)


def test_default_gains_are_stable_on_the_coupled_plant(arm, robot, control_cfg, period, nsub,
                                                       J_design):
    c = control_cfg
    g = lqr.design(joint_models(arm.drives, J_design), c.lqr_q, c.lqr_r, period,
                   c.link_feedback)
    st, t = _states(arm, robot)
    chk = lqr.coupled_check(arm, lqr.gain_matrix(g), nsub, period, st, t)
    assert chk.largest < 1.0
    # each joint alone is stable too
    assert max(np.abs(x.poles).max() for x in g) < 1.0


def test_uniform_weights_stable_per_joint_diverge_coupled(arm, robot, control_cfg, period, nsub,
                                                          J_design):
    """A uniform Q (the same weights on every joint) gives six per-joint designs that are
    each stable, but the coupled arm is unstable -- the reason for the coupled check."""
    c = control_cfg
    Q = np.tile([100.0, 1e-2, 1e6, 10.0], (6, 1))
    g = lqr.design(joint_models(arm.drives, J_design), Q, np.ones(6), period)
    assert max(np.abs(x.poles).max() for x in g) < 1.0
    st, t = _states(arm, robot)
    chk = lqr.coupled_check(arm, lqr.gain_matrix(g), nsub, period, st, t)
    assert chk.largest > 1.0


def _settled_within_the_start(period: float) -> float:
    """|z| per control period of a mode whose time constant is the default 1 s smooth start
    (configs/default.yaml trajectory.ramp_time): the modes the controller acts on must decay
    at least that fast, so that the start's transients are down by e^-3 when the steady-state
    window opens 3 s in (ramp + one lap)."""
    ramp_time = 1.0
    return float(np.exp(-period / ramp_time))


def test_largest_coupled_pole_is_the_aliased_wrist3_spring_mode(arm, robot, control_cfg, period, nsub,
                                                                J_design):
    """With the default gains the slowest-decaying pole is wrist 3's spring mode: link 6
    (axial inertia 1e-4 kg m^2, Table 1) on K1 = 4700 Nm/rad against the reflected rotor
    (100^2 * 0.091e-4 kg m^2) rings at sqrt(4700 (1/1e-4 + 1/0.091)) / 2 pi = 1092 Hz, seen
    by the 1 kHz loop at its alias ~92 Hz; it keeps only its physical damping (|z| < 1, not
    excited), while every other mode decays at |z| < 0.999 per period."""
    c = control_cfg
    g = lqr.design(joint_models(arm.drives, J_design), c.lqr_q, c.lqr_r, period,
                   c.link_feedback)
    st, t = _states(arm, robot)
    chk = lqr.coupled_check(arm, lqr.gain_matrix(g), nsub, period, st, t)
    f_wrist = np.sqrt(4700 * (1 / 1e-4 + 1 / (100**2 * 0.091e-4))) / (2 * np.pi)
    alias = abs(f_wrist - 1000.0)
    assert np.all(np.abs(chk.worst_frequency - alias) < 0.1 * alias + 5)
    assert chk.largest_controlled < chk.largest < 1.0
    # Its physical damping: the reflected motor friction c = N^2 B_mw acts on the rotor,
    # which takes the fraction J6 / (J6 + N^2 Jin) of the mode's kinetic energy, so the
    # mode decays at sigma = c J6 / (2 N^2 Jin (J6 + N^2 Jin)) = 0.039 1/s and
    # |z| = exp(-sigma T) = 0.99996 per period. The controller must not make it worse.
    Jr, c6, J6 = 100**2 * 0.091e-4, 100**2 * 6.4e-4, 1e-4
    z_physical = np.exp(-c6 * J6 / (2 * Jr * (J6 + Jr)) * period)
    assert chk.largest <= z_physical
    assert chk.largest_controlled < _settled_within_the_start(period)


# ---- friction state: a joint whose rotor stands still ---------------------------------

#: standstill speed at the gear output [rad/s] for the tests (a reference at 1e-2 rad/s)
SPEED = 1e-2

@pytest.fixture(scope="module")
def moving(robot, scenario, J_design):
    """The default scenario's reference (joint 5 stands still at -90 deg: its link carries
    no torque about its axis) with the inverse-dynamics feedforward (exact rigid-body
    torques, Coulomb compensation on) and the default gains."""
    from ur5_hd import ik
    from ur5_hd.control import feedforward as ffm

    traj = ik.solve_trajectory(scenario)
    arm = Arm(build_model(robot), robot)
    ff = ffm.compute(traj, arm.drives, mode="inverse_dynamics", torsion="nonlinear",
                     rigid_model=build_model(robot, flexible=False), friction=True,
                     smoothing_speed=scenario.control.friction_smoothing_speed)
    c = scenario.control
    K = lqr.gain_matrix(lqr.design(joint_models(arm.drives, J_design), c.lqr_q, c.lqr_r,
                                   scenario.control_period, c.link_feedback))
    return traj, arm, ff, K


def _check_at(moving, ks, nsub, period, K=None):
    traj, arm, ff, K0 = moving
    st = [(ff.q_des[k], ff.s_des[k], ff.dq_des[k], ff.dq_w_des[k], ff.u_ff[k]) for k in ks]
    lk = [lqr.standstill(arm, ff.dq_w_des[k], ff.u_ff[k], ff.tau_link[k], SPEED) for k in ks]
    return lqr.coupled_check(arm, K0 if K is None else K, nsub, period, st, ff.t[ks], locked=lk)


def test_standstill_flags_the_resting_rotor_only(moving):
    traj, arm, ff, K = moving
    for k in (1000, 1700, 2500, 3300):
        got = lqr.standstill(arm, ff.dq_w_des[k], ff.u_ff[k], ff.tau_link[k], SPEED)
        assert got.tolist() == [False] * 4 + [True, False], k
    # a torque above breakaway (C+ at the output) on the resting rotor makes it slide
    k = 1700
    u = ff.u_ff[k].copy()
    u[4] += 1.01 * arm.drives[4].output_coulomb_plus / arm.ratio[4]
    assert not lqr.standstill(arm, ff.dq_w_des[k], u, ff.tau_link[k], SPEED)[4]
    # and a reference speed above the standstill speed too
    v = ff.dq_w_des[k].copy()
    v[4] = 1.01 * SPEED * arm.ratio[4]
    assert not lqr.standstill(arm, v, ff.u_ff[k], ff.tau_link[k], SPEED)[4]


def _true_loop_jacobian(moving, k, nsub, pre=100):
    """Central-difference Jacobian of one period of the real loop (friction on, the
    controller's law tau = u_hold + K x_des - K x), after ``pre`` periods on the loop."""
    from ur5_hd.control.controller import Controller

    traj, arm, ff, K = moving
    m = arm.model
    ctl = Controller(arm, K, ff)
    arm.set_state(ff.q_des[k - pre], ff.s_des[k - pre], ff.dq_des[k - pre], ff.dq_w_des[k - pre])

    def period_(d, kk):
        d.ctrl[arm.actuator] = ctl.torque(kk, np.concatenate([d.qpos, d.qvel]))
        mujoco.mj_step(m, d, nstep=nsub)

    for kk in range(k - pre, k):
        period_(arm.data, kk)
    d = mujoco.MjData(m)

    def run(dz):
        mujoco.mj_copyData(d, m, arm.data)
        d.qpos[:] += dz[:m.nq]
        d.qvel[:] += dz[m.nq:]
        period_(d, k)
        return np.concatenate([d.qpos, d.qvel])

    n, eps = m.nq + m.nv, 1e-8
    return np.column_stack([(run(e) - run(-e)) / (2 * eps) for e in eps * np.eye(n)])


def test_locked_variant_matches_the_true_friction_on_loop(moving, nsub, period):
    """The true loop's link-5 spring mode on the stuck rotor (eigenvector: torsion 5) has the
    |z| and frequency of the check's locked variant, not of the friction-free one; the
    stuck rotor's own angle is the neutral pole z = 1 of the true loop."""
    traj, arm, ff, K = moving
    k = 2500
    z, V = np.linalg.eig(_true_loop_jacobian(moving, k, nsub))
    pos = np.abs(V[:arm.model.nv]) ** 2
    mode = pos[arm.spring_dof[4]] > 0.5 * pos.sum(axis=0)
    assert mode.sum() == 2                                       # one conjugate pair
    z_true = np.abs(z[mode]).max()
    f_true = lqr.s_plane(z[mode][:1], period)[1][0]
    assert np.abs(np.abs(z) - 1).min() < 1e-7                    # the stuck rotor angle
    chk = _check_at(moving, [k], nsub, period)
    assert chk.locked[0].tolist() == [False] * 4 + [True, False]
    assert abs(chk.locked_frequency[0] - f_true) < 0.01 * f_true
    # The coupling moves |z| away from 1 by ~6e-5 here: the growth rate ln|z| / T that the
    # run prints (two significant digits) must be right to 1 %. The check linearises at the
    # desired state, the true loop runs ~1e-4 rad off it (a relative change of the coupling
    # of that order) and the central differences (eps = 1e-8) carry ~1e-8 round-off: both
    # far below 1 % of 6e-5.
    assert abs(chk.locked_mode[0] - z_true) < 0.01 * abs(z_true - 1)
    # the friction-free linearisation has no such undamped mode: it misses it
    free = lqr.coupled_check(arm, K, nsub, period, [(ff.q_des[k], ff.s_des[k], ff.dq_des[k],
                                                     ff.dq_w_des[k], ff.u_ff[k])], [0.0])
    assert free.max_controlled[0] < z_true - 1e-3


def test_default_design_stable_in_both_friction_states(moving, nsub, period):
    """Every mode the default controller acts on decays with the rotor of joint 5 free and
    stuck, and the wrist-3 spring mode decays no slower than with the controller off."""
    chk = _check_at(moving, [900, 1500, 2100, 2700, 3300], nsub, period)
    assert chk.locked[:, 4].all()
    assert chk.largest_controlled < _settled_within_the_start(period)
    assert chk.wrist3_excess <= 0.0
    assert np.isfinite(chk.locked_mode).all()
    # with the controller off the arm itself is unstable (gravity on the flexible chain)
    off = _check_at(moving, [900, 1500, 2100, 2700, 3300], nsub, period, K=0 * moving[3])
    assert off.largest_controlled > 1.0


#: gain scales of the README's margin claim: all gains by each of 0.5, 0.6, ..., 1.3
ALL_GAINS_SCALES = np.round(np.arange(0.5, 1.31, 0.1), 2)
#: and each single joint's gains by 1.5
ONE_JOINT_SCALE = 1.5


def test_default_gains_have_margin(moving, nsub, period):
    """The margins the README states, checked by the run's own gate criterion (every mode
    the controller acts on |z| < 1 in both friction states, the wrist-3 mode no worse than
    with the controller off) at five poses along the default path: all gains scaled by
    each of 0.5, 0.6, ..., 1.3, and each joint's gains alone by 1.5."""
    K = moving[3]
    ks = [900, 1500, 2100, 2700, 3300]
    variants = [(f"all x {s:g}", K * s) for s in ALL_GAINS_SCALES]
    for j in range(6):
        Kj = K.copy()
        Kj[j] *= ONE_JOINT_SCALE
        variants.append((f"joint {j + 1} x {ONE_JOINT_SCALE:g}", Kj))
    for name, Kv in variants:
        chk = _check_at(moving, ks, nsub, period, K=Kv)
        assert chk.largest_controlled < 1.0 and chk.wrist3_excess <= 0.0, (
            name, chk.largest_controlled, chk.wrist3_excess)


def test_feedback_false_does_not_trip_the_gate(moving):
    """control.feedback false: the check sees the open-loop plant (unstable, which would
    fail the gate) and design() does not raise; the note says it is not gated."""
    from ur5_hd.control import design as sim

    traj = moving[0]
    sc = load_scenario(overrides=["control.feedback=false", "control.stability_check=error",
                                  "control.feedforward=inverse_dynamics", "control.check_points=3"])
    J = np.ones(6)
    des = sim.design(sc.config, traj, J, np.zeros_like(traj.q), use_cache=False)
    assert sim.coupled_problems(des.coupled)          # the closed-loop gate would trip
    notes = sim.coupled_notes(des.coupled, feedback=False)
    assert len(notes) == 1 and "not gated" in notes[0]
