"""Harmonic Drive physics: the stiffness curve (seed section 2.1), and one drive of the arm
on a test rig (ur5_hd.model.build_drive_rig) against closed forms: two-mass resonance,
static torsion under a constant output torque, Coulomb breakaway (seed section 2.2).

Reference numbers are typed here from shared/reference/harmonic_drive_hfus.md and the seed.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ur5_hd.arm import Arm
from ur5_hd.harmonic_drive import StiffnessCurve, drives
from ur5_hd.model import build_drive_rig

# Datasheet (Harmonic Drive AG doc. 1019645, Table 22.1, Tables 13.1/11.1), ratio N = 100.
N = 100.0
DATASHEET = {
    #          T1    T2    K1       K2       K3       Jin        phi1       phi2 (md file)
    "HFUS-20": (7.0, 25.0, 1.6e4, 2.5e4, 2.9e4, 0.404e-4, 4.375e-4, 1.1575e-3),
    "HFUS-14": (2.0, 6.9, 0.47e4, 0.61e4, 0.71e4, 0.091e-4, 4.2553e-4, 1.2288e-3),
}
GEAR_OF_JOINT = ["HFUS-20"] * 3 + ["HFUS-14"] * 3  # seed section 2
# Seed section 2.2: wave generator B_mw+ / B_mw- [Nm], flexspline B_f+ / B_f- [Nm].
B_MW_PLUS, B_MW_MINUS, B_F_PLUS, B_F_MINUS = 0.008, -0.007, 0.4, -0.4


def typed_torque(s, T1, T2, K1, K2, K3):
    """The seed's curve written out: T = K1 s | K2 s - b2 | K3 s - b3, odd."""
    phi1 = T1 / K1
    phi2 = T1 / K1 + (T2 - T1) / K2
    b2 = K2 * phi1 - T1
    b3 = K3 * phi2 - T2
    a = abs(s)
    t = K1 * a if a <= phi1 else (K2 * a - b2 if a <= phi2 else K3 * a - b3)
    return np.sign(s) * t


def datasheet_torsion(T, T1, T2, K1, K2, K3):
    """Datasheet Eq. 35.x: phi(T), odd."""
    a = abs(T)
    phi1 = T1 / K1
    phi2 = phi1 + (T2 - T1) / K2
    phi = a / K1 if a <= T1 else (phi1 + (a - T1) / K2 if a <= T2 else phi2 + (a - T2) / K3)
    return np.sign(T) * phi


@pytest.fixture(params=sorted(DATASHEET), scope="module")
def gear(request, robot):
    name = request.param
    return name, StiffnessCurve.of(robot.gears[name]), DATASHEET[name]


def test_config_gears_are_the_datasheet(robot):
    for name, (T1, T2, K1, K2, K3, Jin, _, _) in DATASHEET.items():
        g = robot.gears[name]
        assert (g.T1, g.T2, g.K1, g.K2, g.K3, g.ratio) == (T1, T2, K1, K2, K3, N)
        assert g.input_inertia == pytest.approx(Jin, rel=1e-12)
    assert list(robot.joint_gears) == GEAR_OF_JOINT


def test_break_points_match_the_reference_table(gear):
    _, curve, (T1, T2, K1, K2, K3, _, phi1_doc, phi2_doc) = gear
    # the md file prints 5 significant digits
    assert curve.phi1 == pytest.approx(phi1_doc, rel=2e-5)
    assert curve.phi2 == pytest.approx(phi2_doc, rel=2e-5)
    assert curve.torque(curve.phi1) == pytest.approx(T1, rel=1e-12)
    assert curve.torque(curve.phi2) == pytest.approx(T2, rel=1e-12)


def test_value_and_slope_in_each_region(gear):
    _, curve, (T1, T2, K1, K2, K3, _, _, _) = gear
    phi1, phi2 = T1 / K1, T1 / K1 + (T2 - T1) / K2
    b2, b3 = K2 * phi1 - T1, K3 * phi2 - T2
    assert curve.b2 == pytest.approx(b2, rel=1e-12)
    assert curve.b3 == pytest.approx(b3, rel=1e-12)
    h = 1e-9
    for lo, hi, K, b in ((0.0, phi1, K1, 0.0), (phi1, phi2, K2, b2), (phi2, 3 * phi2, K3, b3)):
        for s in np.linspace(lo, hi, 7)[1:-1]:
            for sign in (1.0, -1.0):
                x = sign * s
                assert curve.torque(x) == pytest.approx(sign * (K * s - b), rel=1e-12, abs=1e-12)
                fd = (curve.torque(x + h) - curve.torque(x - h)) / (2 * h)
                assert fd == pytest.approx(K, rel=1e-5)
                assert curve.slope(x) == K


def test_continuity_and_odd_symmetry(gear):
    _, curve, (T1, T2, K1, K2, K3, _, _, _) = gear
    for phi in (curve.phi1, curve.phi2):
        for eps in (1e-12, 1e-15):
            jump = curve.torque(phi * (1 + eps)) - curve.torque(phi * (1 - eps))
            assert abs(jump) <= 2 * K3 * phi * eps * 1.01 + 1e-12
    s = np.linspace(-4 * curve.phi2, 4 * curve.phi2, 2001)
    assert np.array_equal(curve.torque(-s), -curve.torque(s))
    assert curve.torque(0.0) == 0.0
    typed = np.array([typed_torque(x, T1, T2, K1, K2, K3) for x in s])
    np.testing.assert_allclose(curve.torque(s), typed, rtol=1e-12, atol=1e-12)


def test_torsion_inverts_torque_and_matches_datasheet(gear):
    _, curve, (T1, T2, K1, K2, K3, _, _, _) = gear
    s = np.linspace(-4 * curve.phi2, 4 * curve.phi2, 1001)
    np.testing.assert_allclose(curve.torsion(curve.torque(s)), s, rtol=1e-12, atol=1e-15)
    T = np.linspace(-3 * T2, 3 * T2, 1001)
    phi = np.array([datasheet_torsion(t, T1, T2, K1, K2, K3) for t in T])
    np.testing.assert_allclose(curve.torsion(T), phi, rtol=1e-12, atol=1e-15)


def test_energy_derivative_is_the_torque(gear):
    _, curve, _ = gear
    assert curve.energy(0.0) == 0.0
    h = 1e-10
    for s in np.linspace(-3 * curve.phi2, 3 * curve.phi2, 41):
        fd = (curve.energy(s + h) - curve.energy(s - h)) / (2 * h)
        assert fd == pytest.approx(curve.torque(s), rel=1e-5, abs=1e-6)
        assert curve.energy(-s) == pytest.approx(curve.energy(s), rel=1e-14)
    # closed form in region 1
    s = 0.5 * curve.phi1
    assert curve.energy(s) == pytest.approx(0.5 * curve.K1 * s**2, rel=1e-14)


def test_reflection_through_the_gear(robot):
    for i, dr in enumerate(drives(robot)):
        Jin = DATASHEET[GEAR_OF_JOINT[i]][5]
        assert dr.reflected_inertia == pytest.approx(N**2 * Jin, rel=1e-12)
        assert dr.output_coulomb_plus == pytest.approx(N * B_MW_PLUS + B_F_PLUS, rel=1e-12)
        assert dr.output_coulomb_minus == pytest.approx(N * B_MW_MINUS + B_F_MINUS, rel=1e-12)
        # sliding friction is the seed's model: -(B v + C+-) for v >< 0
        assert dr.friction_torque(0.1) == pytest.approx(
            -(N**2 * 6.4e-4 * 0.1 + N * B_MW_PLUS + B_F_PLUS), rel=1e-12)
        assert dr.friction_torque(-0.1) == pytest.approx(
            -(N**2 * 6.4e-4 * -0.1 + N * B_MW_MINUS + B_F_MINUS), rel=1e-12)


def test_frequency_helpers_on_sinusoids(measure):
    dt = 5e-5
    t = np.arange(20000) * dt
    x = np.sin(2 * np.pi * 123.4 * t + 0.3)
    assert measure.zero_crossing(x, dt) == pytest.approx(123.4, rel=1e-6)
    y = x + 0.3 * np.sin(2 * np.pi * 40.0 * t)
    f, spec = measure.spectrum(y, dt)
    assert measure.peak_near(f, spec, 120.0, rel=0.1) == pytest.approx(123.4, rel=1e-4)
    assert measure.peak_near(f, spec, 41.0, rel=0.1) == pytest.approx(40.0, rel=1e-4)


# ---- the drive rig -------------------------------------------------------------------------

# J = 1e-4 kg m^2 on an HFUS-14 is the wrist-3 case (link 6's own axial inertia, ~1.09 kHz)
@pytest.mark.parametrize("joint, J", [(0, 0.05), (0, 1e-3), (3, 0.05), (3, 1e-3), (5, 1e-4)])
def test_two_mass_free_oscillation(robot, variant, measure, joint, J):
    """Free oscillation of one drive with load inertia J (friction off, K1 region) at
    sqrt(K1 (1/J + 1/(N^2 Jin))) / 2 pi."""
    T1, T2, K1, K2, K3, Jin, _, _ = DATASHEET[GEAR_OF_JOINT[joint]]
    r = variant(robot, viscous=False, coulomb=False, gravity=False, fidelity="seed")
    arm = Arm(build_drive_rig(r, joint, J), r)
    f_expected = np.sqrt(K1 * (1 / J + 1 / (N**2 * Jin))) / (2 * np.pi)
    dt = arm.model.opt.timestep
    nstep = int(30 / f_expected / dt)  # 30 periods
    arm.set_state([0.3], torsion=[0.5 * T1 / K1])
    s = np.empty(nstep)
    for k in range(nstep):
        arm.step(1)
        s[k] = arm.torsion[0]
    assert np.abs(s).max() <= T1 / K1  # stayed in the K1 region
    f = measure.zero_crossing(s, dt)
    assert f == pytest.approx(f_expected, rel=5e-3)
    # and exactly the symplectic-Euler frequency (2/h) asin(w h / 2) of the discrete map
    w = 2 * np.pi * f_expected
    assert f == pytest.approx(2 / dt * np.arcsin(w * dt / 2) / (2 * np.pi), rel=2e-4)


@pytest.mark.parametrize("joint", [1, 4])
def test_static_torsion_follows_the_datasheet_curve(robot, variant, joint):
    """Constant output torque T on the load, N tau_w = T on the rotor: the settled torsion
    is phi(T) of the datasheet in all three regions (both signs)."""
    T1, T2, K1, K2, K3, Jin, _, _ = DATASHEET[GEAR_OF_JOINT[joint]]
    J = 0.05
    J_eff = J * N**2 * Jin / (J + N**2 * Jin)
    # friction off: no net external torque, so the rigid mode stays at rest exactly and only
    # the rig's torsion damper (critical in K1) dissipates the elastic transient (seed: the
    # lossless curve; the hysteresis loop is tested in test_flexspline_effects.py)
    r = variant(robot, viscous=False, coulomb=False, gravity=False, fidelity="seed")
    arm = Arm(build_drive_rig(r, joint, J, spring_damping=2 * np.sqrt(K1 * J_eff)), r)
    load = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_BODY, "load")
    for T in (0.5 * T1, 0.5 * (T1 + T2), 1.6 * T2):
        for sign in (1.0, -1.0):
            arm.set_state([0.0])
            arm.set_motor_torque([sign * T / N])
            arm.data.xfrc_applied[load, 5] = -sign * T  # about +z, the link angle's axis
            arm.step(int(0.15 / arm.model.opt.timestep))
            phi = datasheet_torsion(sign * T, T1, T2, K1, K2, K3)
            assert arm.torsion[0] == pytest.approx(phi, rel=1e-9, abs=1e-13), (T, sign)
            assert abs(arm.dq[0]) < 1e-9 and abs(arm.dq_w[0]) < 1e-7
            assert arm.spring_torque[0] == pytest.approx(sign * T, rel=1e-9)
    arm.data.xfrc_applied[:] = 0


# ---- Coulomb friction ------------------------------------------------------------------------

def _rig_run(arm: Arm, tau_w: float, seconds: float, record: bool = False):
    arm.set_state([0.0])
    arm.set_motor_torque([tau_w])
    n = int(round(seconds / arm.model.opt.timestep))
    if not record:
        arm.step(n)
        return arm.q_w[0]
    qw, dqw = np.empty(n), np.empty(n)
    for k in range(n):
        arm.step(1)
        qw[k], dqw[k] = arm.q_w[0], arm.dq_w[0]
    return qw, dqw


def _breakaway(arm: Arm, sign: float, threshold: float = 1e-9) -> float:
    """Smallest |tau_w| [Nm, motor side] that moves the rotor by more than ``threshold``
    [rad, motor side] within 50 ms, by bisection on the simulated rig."""
    lo, hi = 0.0, 0.05
    assert abs(_rig_run(arm, sign * hi, 0.05)) > threshold
    for _ in range(26):
        mid = 0.5 * (lo + hi)
        if abs(_rig_run(arm, sign * mid, 0.05)) > threshold:
            hi = mid
        else:
            lo = mid
    return sign * 0.5 * (lo + hi)


@pytest.fixture(scope="module", params=[0, 5])
def coulomb_rig(request, robot, variant):
    joint = request.param
    r = variant(robot, viscous=False, gravity=False)
    return joint, Arm(build_drive_rig(r, joint, 0.2), r)


def test_breakaway_torques_are_the_asymmetric_coulomb_levels(coulomb_rig):
    _, arm = coulomb_rig
    plus = _breakaway(arm, +1.0)
    minus = _breakaway(arm, -1.0)
    # motor side: (N B_mw+ + B_f+)/N = 0.012 Nm, (N B_mw- + B_f-)/N = -0.011 Nm
    assert plus == pytest.approx((N * B_MW_PLUS + B_F_PLUS) / N, rel=1e-5)
    assert minus == pytest.approx((N * B_MW_MINUS + B_F_MINUS) / N, rel=1e-5)
    assert plus + minus == pytest.approx(0.001, rel=0.05)  # the asymmetry


@pytest.mark.parametrize("fraction", [0.0, 0.5, 0.97, -0.5, -0.97])
def test_below_breakaway_the_rotor_stays_at_rest(coulomb_rig, fraction):
    """No drift and no chattering at standstill: over 0.5 s the rotor moves less than
    1e-12 rad (motor side; MuJoCo's frictionloss constraint plus a noslip pass holds it to
    round-off) and its speed stays below 1e-12 rad/s, while 3 % above breakaway it slides
    (test below)."""
    _, arm = coulomb_rig
    level = 0.012 if fraction >= 0 else 0.011
    qw, dqw = _rig_run(arm, fraction * level, 0.5, record=True)
    assert np.abs(qw).max() < 1e-12
    assert np.abs(dqw).max() < 1e-12
    qw_slide = _rig_run(arm, np.sign(fraction or 1.0) * 1.03 * level, 0.05)
    assert abs(qw_slide) > 1e-4


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_above_breakaway_the_rotor_accelerates_as_newton_says(coulomb_rig, sign):
    """At 1.5x breakaway (viscous off) the mean output acceleration over 0.2 s is
    (N tau_w - C)/(N^2 Jin + J)."""
    joint, arm = coulomb_rig
    Jin = DATASHEET[GEAR_OF_JOINT[joint]][5]
    C = N * B_MW_PLUS + B_F_PLUS if sign > 0 else N * B_MW_MINUS + B_F_MINUS
    tau = 1.5 * C / N
    qw, _ = _rig_run(arm, tau, 0.2, record=True)
    dt = arm.model.opt.timestep
    t = (np.arange(qw.size) + 1) * dt
    acc_out = 2 * np.polyfit(t, qw / N, 2)[0]
    assert acc_out == pytest.approx((N * tau - C) / (N**2 * Jin + 0.2), rel=0.02)


@pytest.mark.parametrize("n", [1, 2, 3, 5, 64, 1000, 4097])
def test_clamp_scan_is_the_sample_by_sample_play_operator(n):
    """The slider's play operator evaluated at once equals the recursion z_i = min(max(z_{i-1},
    x_i - w), x_i + w) written out sample by sample, exactly (min and max round nothing), for
    random walks wider and narrower than the play band and any initial slider angle."""
    from ur5_hd.harmonic_drive import clamp_scan

    rng = np.random.default_rng(n)
    for scale, w in ((1e-3, 2e-3), (1e-3, 1e-5), (0.0, 1e-3)):
        x = np.cumsum(rng.standard_normal(n)) * scale
        for z0 in (float(x[0]), 0.5, -0.5):
            z, zi = np.empty(n), z0
            for i in range(n):
                zi = min(max(zi, x[i] - w), x[i] + w)
                z[i] = zi
            np.testing.assert_array_equal(clamp_scan(z0, x - w, x + w), z)
