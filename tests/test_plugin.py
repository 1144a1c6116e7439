"""The gear plugin (ur5_hd/gear/hd_gear.c) against the numpy reference of the gear, and the
model as plain MuJoCo: any mj_step, any thread, no process-wide callback.

The reference (:mod:`ur5_hd.harmonic_drive`) is the independent description: the stiffness
curve T, the transmission error e and its slope, the Maxwell-slip element h = k (x - z). At
zero velocity the whole passive force of the model (MuJoCo's native spring plus the plugin)
must be -(T(x) + h) on the torsion, h - F sat(h / F) on the slider and
-(T(x) + h) N e'(q_w) on the rotor, with x = s + e(q_w).
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import threading

import mujoco
import numpy as np
import pytest

from ur5_hd.arm import Arm
from ur5_hd.errors import ModelError
from ur5_hd.gear import plugin as gear_plugin
from ur5_hd.model import REPO_MODEL, build_model, build_spec, compile_spec, load_model


def _robot(robot, **effects):
    return dataclasses.replace(robot, hd_effects=dataclasses.replace(robot.hd_effects, **effects))


def _eccentricity_only(robot):
    gears = {name: dataclasses.replace(g, transmission_error_input2=0.0)
             for name, g in robot.gears.items()}
    return dataclasses.replace(robot, gears=gears)


EFFECTS = {"full": {}, "no hysteresis": {"hysteresis": False},
           "no transmission error": {"transmission_error": False},
           "seed curve only": {"hysteresis": False, "transmission_error": False}}

#: every effect combination with each spring realisation that needs the plugin (the seed
#: curve in the native mode is MuJoCo's own: no instance), and a transmission error with
#: only its once-per-output-turn term
CASES = [(e, sp) for e in EFFECTS for sp in ("native", "callback")
         if sp == "callback" or e != "seed curve only"] + [("eccentricity only", "native")]


def _case_robot(robot, effects):
    if effects == "eccentricity only":
        return _eccentricity_only(robot)
    return _robot(robot, **EFFECTS[effects])


def _reference_forces(arm, qpos):
    """(n, nv) passive forces at zero velocity from the numpy reference."""
    n = qpos.shape[0]
    out = np.zeros((n, arm.model.nv))
    fx = arm.effects
    for j, dr in enumerate(arm.drives):
        s = qpos[:, arm.spring_qpos[j]]
        q_w = dr.ratio * qpos[:, arm.motor_qpos[j]]
        te = dr.transmission_error
        x = s + te.error(q_w) if fx.transmission_error else s
        t = dr.curve.torque(x)
        if fx.hysteresis:
            el = dr.hysteresis
            h = el.torque(x, qpos[:, arm.slip_qpos[j]])
            F = el.slip_torque
            out[:, arm.slip_dof[j]] = h - np.clip(h, -F, F)
            t = t + h
        out[:, arm.spring_dof[j]] = -t
        if fx.transmission_error:
            out[:, arm.motor_dof[j]] = -t * dr.ratio * te.slope(q_w)
    return out


def _random_qpos(arm, rng, n):
    """n random configurations: motor angles over many wave-generator turns, torsions into
    all three pieces of the curve, sliders sticking and sliding."""
    qpos = np.zeros((n, arm.model.nq))
    phi2 = np.array([c.phi2 for c in arm.curves])
    for j, dr in enumerate(arm.drives):
        qpos[:, arm.motor_qpos[j]] = rng.uniform(-2.0, 2.0, n)
        qpos[:, arm.spring_qpos[j]] = rng.uniform(-2.0, 2.0, n) * phi2[j]
        if arm.effects.hysteresis:
            w = dr.hysteresis.play_width
            qpos[:, arm.slip_qpos[j]] = qpos[:, arm.spring_qpos[j]] + rng.uniform(-3, 3, n) * w
    return qpos


@pytest.mark.parametrize("effects, spring", CASES)
def test_plugin_forces_equal_the_numpy_reference(robot, effects, spring):
    """10^4 random states per combination: every passive force within 1e-12 of the forces'
    scale (the curve's torque there)."""
    rb = _case_robot(robot, effects)
    arm = Arm(build_model(rb, spring=spring), rb)
    assert arm.spring_mode == spring
    m, d = arm.model, arm.data
    assert m.nplugin == 6
    qpos = _random_qpos(arm, np.random.default_rng(7), 10_000)
    got = np.empty((len(qpos), m.nv))
    for k, row in enumerate(qpos):
        d.qpos[:] = row
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        got[k] = d.qfrc_passive
    ref = _reference_forces(arm, qpos)
    scale = np.abs(ref).max(axis=0) + 1.0
    assert (np.abs(got - ref) / scale).max() < 1e-12
    # every term is there: the rotor's share with a transmission error, the slider's dead
    # zone with hysteresis
    if arm.effects.transmission_error:
        assert (np.abs(got[:, arm.motor_dof]) > 0).mean() > 0.99
    if arm.effects.hysteresis:
        sliding = np.abs(got[:, arm.slip_dof]) > 0
        assert 0.2 < sliding.mean() < 0.9


def test_a_seed_model_with_the_native_spring_has_no_instance(seed_robot):
    """Nothing for the plugin to add: the seed model is plain MuJoCo."""
    assert build_model(seed_robot).nplugin == 0
    assert build_model(seed_robot, spring="callback").nplugin == 6


def _open_loop_state(arm):
    arm.set_state(arm.robot.home, torsion=[0, 5e-4, 0, 0, 0, 0])
    arm.set_motor_torque(np.full(6, 0.02))


def test_the_model_file_is_the_robot(robot, seed_robot):
    """models/ur5.xml loaded by MuJoCo alone (the plugin registered) and stepped with plain
    mj_step for 1 s equals the package's own arm to 1e-12, and differs from the seed model
    (the effects are in the file)."""
    arm = Arm(build_model(robot), robot)
    _open_loop_state(arm)
    q0, u = arm.data.qpos.copy(), arm.data.ctrl.copy()
    m = mujoco.MjModel.from_xml_path(str(REPO_MODEL))
    d = mujoco.MjData(m)
    d.qpos[:], d.ctrl[:] = q0, u
    nstep = int(round(1.0 / m.opt.timestep))
    mujoco.mj_step(m, d, nstep)
    arm.step(nstep)
    scale = np.abs(arm.data.qpos).max()
    assert np.abs(d.qpos - arm.data.qpos).max() <= 1e-12 * scale
    seed = Arm(build_model(seed_robot), seed_robot)
    _open_loop_state(seed)
    seed.step(nstep)
    assert np.abs(seed.q - arm.q).max() > 1e-4


def test_two_threads_step_two_data_of_one_model_as_one_after_the_other(robot):
    model = build_model(robot)

    def make(i):
        d = mujoco.MjData(model)
        a = Arm(model, robot, data=d)
        a.set_state(np.full(6, 0.2 * (i + 1)), np.full(6, 1e-3), dq=np.full(6, 0.3))
        a.set_motor_torque(np.full(6, 0.05 * (i + 1)))
        return d

    def run(d):
        for _ in range(50):
            mujoco.mj_step(model, d, 20)

    alone = [make(i) for i in range(2)]
    for d in alone:
        run(d)
    together = [make(i) for i in range(2)]
    threads = [threading.Thread(target=run, args=(d,)) for d in together]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for a, b in zip(alone, together):
        np.testing.assert_array_equal(a.qpos, b.qpos)
        np.testing.assert_array_equal(a.qvel, b.qvel)
    assert not np.array_equal(alone[0].qpos, alone[1].qpos)


def test_copies_of_the_model_and_data_keep_the_gear(robot):
    """A copied model (what the stability gate linearises), a copied mjData and an MjSpec
    round trip of the XML all carry the plugin's forces."""
    import copy

    arm = Arm(build_model(robot), robot)
    _open_loop_state(arm)
    ref = arm.data.qfrc_passive.copy()
    twin = copy.copy(arm.model)
    dt = mujoco.MjData(twin)
    dt.qpos[:] = arm.data.qpos
    mujoco.mj_forward(twin, dt)
    np.testing.assert_array_equal(dt.qfrc_passive, ref)
    dc = copy.copy(arm.data)
    mujoco.mj_forward(arm.model, dc)
    np.testing.assert_array_equal(dc.qfrc_passive, ref)
    spec = mujoco.MjSpec.from_string(build_spec(robot).to_xml())
    mr = spec.compile()
    dr = mujoco.MjData(mr)
    dr.qpos[:] = arm.data.qpos
    mujoco.mj_forward(mr, dr)
    np.testing.assert_allclose(dr.qfrc_passive, ref, rtol=1e-9, atol=1e-9)


def test_no_process_wide_callback_in_a_closed_loop(robot):
    """The closed loop installs nothing in MuJoCo: both callbacks stay None throughout."""
    from ur5_hd.simulation import closed_loop

    arm = Arm(build_model(robot), robot)
    traj, ff, ctl = _pd_controller(arm, 300)
    arm.set_state(traj.q[0], dq=traj.dq[0])
    seen = []

    class Watch:
        def update(self, k):
            seen.append((mujoco.get_mjcb_passive(), mujoco.get_mjcb_control()))

    nsub = int(round(1e-3 / arm.model.opt.timestep))
    loop = closed_loop(arm, ctl, nsub, 10.0, Watch())
    assert loop.failure is None and loop.n == 300 and len(seen) > 10
    assert all(p is None and c is None for p, c in seen)
    assert np.ptp(loop.z[:, arm.motor_qpos], axis=0).min() > 1e-3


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


def _bad_instance_xml(attr: str, value: str) -> str:
    xml = REPO_MODEL.read_text()
    head, rest = xml.split('<instance name="gear2">', 1)
    block, tail = rest.split("</instance>", 1)
    import re

    block = re.sub(rf'<config key="{attr}" value="[^"]*" />',
                   f'<config key="{attr}" value="{value}" />', block)
    return head + '<instance name="gear2">' + block + "</instance>" + tail


@pytest.mark.parametrize("attr, value, allowed", [
    ("K1", "-3", "> 0"), ("hysteresis_loss", "abc", ">= 0"), ("slip", "link3", "hinge"),
    ("curve", "tendon", "native"), ("T2", "1.0", "T1")])
def test_a_bad_attribute_is_one_line_naming_it(tmp_path, attr, value, allowed):
    path = tmp_path / "bad.xml"
    path.write_text(_bad_instance_xml(attr, value))
    with pytest.raises(ModelError) as exc:
        load_model(path)
    msg = str(exc.value)
    assert "\n" not in msg
    assert f"'gear2'" in msg and f"attribute '{attr}'" in msg and value in msg \
        and allowed in msg, msg


def test_an_unknown_attribute_is_one_line_naming_it(tmp_path):
    path = tmp_path / "bad.xml"
    path.write_text(REPO_MODEL.read_text().replace('key="K3"', 'key="K4"', 1))
    with pytest.raises(ModelError, match="K4") as exc:
        load_model(path)
    assert "\n" not in str(exc.value)


def test_without_the_plugin_mujoco_refuses_the_model_and_the_package_registers_it():
    """A process whose `import mujoco` skipped the entry points: MuJoCo alone names the
    missing plugin; ur5_hd.model.load_model registers it and loads the model."""
    code = (
        "import importlib.metadata as md\n"
        "md.entry_points = lambda **kw: []\n"
        "import mujoco\n"
        f"path = {str(REPO_MODEL)!r}\n"
        "try:\n"
        "    mujoco.MjModel.from_xml_path(path)\n"
        "except ValueError as e:\n"
        "    print('refused:', ' '.join(str(e).split()))\n"
        "from ur5_hd.model import load_model\n"
        "print('loaded', load_model(path).nplugin)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert f"refused: XML Error: plugin {gear_plugin.NAME} not found" in r.stdout
    assert "loaded 6" in r.stdout


def test_a_missing_compiler_is_one_clear_line(monkeypatch, tmp_path):
    monkeypatch.setenv("UR5_HD_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", "no-such-cc")
    with pytest.raises(gear_plugin.PluginBuildError) as exc:
        gear_plugin.build()
    msg = str(exc.value)
    assert "no-such-cc" in msg and "\n" not in msg and gear_plugin.NAME in msg


def test_the_plugin_is_registered_by_import_mujoco():
    """The package's `mujoco.plugins` entry point: a fresh process that only imports mujoco
    opens models/ur5.xml."""
    code = ("import mujoco\n"
            f"m = mujoco.MjModel.from_xml_path({str(REPO_MODEL)!r})\n"
            "print(m.nplugin)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "6", r.stderr


def test_compile_errors_are_one_line(robot):
    spec = build_spec(robot)
    spec.plugins[0].config = {**spec.plugins[0].config, "ratio": "0"}
    with pytest.raises(ModelError, match="attribute 'ratio' = '0'"):
        compile_spec(spec)
