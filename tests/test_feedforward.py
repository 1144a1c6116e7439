"""Feedforward (seed 6.1 and the extensions) against closed forms and independent
computations."""

from __future__ import annotations

from typing import NamedTuple

import mujoco
import numpy as np
import pytest

from ur5_hd.control import feedforward as ffm
from ur5_hd.control.linear_model import joint_models
from ur5_hd.harmonic_drive import drives
from ur5_hd.model import build_model


class Traj(NamedTuple):
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    d3q: np.ndarray
    d4q: np.ndarray


def sine_trajectory(n=1500, dt=1e-3):
    """q_i = a_i sin(w_i t + p_i) + c_i with exact derivatives."""
    t = np.arange(n) * dt
    a = np.array([0.5, 0.3, 0.4, 0.6, 0.2, 0.8])
    w = np.array([3.0, 2.0, 4.0, 5.0, 6.0, 3.5])
    p = np.array([0.1, 0.4, 0.2, 0.0, 0.9, 0.3])
    c = np.array([0.0, -1.2, 1.4, -1.6, -1.5, 0.2])
    ph = w * t[:, None] + p
    d = [a * np.sin(ph) + c, a * w * np.cos(ph), -a * w**2 * np.sin(ph),
         -a * w**3 * np.cos(ph), a * w**4 * np.sin(ph)]
    return Traj(t, *d), (a, w, p)


def test_report_feedforward_cancels_the_linear_model_exactly(robot):
    """B u_ff + A x_des - dx_des = 0 (all four rows) with the exact J, seed 6.1. dx_des is
    the time derivative of x_des written out by hand from the seed's formula
    q_w_des = N q + N J ddq / k_f - N tau_g / k_f with the analytic tau_g (not the code's
    dq_w_des / ddq_w_des, which would make rows 1 and 3 compare them with themselves)."""
    dr = drives(robot)
    traj, _ = sine_trajectory()
    J = np.array([3.66, 4.07, 2.48, 0.12, 0.02, 5.66e-4])
    g0, wg = np.array([0.0, 30.0, 12.0, 1.5, 0.2, 0.0]), 2.0
    tau_g = g0 * np.cos(wg * traj.t)[:, None]
    dtau_g = -g0 * wg * np.sin(wg * traj.t)[:, None]
    ddtau_g = -g0 * wg**2 * np.cos(wg * traj.t)[:, None]
    ff = ffm.compute(traj, dr, mode="report", torsion="linear", J=J, tau_g=tau_g)
    models = joint_models(dr, J)
    k_f, N = np.array([d.gear.K1 for d in dr]), 100.0
    dqw = N * traj.dq + N * J * traj.d3q / k_f - N * dtau_g / k_f
    ddqw = N * traj.ddq + N * J * traj.d4q / k_f - N * ddtau_g / k_f
    for i, m in enumerate(models):
        x = ff.x_des[:, i, :]                                     # (n, 4)
        dx = np.column_stack([dqw[:, i], ddqw[:, i], traj.dq[:, i], traj.ddq[:, i]])
        inputs = np.column_stack([ff.u_ff[:, i], tau_g[:, i]])
        res = inputs @ m.B.T + x @ m.A.T - dx
        scale = np.abs(x @ m.A.T).max(axis=0) + 1.0
        assert np.all(np.abs(res) <= 1e-9 * scale), (i, np.abs(res).max(axis=0) / scale)
    # the seed's closed form of q_w_des and u_ff, typed from section 6.1
    k = np.array([d.gear.K1 for d in dr])
    N, Jm, Bm = 100.0, np.array([d.gear.input_inertia for d in dr]), 6.4e-4
    qw = N * traj.q + N * J * traj.ddq / k - N * tau_g / k
    np.testing.assert_allclose(ff.q_w_des, qw, rtol=1e-13, atol=1e-12)
    u = k * qw / N**2 + Bm * ff.dq_w_des - k * traj.q / N + Jm * ff.ddq_w_des
    np.testing.assert_allclose(ff.u_ff, u, rtol=1e-9, atol=1e-12)


def test_wave_generator_derivatives_are_exact(robot):
    """dq_w_des and ddq_w_des against the closed-form derivatives of q_w_des for an
    analytic gravity torque (the 7-point stencils of tau_g are ~1e-9 accurate)."""
    dr = drives(robot)
    traj, _ = sine_trajectory()
    J = np.array([3.0, 4.0, 2.0, 0.1, 0.02, 5e-4])
    g0, wg = np.array([5.0, 30.0, 12.0, 1.5, 0.2, 0.1]), 2.0
    tau_g = g0 * np.cos(wg * traj.t)[:, None]
    dtau_g = -g0 * wg * np.sin(wg * traj.t)[:, None]
    ddtau_g = -g0 * wg**2 * np.cos(wg * traj.t)[:, None]
    ff = ffm.compute(traj, dr, mode="report", torsion="linear", J=J, tau_g=tau_g)
    k = np.array([d.gear.K1 for d in dr])
    dqw = 100 * (traj.dq + (J * traj.d3q - dtau_g) / k)
    ddqw = 100 * (traj.ddq + (J * traj.d4q - ddtau_g) / k)
    np.testing.assert_allclose(ff.dq_w_des, dqw, rtol=0, atol=1e-9 * np.abs(dqw).max())
    np.testing.assert_allclose(ff.ddq_w_des, ddqw, rtol=0, atol=1e-7 * np.abs(ddqw).max())


def test_sample_derivatives_exact_for_polynomials():
    t = np.linspace(0, 1, 50)
    dt = t[1] - t[0]
    y = 3 * t**5 - 2 * t**3 + t - 7
    d1, d2 = ffm.sample_derivatives(y, dt)
    np.testing.assert_allclose(d1, 15 * t**4 - 6 * t**2 + 1, atol=1e-8)
    np.testing.assert_allclose(d2, 60 * t**3 - 12 * t, atol=1e-6)


def test_nonlinear_torsion_inverts_the_stiffness_curve(robot):
    """With ``torsion: nonlinear`` the spring torque at s_des is the needed link torque in
    every region; with ``linear`` it is K1 s. Shoulder torques up to 40 Nm cross K1/K2/K3."""
    dr = drives(robot)
    traj, _ = sine_trajectory()
    J = np.array([3.0, 4.0, 2.0, 0.1, 0.02, 5e-4])
    tau_g = np.zeros_like(traj.q)
    tau_g[:, 1] = 40.0 * np.sin(3.0 * traj.t)
    ffn = ffm.compute(traj, dr, mode="report", torsion="nonlinear", J=J, tau_g=tau_g)
    ffl = ffm.compute(traj, dr, mode="report", torsion="linear", J=J, tau_g=tau_g)
    T = np.column_stack([d.curve.torque(ffn.s_des[:, i]) for i, d in enumerate(dr)])
    np.testing.assert_allclose(T, ffn.tau_link, rtol=1e-12, atol=1e-12)
    K1 = np.array([1.6e4] * 3 + [4.7e3] * 3)          # datasheet K1 of HFUS-20 / HFUS-14
    np.testing.assert_allclose(ffl.s_des * K1, ffl.tau_link, rtol=1e-12, atol=1e-12)
    # datasheet torsion of HFUS-20 (T1 = 7, T2 = 25 Nm; K1/K2/K3 = 16000/25000/29000 Nm/rad)
    for T0 in (5.0, 15.0, 35.0):
        i = np.argmin(np.abs(ffn.tau_link[:, 1] - T0))
        T = ffn.tau_link[i, 1]
        phi = (T / 16000 if T <= 7 else 7 / 16000 + (T - 7) / 25000 if T <= 25
               else 7 / 16000 + 18 / 25000 + (T - 25) / 29000)
        assert abs(ffn.s_des[i, 1] - phi) < 1e-12
    # both give the same motor torque's spring part; only q_w_des differs
    assert np.abs(ffn.q_w_des - ffl.q_w_des).max() > 1e-3


def test_inverse_dynamics_equals_mass_matrix_form(robot):
    """tau_id from mj_inverse equals M(q) ddq + bias(q, dq) from mj_fullM / qfrc_bias."""
    rigid = build_model(robot, flexible=False)
    traj, _ = sine_trajectory(n=20)
    tau = ffm.inverse_dynamics(rigid, traj.q, traj.dq, traj.ddq)
    d = mujoco.MjData(rigid)
    M = np.zeros((6, 6))
    for k in range(len(traj.t)):
        d.qpos[:], d.qvel[:] = traj.q[k], traj.dq[k]
        mujoco.mj_forward(rigid, d)
        mujoco.mj_fullM(rigid, d, M)
        np.testing.assert_allclose(tau[k], M @ traj.ddq[k] + d.qfrc_bias, rtol=1e-10, atol=1e-10)


def test_coulomb_compensation_values(robot):
    """Away from zero speed: C+ = N B_mw+ + B_f+ = 100*0.008 + 0.4 = 1.2 Nm and
    C- = 100*(-0.007) - 0.4 = -1.1 Nm (seed 2.2), at the gear output."""
    dr = drives(robot)
    v = np.array([1.0, -1.0])[:, None] * np.ones(6)
    f = ffm.coulomb_compensation(dr, v, 1e-3)
    np.testing.assert_allclose(f[0], 1.2, rtol=1e-12)
    np.testing.assert_allclose(f[1], -1.1, rtol=1e-12)
    f0 = ffm.coulomb_compensation(dr, np.zeros((1, 6)), 1e-3)
    np.testing.assert_allclose(f0, 0.05, rtol=1e-12)


def test_plant_torsion_is_the_real_curve(robot):
    """plant_torsion: s = phi(T) of the datasheet's piecewise curve and ds = dT / K of the
    region (HFUS-20: T1 = 7, T2 = 25 Nm, K1/K2/K3 = 16000/25000/29000 Nm/rad), whatever the
    feedforward's torsion mode."""
    dr = drives(robot)
    T = np.array([[3.0, -15.0, 35.0, 0.0, 0.0, 0.0]])
    dT = np.array([[2.0, 5.0, -4.0, 1.0, 0.0, 0.0]])
    s, ds = ffm.plant_torsion(dr, T, dT)
    np.testing.assert_allclose(s[0, :3], [3 / 16000, -(7 / 16000 + 8 / 25000),
                                          7 / 16000 + 18 / 25000 + 10 / 29000], rtol=1e-12)
    np.testing.assert_allclose(ds[0, :4], [2 / 16000, 5 / 25000, -4 / 29000, 1 / 4700],
                               rtol=1e-12)


def test_friction_compensation_needs_the_configured_smoothing_speed(robot):
    import pytest

    traj, _ = sine_trajectory(n=10)
    kw = dict(mode="report", torsion="linear", J=np.ones(6), tau_g=np.zeros((10, 6)))
    with pytest.raises(ValueError, match="smoothing_speed"):
        ffm.compute(traj, drives(robot), friction=True, **kw)
    ff = ffm.compute(traj, drives(robot), friction=True, smoothing_speed=1e-3, **kw)
    np.testing.assert_allclose(ff.friction * 100.0,
                               ffm.coulomb_compensation(drives(robot), ff.dq_w_des / 100.0, 1e-3),
                               rtol=1e-12)


def test_interval_average_hold(robot):
    traj, _ = sine_trajectory(n=30)
    dr = drives(robot)
    J = np.ones(6)
    ff = ffm.compute(traj, dr, mode="report", torsion="linear", J=J, tau_g=np.zeros((30, 6)))
    np.testing.assert_allclose(ff.u_hold[:-1], 0.5 * (ff.u_ff[:-1] + ff.u_ff[1:]), rtol=1e-15)
    ffs = ffm.compute(traj, dr, mode="report", torsion="linear", J=J, tau_g=np.zeros((30, 6)),
                      hold="sample")
    np.testing.assert_array_equal(ffs.u_hold, ffs.u_ff)


# ---- gear compensation ------------------------------------------------------------------

def _curve_torque(s, K, T1, T2):
    """T(s) of the datasheet curve from its typed numbers (second derivation)."""
    K1, K2, K3 = K
    a = np.abs(s)
    p1 = T1 / K1
    p2 = p1 + (T2 - T1) / K2
    t = np.where(a <= p1, K1 * a, np.where(a <= p2, T1 + K2 * (a - p1), T2 + K3 * (a - p2)))
    return np.sign(s) * t


def _play(x, w):
    """Slider of a Maxwell-slip element along torsion x [rad], play half width w [rad]:
    stays while |x - z| <= w (the forward model, written here on its own)."""
    z = np.empty_like(x)
    zi = x[0]
    for i, xi in enumerate(x):
        zi = min(max(zi, xi - w), xi + w)
        z[i] = zi
    return z


def test_hysteresis_inverse_carries_the_desired_torque(robot):
    """Along a torque path with reversals (all three regions of the HFUS-20), the torsion
    the inverse returns, put through the forward element (its own play operator here), gives
    T(x) + k (x - z) = the desired torque to round-off, and the slider it reports is the
    forward one."""
    d = drives(robot)[1]
    k, F = 4000.0, 0.6
    t = np.linspace(0, 3, 3001)
    target = 40 * np.sin(2 * np.pi * t) + 15 * np.sin(7 * t) + 2 * np.sin(40 * t)
    x, z = ffm.torsion_with_hysteresis(target, d.curve, k, F)
    z_fwd = _play(x, F / k)
    np.testing.assert_allclose(z, z_fwd, rtol=0, atol=1e-15)
    got = _curve_torque(x, (1.6e4, 2.5e4, 2.9e4), 7.0, 25.0) + k * (x - z_fwd)
    np.testing.assert_allclose(got, target, rtol=0, atol=1e-9)
    assert np.abs(k * (x - z)).max() == pytest.approx(F, rel=1e-9)   # it does slide


def test_damping_compensated_torsion_carries_the_desired_torque(robot):
    """T(s) + c ds/dt = tau along a smooth path inside the K1 region (no corner: s is smooth;
    ds/dt by an independent central difference), to the difference's accuracy."""
    dr = drives(robot)
    t = np.arange(4000) * 1e-3
    amp = [6.0, 6.0, 6.0, 1.5, 1.5, 1.5]                         # < T1 = 7 / 2 Nm
    tau = np.column_stack([amp[i] * np.sin(3 * t + i) for i in range(6)])
    c = np.full(6, 3.8)
    s, z = ffm.gear_torsion(tau, 1e-3, dr, ffm.Compensation(c))
    assert z is None
    ds = np.gradient(s, 1e-3, axis=0)
    T = np.column_stack([dr[i].curve.torque(s[:, i]) for i in range(6)])
    inner = slice(10, -10)
    np.testing.assert_allclose((T + c * ds)[inner], tau[inner], rtol=0, atol=1e-5)
    # and without the compensation the damping torque is what is missing
    s0 = np.column_stack([dr[i].curve.torsion(tau[:, i]) for i in range(6)])
    assert np.abs(s - s0).max() > 1e-7


def test_wave_generator_reference_puts_the_gear_output_on_the_reference():
    """With e(q_w) = a sin 2 q_w + b sin(q_w / N): q_w / N + e(q_w) = r to round-off, and
    dq_w, ddq_w are q_w's time derivatives (independent central differences)."""
    N = 100.0
    a, b = 8.7e-5, 2.9e-5

    def e(q, nu=0):
        return [a * np.sin(2 * q) + b * np.sin(q / N),
                2 * a * np.cos(2 * q) + b / N * np.cos(q / N),
                -4 * a * np.sin(2 * q) - b / N**2 * np.sin(q / N)][nu]

    t = np.arange(3000) * 1e-3
    r = np.column_stack([0.3 * np.sin(2 * t + i) + 0.1 * i for i in range(6)])
    dr = np.column_stack([0.6 * np.cos(2 * t + i) for i in range(6)])
    ddr = np.column_stack([-1.2 * np.sin(2 * t + i) for i in range(6)])
    q_w, dq_w, ddq_w, e1 = ffm.wave_generator_reference(r, dr, ddr, np.full(6, N), [e] * 6)
    np.testing.assert_allclose(q_w / N + e(q_w), r, rtol=0, atol=1e-13)
    np.testing.assert_allclose(e1, e(q_w, 1), rtol=1e-14)
    inner = slice(5, -5)
    np.testing.assert_allclose(np.gradient(q_w, 1e-3, axis=0)[inner], dq_w[inner],
                               rtol=0, atol=2e-3 * np.abs(dq_w).max())
    np.testing.assert_allclose(np.gradient(dq_w, 1e-3, axis=0)[inner], ddq_w[inner],
                               rtol=0, atol=2e-2 * np.abs(ddq_w).max())
