"""Encoders, the Kalman velocity estimator, input delay, torque limits and the current loop.

Checked against independent results: the rounding error of a dithered quantiser is uniform
over one step (RMS step / sqrt(12)); the Kalman filter's steady-state covariance against a
plain Riccati recursion and against the empirical error of a long linear simulation driven
by the design's own noise; the delay-augmented law against a step-by-step delayed loop;
the current-loop lag against exp(-t / tau)."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from ur5_hd.config import SensorsConfig, load_scenario, sensor_preset
from ur5_hd.control import estimator as E
from ur5_hd.control import lqr
from ur5_hd.control.linear_model import joint_models, zoh
from ur5_hd.control.sensors import Encoders, encoders, torque_limits
from ur5_hd.errors import ConfigError
from ur5_hd import simulation as S
from ur5_hd.harmonic_drive import drives

T = 1e-3


# ---- config ------------------------------------------------------------------------------

def test_sensor_presets_and_mapping():
    assert load_scenario().config.control.sensors.ideal
    real = load_scenario(overrides=["control.sensors=realistic"]).config.control.sensors
    assert real.preset == "realistic" and real.estimator == "kalman"
    assert real.motor_step == pytest.approx(2 * np.pi / real.motor_counts_per_turn)
    mapping = ("control.sensors={motor_counts_per_turn: {value: 4096, unit: 1/rev}, "
               "output_counts_per_turn: {value: 65536, unit: 1/rev}, "
               "motor_noise_std: {value: 0.0, unit: rad}, output_noise_std: {value: 0.0, unit: rad}, "
               "estimator: kalman, process_noise_motor_torque: {value: [1, 1, 1, 1, 1, 1], unit: Nm}, "
               "process_noise_link_torque: {value: [1, 1, 1, 1, 1, 1], unit: Nm}}")
    s = load_scenario(overrides=[mapping]).config.control.sensors
    assert s.motor_counts_per_turn == 4096 and s.preset == ""


@pytest.mark.parametrize("override, key", [
    ("control.sensors=precise", "control.sensors"),
    ("control.delay_samples=-1", "control.delay_samples"),
    ("control.current_loop_bandwidth=0", "control.current_loop_bandwidth.value"),
])
def test_bad_values_name_the_key(override, key):
    with pytest.raises(ConfigError) as exc:
        load_scenario(overrides=[override])
    assert exc.value.key == key


def test_exact_estimator_needs_ideal_encoders_and_kalman_needs_noise():
    real = sensor_preset("realistic")
    with pytest.raises(ConfigError, match="estimator"):
        dataclasses.replace(real, estimator="exact")
    ideal = sensor_preset("ideal")
    with pytest.raises(ConfigError, match="noise"):
        dataclasses.replace(ideal, estimator="kalman")
    with pytest.raises(ConfigError, match="counts"):
        dataclasses.replace(real, motor_counts_per_turn=1)


# ---- encoders ----------------------------------------------------------------------------

def test_rounding_of_a_dithered_encoder_is_uniform():
    """Noise of half a count dithers the quantiser: the rounding error is uniform over one
    step whatever the (here constant, worst case) signal: RMS step / sqrt(12)."""
    step = 2 * np.pi / 2**14
    enc = Encoders(np.full(12, step), np.full(12, 0.5 * step), seed=3)
    x = np.full((20000, 12), 0.3 * step)        # a joint at standstill
    noise = enc.noise(len(x))
    err = enc.read(x, noise) - (x + noise)
    assert np.abs(err).max() <= step / 2 * (1 + 1e-12)
    np.testing.assert_allclose(np.sqrt((err**2).mean(axis=0)), step / np.sqrt(12), rtol=0.03)
    np.testing.assert_array_equal(enc.noise(5), Encoders(enc.step, enc.noise_std, 3).noise(5))


def test_torque_limits_are_the_ur5_limits_at_the_motor(robot):
    # UR5 CB3: 150, 150, 150, 28, 28, 28 Nm at the joint; N = 100 on every joint
    np.testing.assert_allclose(torque_limits(robot), np.array([150, 150, 150, 28, 28, 28]) / 100)


# ---- Kalman filter -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def models(robot):
    # link inertias of the order of the arm's (the filter's algebra does not depend on them)
    return joint_models(drives(robot), [3.7, 5.3, 2.5, 0.14, 0.032, 6e-4])


def _riccati(A, G, C, Q, R, iters=20000):
    """A-priori covariance of the Kalman filter by plain iteration of the Riccati recursion."""
    P = G @ Q @ G.T
    for _ in range(iters):
        S = C @ P @ C.T + R
        P = A @ (P - P @ C.T @ np.linalg.solve(S, C @ P)) @ A.T + G @ Q @ G.T
    return P


@pytest.mark.parametrize("joint", [1, 3, 5])
def test_kalman_covariance_against_riccati_recursion(models, joint):
    s = sensor_preset("realistic")
    est = E.design_joint(models[joint], T, s.motor_variance, s.output_variance,
                         s.process_noise_motor_torque[joint], s.process_noise_link_torque[joint],
                         link_feedback=joint != 5)
    P = _riccati(est.Ad, est.G, est.C, est.Qn, est.Rn)
    np.testing.assert_allclose(est.P, P, rtol=1e-6, atol=1e-12 * np.abs(P).max())
    np.testing.assert_allclose(est.L, est.Ad @ est.M, rtol=1e-6, atol=1e-9 * np.abs(est.L).max())
    assert np.abs(est.poles).max() < 1


@pytest.mark.parametrize("joint", [0, 3, 5])
def test_kalman_speed_error_matches_predicted_covariance(models, joint):
    """A long linear run of the ZOH model driven by the design's own process and measurement
    noise: the empirical variance of the posterior speed errors equals Pf's diagonal. The
    errors are correlated over ~1/(1 - |pole|) periods; 4e5 periods keep the estimate within
    a few per cent."""
    s = sensor_preset("realistic")
    est = E.design_joint(models[joint], T, s.motor_variance, s.output_variance,
                         s.process_noise_motor_torque[joint], s.process_noise_link_torque[joint],
                         link_feedback=joint != 5)
    rng = np.random.default_rng(1)
    n = 400_000
    ne = est.n
    W = rng.standard_normal((n, 2)) * np.sqrt(np.diag(est.Qn))
    V = rng.standard_normal((n, est.C.shape[0])) * np.sqrt(np.diag(est.Rn))
    x = np.zeros(ne)
    prior = np.zeros(ne)
    F = np.eye(ne) - est.M @ est.C
    errs = np.empty((n, ne))
    for k in range(n):
        y = est.C @ x + V[k]
        post = F @ prior + est.M @ y
        errs[k] = post - x
        prior = est.Ad @ post                       # u = 0 (known inputs cancel in the error)
        x = est.Ad @ x + est.G @ W[k]
    var = errs[n // 10:].var(axis=0)
    np.testing.assert_allclose(var[1], est.Pf[1, 1], rtol=0.06)
    if not est.rigid:
        np.testing.assert_allclose(var[3], est.Pf[3, 3], rtol=0.06)


# ---- delay -------------------------------------------------------------------------------

@pytest.mark.parametrize("use_estimator", [False, True])
def test_delayed_law_equals_a_step_by_step_delayed_loop(models, use_estimator):
    """The law's state-space form (joint_law) against an explicit loop: the torque computed
    from sample k acts in period k + 1, the filter is driven by the torque that acts."""
    m = models[1]
    g = lqr.design_joint(m, [100, 1e-2, 1e4, 0], 1e-2, T, delay=1)
    assert g.K.size == 5 and np.abs(g.poles).max() < 1
    s = sensor_preset("realistic")
    est = (E.design_joint(m, T, s.motor_variance, s.output_variance, 0.01, 100.0)
           if use_estimator else None)
    law = E.joint_law(g.K, est, 1)
    Ad, Bd = zoh(m.A, m.B_u, T)
    x0 = np.array([1e-3, 0.0, 2e-5, 0.0])
    # explicit loop
    x, stored, prior = x0.copy(), 0.0, np.zeros(4)
    us = []
    for _ in range(50):
        if est is None:
            e = x
        else:
            y = est.C @ x
            e = prior + est.M @ (y - est.C @ prior)
        u_cmd = -(g.K[:4] @ e) - g.K[4] * stored
        u_act, stored = stored, u_cmd
        if est is not None:
            prior = est.Ad @ e + est.Bd[:, 0] * u_act
        us.append(u_act)
        x = Ad @ x + Bd[:, 0] * u_act
    # state-space law
    x, xi = x0.copy(), np.zeros(law.Ac.shape[0])
    C = np.eye(4)[list(law.rows)]
    vs = []
    for _ in range(50):
        y = C @ x
        u = (law.Cc @ xi + law.Dc @ y)[0]
        xi = law.Ac @ xi + law.Bc @ y
        vs.append(u)
        x = Ad @ x + Bd[:, 0] * u
    np.testing.assert_allclose(vs, us, rtol=1e-9, atol=1e-15)


def test_static_law_gives_the_static_closed_loop():
    """Exact states without delay: the dynamic-law closed loop is A - B K C (no extra state)."""
    rng = np.random.default_rng(0)
    nz = 24
    A, B = rng.standard_normal((nz, nz)), rng.standard_normal((nz, 6))
    C = rng.standard_normal((6, 4, nz))
    K = rng.standard_normal((6, 4))
    laws = [E.joint_law(K[i], None, 0) for i in range(6)]
    law = E.arm_law(laws, C)
    np.testing.assert_allclose(lqr.closed_loop_matrix(A, B, law, C),
                               lqr.closed_loop_matrix(A, B, K, C), atol=1e-12)


# ---- current loop ------------------------------------------------------------------------

def test_current_loop_is_a_first_order_lag(robot):
    from ur5_hd.arm import Arm
    from ur5_hd.control.digital import drive_model

    fc = 500.0
    m = drive_model(robot, fc)
    arm = Arm(m, robot)
    assert m.na == 6
    m.opt.gravity[:] = 0
    arm.set_state(robot.home)
    arm.set_motor_torque(np.full(6, 0.01))
    tau = 1 / (2 * np.pi * fc)
    n = int(round(tau / m.opt.timestep))
    mujoco.mj_step(m, arm.data, n)
    act = arm.data.act[m.actuator_actadr[arm.actuator]]      # the torque the motor makes
    np.testing.assert_allclose(act, 0.01 * (1 - np.exp(-n * m.opt.timestep / tau)), rtol=1e-9)
    mujoco.mj_forward(m, arm.data)
    np.testing.assert_allclose(arm.data.actuator_force[arm.actuator], act, rtol=1e-12)


# ---- the loop ----------------------------------------------------------------------------

def _design(cfg):
    from ur5_hd.control.design import design
    from ur5_hd.pipeline import inputs

    inp = inputs(cfg)
    g = inp.gravity_used
    return design(cfg, inp.trajectory, inp.J, g.tau_g, tau_g_rates=g.rates)


@pytest.fixture(scope="module")
def realistic_run():
    sc = load_scenario(overrides=["control.sensors=realistic", "control.delay_samples=1"])
    cfg = sc.config
    des = _design(cfg)
    results, loop = S.simulate(cfg, des)
    return cfg, des, results, loop


def test_quantisation_error_over_a_run(realistic_run):
    """Every encoder's rounding error over the 5 s default run: RMS = step / sqrt(12) to 5 %.
    The noise is regenerated here from the seed (standard normal x std, layout [q_w, q])."""
    cfg, des, res, loop = realistic_run
    assert loop.failure is None
    s = cfg.control.sensors
    n = len(res["t"])
    std = np.repeat([s.motor_noise_std, s.output_noise_std], 6)
    noise = np.random.default_rng(s.seed).standard_normal((n, 12)) * std
    true = np.concatenate([res["q_w"], res["q"]], axis=1)
    reading = np.concatenate([res["q_w_meas"], res["q_meas"]], axis=1)
    step = np.repeat([2 * np.pi / s.motor_counts_per_turn, 2 * np.pi / s.output_counts_per_turn], 6)
    np.testing.assert_allclose(np.round(reading / step), reading / step, atol=1e-6)
    err = reading - (true + noise)
    np.testing.assert_allclose(np.sqrt((err**2).mean(axis=0)), step / np.sqrt(12), rtol=0.05)


def test_realistic_delayed_run_is_gated_stable_and_reports(realistic_run):
    cfg, des, res, loop = realistic_run
    c = des.coupled
    assert c.largest_controlled < 1 and c.wrist3_excess <= 0
    assert des.K.shape == (6, 5)
    sm = loop.sensors
    assert set(sm["speed_estimate_error_rms"]) == {"motor_rad_s", "link_rad_s"}
    # the applied torque respects the limits and the feedback acts one period late
    assert (np.abs(res["tau_w"]) <= torque_limits(cfg.robot) + 1e-15).all()
    assert loop.saturated is not None and (loop.saturated == 0).all()


def test_saturation_is_counted_and_applied():
    """Limits below the run's peak torques: the commands are clipped and the time counted."""
    sc = load_scenario(overrides=["control.sensors=realistic",
                                  "robot.limits.torque=[150, 29, 150, 28, 28, 28]",
                                  "control.stability_check=ignore"])
    cfg = sc.config
    des = _design(cfg)
    res, loop = S.simulate(cfg, des)
    lim = torque_limits(cfg.robot)
    assert (np.abs(res["tau_w"]) <= lim + 1e-15).all()
    hit = (np.abs(res["tau_w"]) >= lim * (1 - 1e-12)).sum(axis=0)
    assert loop.saturated[1] > 0
    np.testing.assert_array_equal(loop.saturated, hit)
    m = S.loop_metrics(cfg, loop)
    np.testing.assert_allclose(m["torque_saturation"]["time_s"], hit * cfg.control_period)
