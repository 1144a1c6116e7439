"""A payload on link 6 (``robot.payload``): config validation, ``--set`` creation, and its
physics in the model against an independent Newton-Euler with the payload as a seventh body
fixed in frame 6 (tests/rne_reference.py, the seed's tables typed in test_identification)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from rne_reference import gravity as rne_gravity
from rne_reference import mass_matrix as rne_mass_matrix
from test_identification import DH, G0, LINKS
from ur5_hd.config import load_scenario
from ur5_hd.errors import ConfigError
from ur5_hd.identification import hold_torque_model
from ur5_hd.model import GROUP_LINKS, build_model

# a 3 kg tool: centre of mass off the flange axis, a full (non-diagonal) inertia [kg m^2]
MASS, COM = 3.0, (0.01, -0.02, 0.05)
INERTIA = np.array([[0.012, 0.001, -0.002], [0.001, 0.010, 0.0005], [-0.002, 0.0005, 0.008]])
SETS = [f"robot.payload.mass={MASS}", f"robot.payload.com={list(COM)}",
        f"robot.payload.inertia={INERTIA.tolist()}"]


@pytest.fixture(scope="module")
def robot():
    return load_scenario(None, SETS).config.robot


def _poses(n, seed=3):
    return np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 6))


def test_gravity_with_payload_matches_newton_euler(robot):
    q = _poses(12)
    tau = hold_torque_model(robot, q)
    ref = np.array([rne_gravity(DH, LINKS, qi, (0, 0, -G0), (MASS, COM, INERTIA)) for qi in q])
    assert np.abs(tau - ref).max() < 1e-9
    # and the payload matters: without it the same poses differ by a lot more
    bare = np.array([rne_gravity(DH, LINKS, qi, (0, 0, -G0)) for qi in q])
    assert np.abs(ref - bare).max() > 1.0


def test_stretched_arm_shoulder_torque_grows_by_the_payload_moment(robot):
    """q = 0: a point mass m at the flange, (a2 + a3) from joint 2's axis, adds m g (a2 + a3)
    to the shoulder's holding torque (negative: positive q2 lowers the arm)."""
    point = load_scenario(None, ["robot.payload.mass=3"]).config.robot
    bare = load_scenario().config.robot
    dtau = hold_torque_model(point, np.zeros(6))[0] - hold_torque_model(bare, np.zeros(6))[0]
    assert dtau[1] == pytest.approx(-3.0 * G0 * (0.425 + 0.39225), abs=1e-9)


def test_mass_matrix_with_payload_matches_newton_euler(robot):
    m = build_model(robot, flexible=False)
    d = mujoco.MjData(m)
    M = np.empty((6, 6))
    for q in _poses(4, seed=8):
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        ref = rne_mass_matrix(DH, LINKS, q, (MASS, COM, INERTIA))
        np.testing.assert_allclose(M, ref, rtol=0, atol=1e-10)


def test_flexible_model_carries_the_payload_and_draws_it(robot):
    for flexible in (True, False):
        m = build_model(robot, flexible=flexible)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "payload")
        assert m.body_parentid[b] == mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link6")
        assert m.body_mass[b] == MASS
        assert m.body_subtreemass[0] == pytest.approx(sum(x[0] for x in LINKS) + MASS, abs=1e-9)
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "payload_marker")
        assert m.geom_bodyid[g] == b and m.geom_group[g] == GROUP_LINKS
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "flange")
        R = d.site_xmat[site].reshape(3, 3)
        np.testing.assert_allclose(d.geom_xpos[g], d.site_xpos[site] + R @ COM, atol=1e-12)
        np.testing.assert_allclose(d.xipos[b], d.site_xpos[site] + R @ COM, atol=1e-12)


def test_no_payload_by_default_and_set_adds_a_point_mass():
    assert load_scenario().config.robot.payload is None
    p = load_scenario(None, ["robot.payload.mass=3", "robot.payload.com=[0, 0, 0.05]"]).config.robot.payload
    assert (p.mass, p.com) == (3.0, (0.0, 0.0, 0.05))
    assert np.array(p.inertia).tolist() == np.zeros((3, 3)).tolist()
    m = build_model(load_scenario(None, ["robot.payload.mass=0"]).config.robot)
    assert m.body_subtreemass[0] == pytest.approx(sum(x[0] for x in LINKS), abs=1e-9)


@pytest.mark.parametrize("item, key", [
    ("robot.payload.mass=-1", "robot.payload.mass.value"),
    ("robot.payload.inertia=[[1, 0, 0], [0, 1, 0], [0, 0, 3]]", "robot.payload.inertia.value"),
    ("robot.payload.inertia=[[1, 0.1, 0], [0, 1, 0], [0, 0, 1]]", "robot.payload.inertia.value"),
    ("robot.payload.inertia=[[-1, 0, 0], [0, 1, 0], [0, 0, 1]]", "robot.payload.inertia.value"),
    ("robot.payload.com=[0, 0]", "robot.payload.com.value"),
])
def test_bad_payload_is_a_config_error_naming_the_key(item, key):
    with pytest.raises(ConfigError) as exc:
        load_scenario(None, ["robot.payload.mass=1", item] if "mass" not in item else [item])
    assert exc.value.key == key
    assert "--set" in str(exc.value)
