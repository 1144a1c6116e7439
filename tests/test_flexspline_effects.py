"""The flexspline beyond the seed (``robot.fidelity: full``): viscous damping, the Maxwell-slip
hysteresis with the datasheet's hysteresis loss and lost motion, the transmission error, and
their energy bookkeeping, each measured on the simulated gear (ur5_hd.model.build_drive_rig
or the arm) against closed forms and the datasheet.

Datasheet bounds (Harmonic Drive AG doc. 1019645, Table 21; shared/reference/
harmonic_drive_hfus.md) are typed here: hysteresis loss < 1 arcmin, lost motion < 1 arcmin at
+-4 % TN, transmission accuracy < 1 arcmin (HFUS-20) / < 1.5 arcmin (HFUS-14); TN = 40 /
7.8 Nm; K1 = 1.6e4 / 0.47e4 Nm/rad, N = 100, Jin = 0.404e-4 / 0.091e-4 kg m^2.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ur5_hd.arm import Arm, make_arm
from ur5_hd.model import build_drive_rig, build_model

ARCMIN = np.pi / (180 * 60)  # [rad]
N = 100.0
# joint (0-based) -> (TN [Nm], K1 [Nm/rad], Jin [kg m^2], transmission accuracy [rad])
GEAR = {1: (40.0, 1.6e4, 0.404e-4, 1.0 * ARCMIN), 4: (7.8, 0.47e4, 0.091e-4, 1.5 * ARCMIN)}


def _rig(robot, variant, joint, J, **effects):
    r = variant(robot, viscous=False, coulomb=False, gravity=False, fidelity="full", **effects)
    return Arm(build_drive_rig(r, joint, J), r)


# ---- damping --------------------------------------------------------------------------------

@pytest.mark.parametrize("joint, J", [(1, 2.257), (4, 0.01569)])
def test_damping_from_the_logarithmic_decrement(robot, variant, joint, J):
    """Free vibration of one drive (friction, hysteresis and transmission error off) carrying
    the link-side inertia of its joint at home: the damping ratio from the logarithmic
    decrement of the torsion's peaks is c / (2 sqrt(K1 J_eff)) of the configured c within
    5 %, J_eff = J N^2 Jin / (J + N^2 Jin) (the two-mass mode's reduced inertia)."""
    TN, K1, Jin, _ = GEAR[joint]
    arm = _rig(robot, variant, joint, J, hysteresis=False, transmission_error=False)
    c = robot.gear(joint).flexspline_damping
    Jr = N**2 * Jin
    zeta = c / (2 * np.sqrt(K1 * J * Jr / (J + Jr)))
    assert 0.005 < zeta < 0.05  # the configured ratio is in the physical range
    arm.set_state([0.0], torsion=[1e-4])
    dt = arm.model.opt.timestep
    f = np.sqrt(K1 * (1 / J + 1 / Jr)) / (2 * np.pi)
    n = int(10 / (zeta * 2 * np.pi * f) / dt)  # ~10 time constants... capped below
    n = min(n, int(40 / f / dt))
    s = np.empty(n)
    for k in range(n):
        arm.step(1)
        s[k] = arm.torsion[0]
    peaks = np.nonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:]) & (s[1:-1] > 0))[0] + 1
    # parabolic peak heights
    a, b, cc = s[peaks - 1], s[peaks], s[peaks + 1]
    height = b - 0.125 * (a - cc) ** 2 / (a - 2 * b + cc)
    m = len(peaks) - 1
    assert m >= 10
    delta = np.log(height[0] / height[-1]) / m
    zeta_measured = delta / np.sqrt(4 * np.pi**2 + delta**2)
    assert zeta_measured == pytest.approx(zeta, rel=0.05)


# ---- hysteresis -----------------------------------------------------------------------------

def _off_breaks(arm: Arm, T: np.ndarray, margin: float) -> np.ndarray:
    """Where the applied torque ``T`` [Nm] is more than ``margin`` [Nm] from every torque at
    which a branch of the loop crosses a break of the curve (+-T1 +-F, +-T2 +-F, F the
    slip torque): there the stiffness steps and the rig's two-mass mode rings, a dynamic
    effect of the rig's inertia, not of the gear model."""
    c, F = arm.curves[0], arm.hysteresis_elements[0].slip_torque
    breaks = np.array([sg * Tb + sf * F for Tb in (c.T1, c.T2) for sg in (-1, 1) for sf in (-1, 1)])
    return (np.abs(np.asarray(T)[..., None] - breaks) > margin).all(axis=-1)


def _loop(arm: Arm, period: float, cycles: float = 1.25):
    """Datasheet loop on the rig: output torque T(t) = TN sin(2 pi t / period) on the load
    with the same torque on the rotor (N tau_w = T: no net torque, the drive stays put and
    only the flexspline is loaded), held per 1 ms at its mid-period value. Returns (T [Nm],
    x [rad], z [rad], slider speed [rad/s], torsion rate [rad/s]) at the end of each 1 ms
    period, T being the sine's value there: the drive (95 Hz and up) responds to the
    staircase's low-frequency part, the sine, not to the held value."""
    j = int(arm.joints[0])
    TN = arm.robot.gear(j).rated_torque
    load = mujoco.mj_name2id(arm.model, mujoco.mjtObj.mjOBJ_BODY, "load")
    sub = 20
    dt = arm.model.opt.timestep * sub
    n = int(round(period * cycles / dt))
    arm.set_state([0.0])
    out = np.empty((n, 5))
    d = arm.data
    for k in range(n):
        Tk = TN * np.sin(2 * np.pi * (k + 0.5) * dt / period)  # mid-period value
        arm.set_motor_torque([Tk / N])
        d.xfrc_applied[load, 5] = -Tk
        arm.step(sub)
        out[k] = (TN * np.sin(2 * np.pi * (k + 1) * dt / period), arm.true_torsion[0], arm.slip_angle[0], d.qvel[arm.slip_dof[0]],
                  d.qvel[arm.spring_dof[0]])
    return out.T


def _at(T, x, level, sl, half_width):
    """Torsion [rad] of the branch T[sl], x[sl] at torque ``level`` [Nm]: the least-squares
    line x(T) over |T - level| <= ``half_width`` [Nm] evaluated at ``level`` (it averages the
    small ringing of the rig's two-mass mode; the branches are straight there). Also returns
    the line's slope dT/dx [Nm/rad]."""
    Ts, xs = T[sl], x[sl]
    sel = np.abs(Ts - level) <= half_width
    assert sel.sum() >= 10
    b, a = np.polyfit(Ts[sel], xs[sel], 1)
    return a + b * level, 1 / b


@pytest.mark.parametrize("joint", [1, 4])
def test_datasheet_loop_gives_hysteresis_loss_and_lost_motion(robot, variant, joint):
    """0 -> +TN -> -TN -> +TN in 12.5 s (damping on, as the real gear is measured):

    * hysteresis loss (the loop's width at zero torque) inside the datasheet's 1 arcmin and
      the closed form 2 (F + v) / K1 within 1 % (F the slider's slip torque; v the two
      viscous torques at this rate, (c + k tau) dx/dt with dx/dt = 2 pi TN / (period K1) at
      zero torque: 0.8 % of F here);
    * lost motion (the unloading branch from +TN at +4 % TN minus the one from -TN at -4 %
      TN) inside 1 arcmin and 2 (0.04 TN + F + v) / K1 within 1 % (K1 region);
    * the branches' slope there is K1 within 1 %."""
    TN, K1, _, _ = GEAR[joint]
    arm = _rig(robot, variant, joint, 0.05, transmission_error=False)
    el = arm.hysteresis_elements[0]
    period = 10.0
    v = ((robot.gear(joint).flexspline_damping + el.stiffness * robot.physics.hysteresis_slip_timeconst)
         * 2 * np.pi * TN / (period * K1))
    F = el.slip_torque + v
    T, x, *_ = _loop(arm, period)
    q = T.size // 5  # samples per quarter period (1.25 periods)
    down, up = slice(q, 3 * q), slice(3 * q, 5 * q)  # unloading from +TN / from -TN
    w = 0.1 * TN  # the K1 line of each branch, the slider sliding (|T| + F < T1)
    (x_down, k_down), (x_up, k_up) = _at(T, x, 0.0, down, w), _at(T, x, 0.0, up, w)
    loss = x_down - x_up
    lost = _at(T, x, 0.04 * TN, down, w)[0] - _at(T, x, -0.04 * TN, up, w)[0]
    assert 0 < loss < 1 * ARCMIN and 0 < lost < 1 * ARCMIN
    assert loss == pytest.approx(2 * F / K1, rel=0.01)
    assert lost == pytest.approx(2 * (0.04 * TN + F) / K1, rel=0.01)
    assert k_down == pytest.approx(K1, rel=0.01) and k_up == pytest.approx(K1, rel=0.01)
    # the rate-independent model of ur5_hd.harmonic_drive (curve + play operator) along the
    # simulated torsion path gives the applied torque back, up to the viscous torques: on
    # the second half (from -TN back to +TN), averaged over one period of the rig's two-mass
    # mode (61 Hz with zeta 0.7 % on the HFUS-14: the sine's start and the curve's break
    # points ring it by ~1e-6 rad)
    _, _, Jin, _ = GEAR[joint]
    f_rig = np.sqrt(K1 * (1 / 0.05 + 1 / (N**2 * Jin))) / (2 * np.pi)
    w_rig = int(round(1 / (f_rig * 1e-3)))
    gap = np.convolve(arm.drives[0].quasi_static_loop(x, z0=0.0) - T, np.ones(w_rig) / w_rig,
                      mode="valid")
    half = slice(T.size // 2, gap.size)
    # away from the curve's breaks (where the rig rings) within the viscous torques, and on
    # the median far inside them
    away = _off_breaks(arm, T[half], 0.05 * TN)
    assert away.mean() > 0.5
    assert np.abs(gap[half][away]).max() < 3 * v, (np.abs(gap[half][away]).max(), v)
    assert np.median(np.abs(gap[half])) < 0.5 * v
    # the loading branch reaches the datasheet curve shifted by the slip torque: at +TN the
    # torsion is phi(TN - F) (all three regions crossed)
    assert x[q - 1] == pytest.approx(arm.curves[0].torsion(TN - F), rel=2e-3)


def test_loops_close_and_do_not_depend_on_the_rate(robot, variant):
    """The second cycle retraces the first (closed loop, no drift of the state), and a loop
    10 x slower is the same loop: at every torque level of both unloading branches (away
    from the curve's breaks, where the faster loop rings the rig's two-mass mode) the
    torsions differ by less than the model's two viscous terms and the rig's load inertia
    allow at the faster rate, ((c + k tau) |dx/dt|max + J |d2x/dt2|max) / K1 (flexspline
    damping c, the slider's k tau, load J; +10 % for the rig's two-mass ringing on top of
    the 1 ms samples' largest rate), which is 3 % of the loop's width."""
    joint = 4
    TN, K1, _, _ = GEAR[joint]
    arm = _rig(robot, variant, joint, 0.05, transmission_error=False)
    el = arm.hysteresis_elements[0]
    tau = robot.physics.hysteresis_slip_timeconst
    c = robot.gear(joint).flexspline_damping
    T1, x1, z1, _, ds1 = _loop(arm, 1.0, cycles=2.25)
    per = T1.size * 4 // 9  # samples per period
    q = per // 4
    # closed: one period later the same torsion and slider state (after the first cycle's
    # start transient has decayed)
    late = slice(per + q, T1.size - per)
    shifted = slice(2 * per + q, T1.size)
    np.testing.assert_allclose(x1[shifted], x1[late], rtol=0, atol=1e-3 * el.play_width)
    np.testing.assert_allclose(z1[shifted], z1[late], rtol=0, atol=1e-3 * el.play_width)
    T10, x10, *_ = _loop(arm, 10.0)
    # the rig's load (0.05 kg m^2) takes J d2x/dt2 of the applied torque too: at most
    # J TN (2 pi / period)^2 / K1 on the faster loop
    inertial = 0.05 * TN * (2 * np.pi / 1.0) ** 2 / K1
    tol = 1.1 * ((c + el.stiffness * tau) * np.abs(ds1).max() + inertial) / K1
    assert tol < 0.03 * 2 * el.slip_torque / K1
    levels = np.linspace(-0.8, 0.8, 17) * TN
    levels = levels[_off_breaks(arm, levels, 0.1 * TN)]
    assert levels.size >= 10
    for lo, hi in ((q, 3 * q), (3 * q, 5 * q)):
        for lv in levels:
            a = _at(T1, x1, lv, slice(lo, hi), 0.05 * TN)[0]
            b = _at(T10, x10, lv, slice(10 * lo, 10 * hi), 0.05 * TN)[0]
            assert abs(a - b) < tol, (lv, a, b, tol)


def test_energy_lost_per_cycle_is_the_loop_area(robot, variant):
    """Over one closed cycle (from +TN back to +TN) the area of the torque-torsion loop
    (the work the test rig puts in) equals the energy the model dissipates: the slider's
    Coulomb work F |dz| plus its viscous k tau dz^2 (damping off), integrated from the
    simulated slider motion, within 1 %; and the slider's part is the closed form
    F 2 (x_max - x_min - 2 F / k) of a play operator."""
    joint = 1
    arm = _rig(robot, variant, joint, 0.05, transmission_error=False, damping=False)
    el = arm.hysteresis_elements[0]
    tau = robot.physics.hysteresis_slip_timeconst
    T, x, z, dz, _ = _loop(arm, 4.0)
    q = T.size // 5
    cyc = slice(q - 1, 5 * q)
    Tc, xc = T[cyc], x[cyc]
    area = -np.sum(0.5 * (Tc[1:] + Tc[:-1]) * np.diff(xc))  # closed cycle, clockwise
    area = abs(area)
    dt = 20 * arm.model.opt.timestep
    coulomb = el.slip_torque * np.abs(np.diff(z[cyc])).sum()
    viscous = el.stiffness * tau * np.sum(dz[cyc][1:] ** 2) * dt
    assert area == pytest.approx(coulomb + viscous, rel=0.01)
    closed = el.slip_torque * 2 * (xc.max() - xc.min() - 2 * el.play_width)
    assert coulomb == pytest.approx(closed, rel=0.01)


def test_hysteresis_state_is_in_the_linearisation(robot, variant):
    """mjd_transitionFD sees the slider: perturbing the slider angle z changes the link's
    next velocity by the element stiffness k (stuck slider: dqvel_s / dz = h k / M)."""
    arm = make_arm(variant(robot, gravity=False, coulomb=False, transmission_error=False))
    arm.set_state(robot.home)
    m, d = arm.model, arm.data
    nx = 2 * m.nv + m.na
    A = np.zeros((nx, nx))
    mujoco.mjd_transitionFD(m, d, 1e-7, True, A, None, None, None)
    col = A[:, arm.slip_qpos[5]]  # slider of joint 6 -> everything
    assert np.abs(col[m.nv + arm.spring_dof[5]]) > 0


# ---- transmission error ---------------------------------------------------------------------

@pytest.mark.parametrize("joint", [1, 4])
def test_transmission_error_on_a_slow_unloaded_turn(robot, variant, joint):
    """The wave generator driven at constant speed through one output turn (20 s), load
    free: the output angle minus q_w/N is e(q_w) up to a constant (the hysteresis slider's
    offset while turning one way): its peak-to-peak is within the datasheet's transmission
    accuracy and equals the configured shape's within 2 %; its spectrum peaks at twice the
    wave-generator frequency."""
    TN, K1, _, bound = GEAR[joint]
    arm = _rig(robot, variant, joint, 0.01)
    te = arm.transmission_errors[0]
    m, d = arm.model, arm.data
    turn = 20.0
    w = 2 * np.pi / turn  # output-side speed [rad/s]
    dt = m.opt.timestep
    n_pre = int(0.05 * turn / dt)
    n = int(turn / dt)
    th0 = -np.pi  # the turn stays inside the joint's +-360 deg range
    arm.set_state([th0], dq_w=[N * w])
    iq, iv = arm.motor_qpos[0], arm.motor_dof[0]
    err = np.empty(n)
    qw = np.empty(n)
    for k in range(-n_pre, n):
        d.qpos[iq] = th0 + w * (k + n_pre) * dt  # prescribed rotor: ideal speed-controlled input
        d.qvel[iv] = w
        arm.step(1)
        if k >= 0:
            err[k] = arm.q[0] - d.qpos[iq]
            qw[k] = N * d.qpos[iq]
    pp = err.max() - err.min()
    assert pp < bound
    assert pp == pytest.approx(te.peak_to_peak(), rel=0.02)
    spec = np.abs(np.fft.rfft(err - err.mean()))
    freq = np.fft.rfftfreq(n, dt)
    f_wg = N * w / (2 * np.pi)
    assert freq[np.argmax(spec)] == pytest.approx(2 * f_wg, rel=0.01)


def test_passive_forces_are_the_gradient_of_the_elastic_energy(robot, variant):
    """With the transmission error the callback's forces on theta and s are minus the
    gradient of the arm's elastic energy E(s + e) + k (s + e - z)^2 / 2 (central finite
    differences of Arm.spring_energy, zero velocities, gravity and friction off); on the
    slider z it is minus the gradient plus the slider's Coulomb torque -F sat(h / F)."""
    r = variant(robot, gravity=False, coulomb=False, viscous=False)
    arm = make_arm(r)
    rng = np.random.default_rng(3)
    phi2 = np.array([c.phi2 for c in arm.curves])
    m, d = arm.model, arm.data
    for _ in range(3):
        q = r.home + rng.uniform(-1, 1, 6)
        s = rng.uniform(-1.5, 1.5, 6) * phi2
        arm.set_state(q, torsion=s)
        d.qpos[arm.slip_qpos] += rng.uniform(-3e-4, 3e-4, 6)
        mujoco.mj_forward(m, d)
        f = d.qfrc_passive.copy()
        qpos0 = d.qpos.copy()
        hyst = arm.hysteresis_torque
        F = np.array([el.slip_torque for el in arm.hysteresis_elements])
        coulomb = dict(zip(arm.slip_dof.tolist(), (-F * np.clip(hyst / F, -1, 1)).tolist()))
        assert np.abs(hyst).max() > F.min()  # some sliders are beyond their slip torque
        for dof in np.concatenate([arm.motor_dof, arm.spring_dof, arm.slip_dof]).tolist():
            h = 1e-9
            E = []
            for sign in (1, -1):
                d.qpos[:] = qpos0
                d.qpos[dof] += sign * h  # hinge dofs: qpos address = dof address here
                E.append(arm.spring_energy())
            d.qpos[:] = qpos0
            grad = (E[0] - E[1]) / (2 * h)
            expect = -grad + coulomb.get(dof, 0.0)
            assert f[dof] == pytest.approx(expect, rel=1e-5, abs=1e-6), dof


def test_energy_is_conserved_with_the_transmission_error(robot, variant):
    """Friction, damping, hysteresis and gravity off, transmission error on, torsions in all
    three regions, the arm moving (the rotors turn, so e changes): kinetic plus elastic
    energy (incl. e) has no secular drift over 2 s (window means within 0.1 %)."""
    r = variant(robot, viscous=False, coulomb=False, gravity=False, damping=False,
                hysteresis=False)
    arm = make_arm(r)
    rng = np.random.default_rng(1)
    phi2 = np.array([c.phi2 for c in arm.curves])
    arm.set_state(r.home + rng.uniform(-0.3, 0.3, 6), torsion=rng.uniform(-1.5, 1.5, 6) * phi2,
                  dq=rng.uniform(-0.5, 0.5, 6))
    m, d = arm.model, arm.data
    n = int(round(2.0 / m.opt.timestep))
    M = np.zeros((m.nv, m.nv))
    E = np.empty(n)
    v_prev, U_prev = d.qvel.copy(), arm.spring_energy()
    for k in range(n):
        mujoco.mj_step(m, d)
        mujoco.mj_fullM(m, d, M)
        E[k] = 0.5 * v_prev @ M @ v_prev + U_prev
        v_prev, U_prev = d.qvel.copy(), arm.spring_energy()
    w = int(0.1 / m.opt.timestep)
    assert abs(E[-w:].mean() - E[:w].mean()) / E[0] < 1e-3
    assert (E.max() - E.min()) / E[0] < 0.02
    assert np.abs(arm.dq_w).max() > 10  # the wave generators did turn


# ---- fidelity -------------------------------------------------------------------------------

def test_seed_fidelity_is_the_lossless_model(robot, variant):
    """fidelity seed: no slip elements, no flexspline damping, no gear plugin instance; each
    effect can be switched on its own."""
    seed = variant(robot, fidelity="seed")
    m = build_model(seed)
    assert (m.nq, m.nv, m.nu, m.ntendon, m.na) == (12, 12, 12, 12, 0)
    arm = Arm(m, seed)
    assert np.all(m.dof_damping[arm.spring_dof] == 0)
    assert m.nplugin == 0
    only_damping = variant(robot, fidelity="seed", damping=True)
    m2 = build_model(only_damping)
    assert m2.nv == 12
    np.testing.assert_array_equal(m2.dof_damping[arm.spring_dof],
                                  [robot.gear(i).flexspline_damping for i in range(6)])
    full = build_model(robot)
    assert full.nv == 18 and full.ntendon == 12
    with pytest.raises(Exception, match="hysteresis"):
        Arm(m, robot)  # a seed model with a full robot config


def test_the_plugin_serves_a_modified_copy(robot):
    """A modified copy of the model (e.g. the friction-free copy a linearisation uses) has
    the gear's forces too: at rest, -(T(x) + h) on every torsion."""
    import copy

    arm = make_arm(robot)
    arm.set_state(robot.home, torsion=np.full(6, 2e-4))
    mc = copy.deepcopy(arm.model)
    mc.dof_frictionloss[:] = 0.0
    d = mujoco.MjData(mc)
    d.qpos[:] = arm.data.qpos
    mujoco.mj_forward(mc, d)
    np.testing.assert_array_equal(d.qfrc_passive, arm.data.qfrc_passive)
    np.testing.assert_allclose(d.qfrc_passive[arm.spring_dof], -arm.spring_torque,
                               rtol=1e-9, atol=1e-12)
    assert mujoco.get_mjcb_passive() is None


def test_flexspline_torques_of_recorded_states_are_the_live_ones(robot):
    """Arm.flexspline_torques on recorded qpos rows (what results.npz's tau_spring is) equals
    Arm.spring_torque of each live state, T(s + e) + k (s + e - z)."""
    arm = make_arm(robot)
    rng = np.random.default_rng(8)
    rows, live = [], []
    for _ in range(4):
        arm.set_state(robot.home + rng.uniform(-1, 1, 6), torsion=rng.uniform(-2e-3, 2e-3, 6))
        arm.data.qpos[arm.slip_qpos] += rng.uniform(-2e-4, 2e-4, 6)
        rows.append(arm.data.qpos.copy())
        live.append(arm.spring_torque)
    np.testing.assert_allclose(arm.flexspline_torques(np.array(rows)), np.array(live),
                               rtol=1e-13, atol=1e-13)
