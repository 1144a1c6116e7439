"""Frequency responses: the 4-state model against its closed-form transfer function, the
measured resonances of the full arm against the model, the locked joints' effective inertia,
the sampled loop's margins against a direct evaluation, and the command's folder rules."""

from __future__ import annotations

import numpy as np
import pytest

from ur5_hd.analysis import frequency as F
from ur5_hd.config import load_scenario
from ur5_hd.control import estimator as E
from ur5_hd.control import lqr
from ur5_hd.control.linear_model import joint_models, zoh
from ur5_hd.harmonic_drive import drives
from ur5_hd.pipeline import inputs


def closed_form(s, k, N, Jm, B, J):
    """Seed section 5 by hand: J_mw s^2 q_w = tau - B s q_w - (k/N)(q_w/N - q),
    J s^2 q = k (q_w/N - q)  =>  q = (k/N) q_w / (J s^2 + k) and
    q_w / tau = (J s^2 + k) / D,  q / tau = (k/N) / D,
    D = (J_mw s^2 + B s)(J s^2 + k) + (k/N^2) J s^2."""
    D = (Jm * s**2 + B * s) * (J * s**2 + k) + k / N**2 * J * s**2
    return (J * s**2 + k) / D, (k / N) / D


@pytest.mark.parametrize("joint, J", [(0, 0.4014), (3, 0.0157), (5, 1e-4)])
def test_model_response_is_the_four_state_transfer_function(robot, joint, J):
    m = joint_models(drives(robot), [J] * 6)[joint]
    f = np.geomspace(0.5, 3000, 400)
    Hw, Hq = F.model_response(m, f)
    dr = drives(robot)[joint]
    cw, cq = closed_form(2j * np.pi * f, dr.gear.K1, dr.ratio, dr.rotor_inertia,
                         dr.friction.wg_viscous, J)
    np.testing.assert_allclose(Hw, cw, rtol=1e-8)
    np.testing.assert_allclose(Hq, cq, rtol=1e-8)
    fr, fa = F.model_frequencies(m)
    # undamped: D(j w) real part = 0 at the resonance, J s^2 + k = 0 at the anti-resonance
    w = 2 * np.pi * fr
    assert abs(-dr.rotor_inertia * w**2 * (dr.gear.K1 - J * w**2)
               - dr.gear.K1 / dr.ratio**2 * J * w**2) < 1e-9 * dr.gear.K1 * dr.rotor_inertia * w**2
    assert fa == pytest.approx(np.sqrt(dr.gear.K1 / J) / (2 * np.pi), rel=1e-12)


def test_crossing_interpolates_a_sign_change():
    f = np.array([1.0, 2.0, 3.0, 4.0])
    assert F.crossing(f, np.array([3.0, 1.0, -1.0, -3.0]), 2.0) == pytest.approx(2.5)
    assert np.isnan(F.crossing(f, np.ones(4), 2.0))


def test_locked_joints_leave_exactly_m_kk(robot):
    """The link inertia joint k feels with the others locked by the armature:
    M_kk - m_ko (M_oo + A)^-1 m_ok, the Schur complement of MuJoCo's full mass matrix of the
    test model, equals M_kk of the arm to ~1e-8."""
    import mujoco

    from ur5_hd.arm import Arm, make_arm

    arm = make_arm(robot)
    q = robot.home
    arm.set_state(q)
    Mkk = np.diag(arm.link_mass_matrix())
    for k in (0, 2, 4):
        mm = F.test_model(arm, k, rigid_others=True)
        a = Arm(mm, robot)
        a.set_state(q)
        full = np.zeros((mm.nv, mm.nv))
        mujoco.mj_fullM(mm, a.data, full)
        # coordinates of joint k: theta_k, s_k; with theta_k locked-free, the link inertia is
        # the s_k entry after eliminating every other dof
        keep = [a.spring_dof[k]]
        rest = [i for i in range(mm.nv) if i not in keep and i != a.motor_dof[k]]
        Mss = full[np.ix_(keep, keep)] - full[np.ix_(keep, rest)] @ np.linalg.solve(
            full[np.ix_(rest, rest)], full[np.ix_(rest, keep)])
        assert Mss[0, 0] == pytest.approx(Mkk[k], rel=1e-7)


@pytest.fixture(scope="module")
def rigid_result():
    # the report's gear: section 5's 4-state model is its (the full gear's hysteresis element
    # makes small vibrations see K1 + k)
    cfg = load_scenario(overrides=["robot.fidelity=seed"]).config
    return cfg, F.analyze(cfg, inputs(cfg), quiet=True, coupled=False)


def test_simulated_resonances_match_the_model(rigid_result):
    """Every joint, others rigid: the resonance and anti-resonance of the full flexible arm
    within 5 % of the 4-state model with J_i = M_kk (measured: within 0.1 %), in K1."""
    cfg, res = rigid_result
    for j in res.summary["joints"]:
        assert j["resonance_Hz"]["sim"] == pytest.approx(j["resonance_Hz"]["model"], rel=0.05)
        assert j["antiresonance_Hz"]["sim"] == pytest.approx(j["antiresonance_Hz"]["model"],
                                                             rel=0.05)
        assert j["max_torsion_over_phi1"]["others_rigid"] < 1.0
    np.testing.assert_allclose(res.J, [j["J_kg_m2"] for j in res.summary["joints"]])
    # away from the resonances, below the controller's Nyquist frequency, the measured response
    # is the model's: magnitude to 1 % (measured 0.4 %), phase
    # to the semi-implicit Euler step's half-step lead w dt / 2 (its first-order phase error)
    f = res.freq_hz
    dt = cfg.robot.physics.timestep
    for i, j in enumerate(res.summary["joints"]):
        far = (np.abs(f / j["resonance_Hz"]["model"] - 1) > 0.3) & \
              (np.abs(f / j["antiresonance_Hz"]["model"] - 1) > 0.3) & (f < 500)
        ratio = res.H_link_sim[far, i] / res.H_link_model[far, i]
        np.testing.assert_allclose(np.abs(ratio), 1.0, rtol=0.01)
        assert (np.abs(np.angle(ratio)) <= 1.1 * np.pi * f[far] * dt + 0.01).all()


def test_margins_of_the_static_loop_against_direct_evaluation(robot):
    """Exact states, no delay: L(z) = K (zI - Ad)^-1 Bd. The margins' sensitivity peak is
    max |1 / (1 + L)| of that, and the loop is stable iff Ad - Bd K is."""
    m = joint_models(drives(robot), [0.4] * 6)[0]
    T = 1e-3
    g = lqr.design_joint(m, [100, 1e-2, 1e4, 0], 1e-2, T)
    law = E.joint_law(g.K, None, 0)
    mg = F.loop_margins(m, law, T)
    Ad, Bd = zoh(m.A, m.B_u, T)
    w = np.linspace(1e-3, np.pi / T * (1 - 1e-9), 20000)
    L = np.array([g.K @ np.linalg.solve(np.exp(1j * x * T) * np.eye(4) - Ad, Bd[:, 0]) for x in w])
    assert mg.sensitivity_peak == pytest.approx(np.abs(1 / (1 + L)).max(), rel=1e-9)
    assert mg.closed_loop_stable == (np.abs(np.linalg.eigvals(Ad - Bd @ g.K[None])).max() < 1)
    # at the phase margin's crossover |L| = 1
    wc = 2 * np.pi * mg.gain_crossover_Hz
    Lc = g.K @ np.linalg.solve(np.exp(1j * wc * T) * np.eye(4) - Ad, Bd[:, 0])
    assert abs(Lc) == pytest.approx(1.0, rel=1e-4)
    assert mg.phase_margin_deg == pytest.approx(180 + np.degrees(np.angle(Lc)), abs=0.01) or \
        mg.phase_margin_deg == pytest.approx(np.degrees(np.angle(Lc)) - 180 + 360, abs=0.01)


def test_cli_refuses_an_existing_folder_before_computing(tmp_path, capsys):
    from ur5_hd.cli import main

    out = tmp_path / "f"
    out.mkdir()
    assert main(["analyze", "frequency", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    assert main(["analyze", "frequency", "--out", str(out), "--overwrite"]) == 2
    assert "not an ur5-hd output folder" in capsys.readouterr().err


def test_write_stages_and_marks(tmp_path, rigid_result):
    from ur5_hd.io import output_kind

    cfg, res = rigid_result
    out = F.write(res, tmp_path / "freq", False, cfg, figures=True)
    assert output_kind(out) == "frequency"
    d = np.load(out / "frequency.npz")
    for name in ("H_motor_sim", "H_motor_model", "H_link_sim", "H_link_model"):
        assert d[name].shape == (d["freq_hz"].size, 6) and np.iscomplexobj(d[name])
    assert d["pose_q"].shape == (6,) and d["J_kg_m2"].shape == (6,)
    assert len(list((out / "figures").glob("bode_joint*.png"))) == 6
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
