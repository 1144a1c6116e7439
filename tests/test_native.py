"""The compiled callbacks (ur5_hd.native) against the Python ones they replace.

The passive forces are the same IEEE sums in the same order, so they must be equal bit for
bit on any state; the compiled controller sums Kc z in another order than numpy, so a closed
loop on it must follow the Python loop to round-off and stop where it stops. The library is
built by the test session (the C compiler is part of the test environment); without one
these tests are skipped and say why.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from ur5_hd import native
from ur5_hd.arm import Arm
from ur5_hd.errors import ConfigError, SimulationError
from ur5_hd.model import build_model


@pytest.fixture(scope="module")
def lib():
    got, why = native._load()
    if got is None:
        pytest.skip(f"compiled callbacks unavailable: {why}")
    return got


def _robot(robot, **effects):
    return dataclasses.replace(robot, hd_effects=dataclasses.replace(robot.hd_effects, **effects))


def _arm(robot, spring, how, monkeypatch):
    monkeypatch.setenv("UR5_HD_CALLBACKS", how)
    return Arm(build_model(robot), robot, spring)


def _random_state(arm, rng, scale):
    q = rng.uniform(-2.0, 2.0, arm.n)
    s = rng.normal(0.0, 2e-3 * scale, arm.n)   # x10: into the K2 and K3 pieces of the curve
    slip = s + rng.normal(0.0, 2e-4, arm.n) if arm.effects.hysteresis else None
    return q, s, rng.normal(0.0, 1.0, arm.n), 100 * rng.normal(0.0, 1.0, arm.n), slip


EFFECTS = {"full": {}, "no hysteresis": {"hysteresis": False},
           "no transmission error": {"transmission_error": False},
           "seed curve only": {"hysteresis": False, "transmission_error": False}}


#: every effect combination with each spring mode that needs a callback (the seed curve in
#: the native mode is MuJoCo's own: no callback)
CASES = [(e, sp) for e in EFFECTS for sp in ("native", "callback")
         if sp == "callback" or e != "seed curve only"]


@pytest.mark.parametrize("effects, spring", CASES)
def test_compiled_passive_forces_equal_the_python_ones(lib, robot, spring, effects, monkeypatch):
    rb = _robot(robot, **EFFECTS[effects])
    py = _arm(rb, spring, "python", monkeypatch)
    cc = _arm(rb, spring, "native", monkeypatch)
    assert py.native is None and cc.native is lib
    rng = np.random.default_rng(7)
    for trial in range(25):
        state = _random_state(py, rng, 10.0 if trial % 2 else 1.0)
        for arm in (py, cc):
            arm.set_state(*state[:2], dq=state[2], dq_w=state[3], slip=state[4])
        assert np.array_equal(py.data.qfrc_passive, cc.data.qfrc_passive), trial
        # and the forces are not trivially zero: the callback adds the effects
        assert np.abs(py.data.qfrc_passive).max() > 1.0


@pytest.mark.parametrize("hysteresis", [True, False])
def test_an_eccentricity_only_transmission_error_is_the_same_in_both(lib, robot, monkeypatch,
                                                                     hysteresis):
    """A transmission error with no twice-per-turn term (input2 = 0, only the eccentricity
    output1 sin(q_w / N)) is still a transmission error: both callbacks move the spring
    onto x = s + e and load the rotor, bit for bit alike, and the rotor term is there."""
    gears = {name: dataclasses.replace(g, transmission_error_input2=0.0)
             for name, g in robot.gears.items()}
    rb = _robot(dataclasses.replace(robot, gears=gears), hysteresis=hysteresis)
    py = _arm(rb, "native", "python", monkeypatch)
    cc = _arm(rb, "native", "native", monkeypatch)
    off = _arm(_robot(rb, transmission_error=False), "native", "python", monkeypatch)
    rng = np.random.default_rng(3)
    for trial in range(10):
        state = _random_state(py, rng, 1.0)
        for arm in (py, cc, off):
            arm.set_state(*state[:2], dq=state[2], dq_w=state[3], slip=state[4])
        assert np.array_equal(py.data.qfrc_passive, cc.data.qfrc_passive), trial
        # the rotor's share -(T(x) + h) de/dtheta of the eccentricity term is there
        rotor = py.data.qfrc_passive[py.motor_dof] - off.data.qfrc_passive[off.motor_dof]
        assert np.abs(rotor).min() > 0.0, trial


def test_nested_and_chained_callbacks_serve_every_model(lib, robot, monkeypatch):
    """An arm stepping inside another arm's context gets its own forces, compiled in
    compiled and Python chained to compiled; a copy of the model passed to ``stepping``
    (what the stability gate linearises) gets the arm's forces; when the inner context
    ends the outer arm keeps its callback, and after both nothing stays installed."""
    import copy

    other = _robot(robot, hysteresis=False)
    q, s = np.full(6, 0.3), np.full(6, 1e-3)
    ref = {}
    for name, rb in (("full", robot), ("other", other)):
        arm = _arm(rb, "native", "python", monkeypatch)
        arm.set_state(q, s)
        ref[name] = arm.data.qfrc_passive.copy()
    a = _arm(robot, "native", "native", monkeypatch)
    twin = copy.copy(a.model)
    twin_data = mujoco.MjData(twin)
    for b in (_arm(other, "native", "native", monkeypatch),
              _arm(other, "native", "python", monkeypatch)):
        with a.stepping(twin):
            with b.stepping():
                for arm, name in ((a, "full"), (b, "other")):
                    arm.data.qfrc_passive[:] = np.nan
                    arm.set_state(q, s)
                    np.testing.assert_array_equal(arm.data.qfrc_passive, ref[name])
            a.set_state(q, s)
            np.testing.assert_array_equal(a.data.qfrc_passive, ref["full"])
            twin_data.qpos[:] = a.data.qpos
            mujoco.mj_forward(twin, twin_data)
            np.testing.assert_array_equal(twin_data.qfrc_passive, ref["full"])
        assert mujoco.get_mjcb_passive() is None
    assert lib._count == {}


def _pd_controller(arm, n):
    """A motor-side PD to a slow sine (report feedforward with unit inertias, no gravity
    term): enough to drive the loop through the gears' friction and curve."""
    from ur5_hd.control.controller import Controller
    from ur5_hd.control.feedforward import compute

    from test_feedforward import sine_trajectory

    traj, _ = sine_trajectory(n=n)
    ff = compute(traj, arm.drives, mode="report", torsion="linear", J=np.ones(6),
                 tau_g=np.zeros((n, 6)))
    jw = np.array([dr.gear.input_inertia for dr in arm.drives])
    w = 2 * np.pi * 15.0
    K = np.column_stack([jw * w**2, 2 * 0.7 * jw * w, np.zeros(6), np.zeros(6)])
    return traj, ff, Controller(arm, K, ff)


@pytest.mark.parametrize("limit, lead", [(10.0, 0.0), (0.021, 0.0), (10.0, 2.5e-5)])
def test_compiled_closed_loop_follows_the_python_loop(lib, robot, monkeypatch, limit, lead):
    """Same states and commands to round-off over 600 periods of the full gear with
    friction and gravity (also with the velocity read ahead by ``lead`` [s]), and -- with
    a divergence limit the run crosses -- the same stop: period, joint and reason."""
    from ur5_hd.simulation import closed_loop

    out = {}
    for how in ("python", "native"):
        arm = _arm(robot, "native", how, monkeypatch)
        traj, ff, ctl = _pd_controller(arm, 600)
        arm.set_state(traj.q[0], dq=traj.dq[0])
        nsub = int(round(1e-3 / arm.model.opt.timestep))
        out[how] = closed_loop(arm, ctl, nsub, limit, lead=lead)
    py, cc = out["python"], out["native"]
    assert py.n == cc.n and py.failure == cc.failure
    if limit < 1:
        assert py.failure is not None and 100 < py.n < 600     # crossed mid-run
    else:
        assert py.failure is None and py.n == 600
    scale = np.abs(py.z).max(axis=0) + 1e-12
    np.testing.assert_array_less(np.abs(cc.z - py.z) / scale, 1e-9)
    np.testing.assert_allclose(cc.tau_w, py.tau_w, rtol=1e-9, atol=1e-12)
    # the loop moved: the motors turned and the commands are not zero
    assert np.ptp(py.z[:, arm.motor_qpos], axis=0).min() > 1e-3
    assert np.abs(py.tau_w).max() > 1e-3


def test_callbacks_choice_is_checked(monkeypatch):
    monkeypatch.setenv("UR5_HD_CALLBACKS", "fortran")
    with pytest.raises(ConfigError) as exc:
        native.library()
    assert "UR5_HD_CALLBACKS" in str(exc.value) and "fortran" in str(exc.value)
    assert "auto" in str(exc.value) and "python" in str(exc.value)
    monkeypatch.setenv("UR5_HD_CALLBACKS", "python")
    assert native.library() is None


def test_missing_compiler_is_a_clear_error_or_a_note(monkeypatch, tmp_path, capsys):
    """``native`` without a compiler names the compiler; ``auto`` falls back to the Python
    callbacks with one note."""
    monkeypatch.setenv("UR5_HD_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-cc")
    native._forget()
    monkeypatch.setattr(native, "_noted", False)
    try:
        monkeypatch.setenv("UR5_HD_CALLBACKS", "native")
        with pytest.raises(SimulationError, match="no-such-cc"):
            native.library()
        monkeypatch.setenv("UR5_HD_CALLBACKS", "auto")
        assert native.library() is None and native.library() is None
        err = capsys.readouterr().err
        assert err.count("note: Python callbacks") == 1 and "no-such-cc" in err
    finally:
        native._forget()


def test_the_velocity_read_ahead_is_the_positions_central_difference(robot):
    """Euler advances qvel first and qpos with the new qvel, so the velocity consistent with
    the positions at step n is their central difference (x[n+1] - x[n-1]) / 2h, the mean of
    qvel[n] and qvel[n+1]; :func:`velocity_lead` reads qvel + (h/2) qacc of the step just
    taken, which is O(h^2) from it, while qvel alone is O(h) off."""
    from ur5_hd.config import load_scenario
    from ur5_hd.simulation import velocity_lead

    fast = load_scenario(None, ["simulation.accuracy=fast"]).robot
    h = fast.physics.timestep
    assert velocity_lead(fast.physics) == pytest.approx(h / 2)
    assert velocity_lead(load_scenario().robot.physics) == 0.0
    rk4 = load_scenario(None, ["simulation.accuracy=fast",
                               "robot.physics.fast_integrator=RK4"]).robot
    assert velocity_lead(rk4.physics) == 0.0
    arm = Arm(build_model(fast), fast)
    arm.set_state(np.array([0.3, -1.2, 1.4, -1.6, -1.5, 0.2]), dq=np.full(6, 0.5))
    arm.set_motor_torque(np.array([0.05, 0.2, 0.1, 0.02, 0.01, 0.003]))
    with arm.stepping():
        x, v, a = [], [], []
        for _ in range(400):
            mujoco.mj_step(arm.model, arm.data)
            x.append(arm.data.qpos.copy())
            v.append(arm.data.qvel.copy())
            a.append(arm.data.qacc.copy())     # of the step just taken
    x, v, a = map(np.array, (x, v, a))
    # the integrator's structure: the position advances with the new velocity (hinges:
    # qpos and dof alike), so qvel is the mean velocity of the step just taken
    np.testing.assert_allclose((x[1:] - x[:-1]) / h, v[1:], rtol=0, atol=1e-9)
    central = (x[2:] - x[:-2]) / (2 * h)       # the velocity at steps 1 .. n-2
    # the read-ahead uses the acceleration of the step just taken, so it is off by the
    # change of acceleration over a step, far less than the half step itself on the arm's
    # motion (the motors)
    read = v[1:-1] + velocity_lead(fast.physics) * a[1:-1]
    motors = arm.motor_dof
    raw_err = np.abs(v[1:-1] - central)[:, motors]
    lead_err = np.abs(read - central)[:, motors]
    assert raw_err.max() > 1e-4                # the half step is visible ...
    assert np.sqrt((lead_err ** 2).mean()) < 0.2 * np.sqrt((raw_err ** 2).mean())


def test_arms_in_two_threads_step_as_they_do_alone(lib, robot, monkeypatch):
    """MuJoCo's callbacks are process-wide: two threads stepping two arms (a full gear and
    one without hysteresis) take turns and each gets its own forces, bit for bit the states
    of the same arms stepped one after the other."""
    import threading

    other = _robot(robot, hysteresis=False)

    def make():
        arms = [_arm(rb, "native", "native", monkeypatch) for rb in (robot, other)]
        for i, arm in enumerate(arms):
            arm.set_state(np.full(6, 0.2 * (i + 1)), np.full(6, 1e-3), dq=np.full(6, 0.3))
            arm.set_motor_torque(np.full(6, 0.05))
        return arms

    def run(arm):
        for _ in range(50):
            arm.step(20)

    alone = make()
    for arm in alone:
        run(arm)
    together = make()
    threads = [threading.Thread(target=run, args=(arm,)) for arm in together]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, together):
        np.testing.assert_array_equal(a.data.qpos, b.data.qpos)
        np.testing.assert_array_equal(a.data.qvel, b.data.qvel)
    assert mujoco.get_mjcb_passive() is None


def test_the_compiled_loop_leaves_nothing_behind_when_interrupted(lib, robot, monkeypatch):
    """Ctrl-C inside the compiled loop (here: from the progress bar) restores MuJoCo's
    callbacks and frees the lock for other threads; an empty loop is an empty result."""
    import threading

    from ur5_hd.simulation import closed_loop

    arm = _arm(robot, "native", "native", monkeypatch)
    traj, ff, ctl = _pd_controller(arm, 600)
    arm.set_state(traj.q[0], dq=traj.dq[0])
    nsub = int(round(1e-3 / arm.model.opt.timestep))
    empty = closed_loop(arm, ctl, nsub, 10.0, n=0)
    assert empty.n == 0 and empty.z.shape == (0, arm.model.nq + arm.model.nv)

    class Interrupting:
        def update(self, k):
            if k >= 200:
                raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        closed_loop(arm, ctl, nsub, 10.0, Interrupting())
    assert mujoco.get_mjcb_control() is None and mujoco.get_mjcb_passive() is None
    free = []

    def take():
        got = native.CALLBACK_LOCK.acquire(timeout=5)
        free.append(got)
        if got:
            native.CALLBACK_LOCK.release()

    t = threading.Thread(target=take)
    t.start()
    t.join()
    assert free == [True]
    assert lib._count == {}
