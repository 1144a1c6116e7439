"""The MJCF model against the seed report: DH kinematics (Table 2), link inertials
(Table 1), the harmonic drives' reflected parameters, health of the simulation, the committed
models/ur5.xml, and the natural frequencies of ur5_hd.modal against simulation.

Every reference number is typed here from the seed / datasheet, not read from the config.
"""

from __future__ import annotations


import mujoco
import numpy as np
import pytest

from ur5_hd.arm import Arm, make_arm
from ur5_hd.model import REPO_MODEL, build_drive_rig, build_model, to_xml
from ur5_hd.modal import elastic_modes, modes

# Seed Table 2: d [m], a [m], alpha [deg]
DH_D = [0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823]
DH_A = [0.0, -0.425, -0.39225, 0.0, 0.0, 0.0]
DH_ALPHA_DEG = [90.0, 0.0, 0.0, 90.0, -90.0, 0.0]
# Seed Table 1 and the inertia matrices after it
MASS = [3.7, 8.393, 2.33, 1.1219, 1.1219, 0.1879]
COM = [(0, -0.02561, 0.00193), (0.2125, 0, 0.11336), (0.15, 0, 0.0265),
       (0, -0.0018, 0.01634), (0, 0.0018, 0.01634), (0, 0, -0.001159)]
INERTIA = [np.diag([0.0067, 0.0064, 0.0067]), np.diag([0.0149, 0.3564, 0.3553]),
           np.array([[0.0025, 0, 0.0034], [0, 0.0551, 0], [0.0034, 0, 0.0546]]),
           np.diag([0.0012, 0.0012, 0.0012]), np.diag([0.0012, 0.0012, 0.0001]),
           np.diag([0.0001, 0.0001, 0.0001])]
# Seed section 2 + datasheet: N = 100, Jin [kg m^2], K1 [Nm/rad]; section 2.2 friction
N = 100.0
JIN = [0.404e-4] * 3 + [0.091e-4] * 3
K1 = [1.6e4] * 3 + [0.47e4] * 3
B_MW = 6.4e-4
C_PLUS, C_MINUS = N * 0.008 + 0.4, N * -0.007 - 0.4  # output-side Coulomb [Nm]


def dh_matrix(d, a, alpha, theta):
    """Tz(d) Rz(theta) Tx(a) Rx(alpha), the seed's H_i^{i-1}."""
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0, sa, ca, d],
                     [0, 0, 0, 1.0]])


def dh_frames(q):
    """World poses of DH frames 1..6 by a plain product of the Table 2 matrices."""
    H = np.eye(4)
    out = []
    for i in range(6):
        H = H @ dh_matrix(DH_D[i], DH_A[i], np.deg2rad(DH_ALPHA_DEG[i]), q[i])
        out.append(H.copy())
    return out


def _check_frames(m, d, q):
    frames = dh_frames(q)
    for i, H in enumerate(frames):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{i + 1}")
        assert np.abs(d.xpos[b] - H[:3, 3]).max() < 1e-12
        assert np.abs(d.xmat[b].reshape(3, 3) - H[:3, :3]).max() < 1e-12
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "flange")
    assert np.abs(d.site_xpos[site] - frames[-1][:3, 3]).max() < 1e-12
    assert np.abs(d.site_xmat[site].reshape(3, 3) - frames[-1][:3, :3]).max() < 1e-12


def test_flange_fk_flexible_model_equals_dh_product(robot):
    arm = make_arm(robot)
    rng = np.random.default_rng(2)
    for _ in range(25):
        q = rng.uniform(-np.pi, np.pi, 6)
        arm.set_state(q, torsion=rng.uniform(-2e-3, 2e-3, 6))
        _check_frames(arm.model, arm.data, q)
        pose = arm.flange_pose()
        H = dh_frames(q)[-1]
        assert np.abs(pose.position - H[:3, 3]).max() < 1e-12
        assert np.abs(pose.rotation - H[:3, :3]).max() < 1e-12
    # q = 0 is the DH zero pose; home is the keyframe
    arm.set_state(np.zeros(6))
    _check_frames(arm.model, arm.data, np.zeros(6))


def test_flange_fk_rigid_model_equals_dh_product(robot):
    m = build_model(robot, flexible=False)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(25):
        q = rng.uniform(-np.pi, np.pi, 6)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        _check_frames(m, d, q)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    np.testing.assert_allclose(d.qpos, np.deg2rad([0, -90, 90, -90, -90, 0]), atol=1e-15)


@pytest.mark.parametrize("flexible", [True, False])
def test_links_carry_table1_inertials(robot, flexible):
    m = build_model(robot, flexible=flexible)
    for i in range(6):
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"link{i + 1}")
        assert m.body_mass[b] == pytest.approx(MASS[i], rel=1e-15)
        np.testing.assert_allclose(m.body_ipos[b], COM[i], rtol=0, atol=1e-15)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, m.body_iquat[b])
        R = R.reshape(3, 3)
        I = R @ np.diag(m.body_inertia[b]) @ R.T
        np.testing.assert_allclose(I, INERTIA[i], rtol=0, atol=1e-14)
    total = m.body_mass.sum()
    assert total == pytest.approx(sum(MASS), abs=1e-9)


def test_rotors_add_inertia_but_no_mass(robot):
    m = build_model(robot)
    for i in range(6):
        rotor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"rotor{i + 1}")
        assert 0 < m.body_mass[rotor] <= 1e-9
        assert m.body_inertia[rotor].max() <= 1e-9
        motor = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"motor{i + 1}")]
        spring = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"spring{i + 1}")]
        assert m.dof_armature[motor] == pytest.approx(N**2 * JIN[i], rel=1e-12)
        assert m.dof_armature[spring] == 0
        assert m.dof_damping[motor] == pytest.approx(N**2 * B_MW, rel=1e-12)
        assert m.dof_frictionloss[motor] == pytest.approx((C_PLUS - C_MINUS) / 2, rel=1e-12)
        act = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{i + 1}")
        assert m.actuator_gear[act, 0] == N
        off = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"coulomb_offset{i + 1}")
        assert m.actuator_biasprm[off, 0] == pytest.approx(-(C_PLUS + C_MINUS) / 2, rel=1e-12)
        assert m.actuator_gainprm[off].max() == 0  # ctrl never reaches it
    assert m.body_mass.sum() == pytest.approx(sum(MASS), abs=1e-9)


def test_native_spring_force_is_the_seed_curve(robot):
    """qfrc_passive on each torsion coordinate is -T(s) of the seed's curve in all regions."""
    from test_harmonic_drive import DATASHEET, GEAR_OF_JOINT, typed_torque

    arm = make_arm(robot)
    m, d = arm.model, arm.data
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_GRAVITY
    for frac in (0.3, 0.99, 1.01, 2.0, 2.7, 5.0):
        for sign in (1, -1):
            s = np.array([sign * frac * DATASHEET[g][0] / DATASHEET[g][2] for g in GEAR_OF_JOINT])
            arm.set_state(np.zeros(6), torsion=s)  # zero velocity: no damping force
            T = [typed_torque(s[i], *DATASHEET[g][:5]) for i, g in enumerate(GEAR_OF_JOINT)]
            np.testing.assert_allclose(-d.qfrc_passive[arm.spring_dof], T, rtol=1e-12, atol=1e-12)


def test_drive_rig_carries_the_datasheet_joint(robot):
    """Each one-drive rig, checked against the seed's and the datasheet's numbers typed
    here: reflected rotor inertia N^2 Jin and viscous friction N^2 B_mw on the motor, the
    Coulomb loss (C+ - C-) / 2 and its offset, gear N, no extra inertia on the torsion,
    the load inertia asked for, and the flexspline torque -qfrc_passive of the seed's curve
    in all three stiffness regions of the joint's gear."""
    from test_harmonic_drive import DATASHEET, GEAR_OF_JOINT, typed_torque

    for j in range(6):
        m = build_drive_rig(robot, j, 0.01)
        arm = Arm(m, robot)
        motor = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"motor{j + 1}")]
        spring = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"spring{j + 1}")]
        assert m.dof_armature[motor] == pytest.approx(N**2 * JIN[j], rel=1e-12)
        assert m.dof_damping[motor] == pytest.approx(N**2 * B_MW, rel=1e-12)
        assert m.dof_frictionloss[motor] == pytest.approx((C_PLUS - C_MINUS) / 2, rel=1e-12)
        assert m.dof_armature[spring] == 0 and m.dof_damping[spring] == 0
        act = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"motor{j + 1}")
        assert m.actuator_gear[act, 0] == N
        off = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"coulomb_offset{j + 1}")
        assert m.actuator_biasprm[off, 0] == pytest.approx(-(C_PLUS + C_MINUS) / 2, rel=1e-12)
        load = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "load")
        assert m.body_inertia[load] == pytest.approx([0.01] * 3)
        gear = DATASHEET[GEAR_OF_JOINT[j]]
        for frac in (0.5, 1.5, 3.0):                      # K1, K2 and K3 regions
            for sign in (1, -1):
                s = sign * frac * gear[0] / gear[2]
                arm.set_state(np.zeros(1), torsion=[s])   # at rest: no damping force
                T = typed_torque(s, *gear[:5])
                assert -arm.data.qfrc_passive[spring] == pytest.approx(T, rel=1e-12), (j, s)


def test_two_seconds_of_random_torques_raise_no_warning(robot):
    """Menagerie-style health check: full model, default physics (gravity and friction on),
    random small motor torques held for each 1 ms control period."""
    arm = make_arm(robot)
    m, d = arm.model, arm.data
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    rng = np.random.default_rng(7)
    limit = np.array([0.3, 0.3, 0.3, 0.05, 0.05, 0.05])  # Nm, motor side
    for _ in range(2000):
        arm.set_motor_torque(rng.uniform(-limit, limit))
        arm.step(20)
    assert d.time == pytest.approx(2.0)
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    for field in ("qpos", "qvel", "qacc", "qfrc_passive", "qfrc_constraint"):
        assert np.all(np.isfinite(getattr(d, field))), field


def test_committed_xml_is_what_the_builder_makes(robot):
    committed = REPO_MODEL.read_text()
    assert committed == to_xml(robot), (
        f"{REPO_MODEL} is out of date with ur5_hd/model.py + configs/ur5.yaml: "
        "regenerate it with `ur5-hd model` and commit it")


def test_committed_xml_loads_and_steps(robot):
    m_xml = mujoco.MjModel.from_xml_path(str(REPO_MODEL))
    m_py = build_model(robot)
    assert (m_xml.nq, m_xml.nv, m_xml.nu, m_xml.ntendon) == (m_py.nq, m_py.nv, m_py.nu, 12)
    arms = [Arm(m_xml, robot), Arm(m_py, robot)]
    for arm in arms:
        mujoco.mj_resetDataKeyframe(arm.model, arm.data, 0)
        arm.set_motor_torque(0.01 * np.ones(6))
        arm.step(2000)
        assert np.all(np.isfinite(arm.data.qpos))
        assert [w.number for w in arm.data.warning] == [0] * len(arm.data.warning)
    np.testing.assert_allclose(arms[0].data.qpos, arms[1].data.qpos, rtol=0, atol=1e-12)
    # every number of the loaded XML is the builder's (MuJoCo's writer would print 6 digits)
    for field in dir(m_xml):
        if field.split("_")[0] in ("body", "jnt", "dof", "tendon", "actuator", "key"):
            a, b = getattr(m_xml, field), getattr(m_py, field)
            if isinstance(a, np.ndarray) and a.dtype.kind == "f":
                np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-18, err_msg=field)


# ---- natural frequencies -----------------------------------------------------------------

def _two_mass(K, J, Jr):
    return np.sqrt(K * (1 / J + 1 / Jr)) / (2 * np.pi)


def test_wrist3_mode_is_the_two_mass_estimate(robot):
    arm = make_arm(robot)
    md = modes(arm, robot.home)
    # link 6 alone about z5 = z6 (alpha6 = 0, its CoM on the axis): Izz of Table 1
    f_wrist = _two_mass(K1[5], INERTIA[5][2, 2], N**2 * JIN[5])
    assert md.wrist_local == pytest.approx(f_wrist, rel=1e-9)
    assert md.frequencies[-1] == pytest.approx(f_wrist, rel=1e-3)
    assert md.two_mass[5] == pytest.approx(f_wrist, rel=1e-9)  # M66 does not depend on q
    assert 1000 < f_wrist < 1200


def test_each_mode_oscillates_at_its_eigenfrequency(robot, variant, measure):
    """Start the linearised arm (gravity and friction off) in each mode shape of
    ur5_hd.modal: the simulated free response oscillates at that mode's frequency (mapped
    through the symplectic Euler step, (2/h) asin(w h / 2))."""
    r = variant(robot, viscous=False, coulomb=False, gravity=False)
    arm = make_arm(r)
    em = elastic_modes(arm, r.home)
    dt = arm.model.opt.timestep
    phi1 = np.array([c.phi1 for c in arm.curves])
    q0 = arm.data.qpos.copy()
    for f0, shape in zip(em.frequencies, em.shapes):
        amp = 0.3 / np.max(np.abs(shape[arm.spring_dof]) / phi1)
        arm.data.qpos[:] = q0 + amp * shape
        arm.data.qvel[:] = 0
        mujoco.mj_forward(arm.model, arm.data)
        n = int(15 / f0 / dt)
        k = np.argmax(np.abs(shape[arm.spring_dof]))
        s = np.empty(n)
        for i in range(n):
            arm.step(1)
            s[i] = arm.torsion[k]
        w = 2 * np.pi * f0
        f_discrete = 2 / dt * np.arcsin(w * dt / 2) / (2 * np.pi)
        assert measure.zero_crossing(s, dt) == pytest.approx(f_discrete, rel=1e-3), f0


def test_free_response_spectrum_shows_the_wrist3_mode(robot, variant, measure):
    """A torsion on joint 6 alone rings at the modal wrist-3 frequency (FFT of 0.2 s)."""
    r = variant(robot, viscous=False, coulomb=False, gravity=False)
    arm = make_arm(r)
    f6 = modes(arm, r.home).frequencies[-1]
    arm.set_state(r.home, torsion=[0, 0, 0, 0, 0, 1e-4])
    dt = arm.model.opt.timestep
    s = np.empty(4000)
    for i in range(s.size):
        arm.step(1)
        s[i] = arm.torsion[5]
    f, spec = measure.spectrum(s, dt)
    f_discrete = 2 / dt * np.arcsin(2 * np.pi * f6 * dt / 2) / (2 * np.pi)
    assert measure.peak_near(f, spec, f6, rel=0.05) == pytest.approx(f_discrete, rel=2e-3)
