"""Seed section 5's per-joint linear model: A and B entry by entry, the exact ZOH map, and
the real nonlinear drive (K1 region, gravity and Coulomb friction off) against the linear
model's exact response to a small motor-torque step."""

from __future__ import annotations

import numpy as np
import scipy.integrate
import scipy.linalg

from ur5_hd.arm import Arm
from ur5_hd.control.linear_model import joint_model, zoh
from ur5_hd.harmonic_drive import drives
from ur5_hd.model import build_drive_rig


def test_A_B_entries_match_the_report(robot):
    # Typed from seed section 2 / datasheet: HFUS-20, N = 100, Jin = 0.404e-4 kg m^2,
    # K1 = 1.6e4 Nm/rad, B_mw = 6.4e-4 Nm s/rad; J_i = 3.66 kg m^2 (Table 3, joint 1).
    N, Jm, k, Bm, J = 100.0, 0.404e-4, 1.6e4, 6.4e-4, 3.66
    m = joint_model(drives(robot)[0], J)
    A_report = np.array([[0, 1, 0, 0],
                         [-k / (N**2 * Jm), -Bm / Jm, k / (N * Jm), 0],
                         [0, 0, 0, 1],
                         [k / (N * J), 0, -k / J, 0]])
    B_report = np.array([[0, 0], [1 / Jm, 0], [0, 0], [0, 1 / J]])
    np.testing.assert_allclose(m.A, A_report, rtol=1e-14, atol=0)
    np.testing.assert_allclose(m.B, B_report, rtol=1e-14, atol=0)
    # HFUS-14 on the wrists: Jin = 0.091e-4, K1 = 4700
    m6 = joint_model(drives(robot)[5], 5.66e-4)
    assert np.isclose(m6.A[1, 0], -4700 / (100**2 * 0.091e-4), rtol=1e-14)
    assert np.isclose(m6.A[3, 2], -4700 / 5.66e-4, rtol=1e-14)


def test_zoh_equals_the_integral_of_the_matrix_exponential(robot):
    m = joint_model(drives(robot)[4], 0.02)
    T = 1e-3
    Ad, Bd = zoh(m.A, m.B_u, T)
    np.testing.assert_allclose(Ad, scipy.linalg.expm(m.A * T), rtol=1e-12, atol=1e-12)
    # Bd = int_0^T expm(A s) ds B, by adaptive quadrature
    integral, _ = scipy.integrate.quad_vec(lambda s: scipy.linalg.expm(m.A * s) @ m.B_u, 0, T,
                                           epsabs=1e-14, epsrel=1e-12)
    np.testing.assert_allclose(Bd, integral, rtol=1e-8, atol=1e-12 * np.abs(integral).max())


def test_single_drive_step_response_matches_the_linear_model(robot, variant):
    """Joint 1's drive on a fixed base with a 1.5 kg m^2 load, Coulomb friction and gravity
    off: a 0.02 Nm motor-torque step keeps the torsion in the K1 region; link angle and
    torsion follow the exact solution of x' = A x + B u to within omega h of their peaks:
    MuJoCo's semi-implicit Euler is first order, its positions lag the exact flow by about
    half a step of the velocity, i.e. by omega h / 2 of the oscillating part, omega the
    drive's spring mode sqrt(K1 (1/J + 1/(N^2 Jin))) and h the physics step."""
    rb = variant(robot, coulomb=False, gravity=False)
    J = 1.5
    arm = Arm(build_drive_rig(rb, 0, J), rb)
    arm.set_state(np.zeros(1))
    u = 0.02
    arm.set_motor_torque([u])
    m = joint_model(arm.drives[0], J)
    dt = arm.model.opt.timestep
    n, every = 2000, 20                       # 0.1 s, compared every ms
    Ad, Bd = zoh(m.A, m.B_u, every * dt)
    x = np.zeros(4)
    sim, lin = [], []
    for _ in range(n // every):
        arm.step(every)
        x = Ad @ x + Bd[:, 0] * u
        sim.append([arm.q_w[0], arm.q[0], arm.torsion[0]])
        lin.append([x[0], x[2], x[0] / m.N - x[2]])
    sim, lin = np.array(sim), np.array(lin)
    assert np.abs(sim[:, 2]).max() < arm.curves[0].phi1      # stayed in the K1 region
    omega = np.sqrt(1.6e4 * (1 / J + 1 / (100**2 * 0.404e-4)))     # HFUS-20: K1, Jin, N
    for col in range(3):
        err = np.abs(sim[:, col] - lin[:, col]).max() / np.abs(lin[:, col]).max()
        assert err < omega * dt, (col, err, omega * dt)
