"""The desired workspace trajectory: phase profile and ellipse (ur5_hd.trajectory).

References are independent: finite differences, scipy's Euler-angle rotations and the
closed forms of the ellipse, never numbers printed by the code."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from ur5_hd import trajectory as tr
from ur5_hd.config import load_scenario


@pytest.fixture(scope="module")
def cfg():
    return load_scenario().config.trajectory


def _fd(x: np.ndarray, h: float) -> np.ndarray:
    """6th-order central first difference of samples spaced ``h`` (drops 3 at each end)."""
    c = np.array([-1 / 60, 3 / 20, -3 / 4, 0.0, 3 / 4, -3 / 20, 1 / 60])
    return sum(c[i] * x[i:len(x) - 6 + i] for i in range(7)) / h


def test_smoothstep_is_c4_and_ramps_0_to_1():
    g = tr.SMOOTHSTEP
    assert g(0.0) == 0.0 and g(1.0) == pytest.approx(1.0, abs=1e-14)
    for k in range(1, 5):
        assert g.deriv(k)(0.0) == pytest.approx(0.0, abs=1e-12)
        assert g.deriv(k)(1.0) == pytest.approx(0.0, abs=1e-9)
    u = np.linspace(0, 1, 1001)
    assert np.all(np.diff(g(u)) >= 0)  # monotonic: the phase never runs backwards
    assert tr.SMOOTHSTEP_INTEGRAL(1.0) == pytest.approx(0.5, abs=1e-14)


@pytest.mark.parametrize("direction", ["counterclockwise", "clockwise"])
def test_smooth_phase_derivatives(cfg, direction):
    c = dataclasses.replace(cfg, direction=direction, start="smooth", start_phase_deg=30.0)
    h = 1e-4
    t = np.arange(0, 2 * c.ramp_time, h)
    ph = tr.phase(c, t)
    sign = 1 if direction == "counterclockwise" else -1
    assert ph.phi[0] == pytest.approx(np.deg2rad(30.0), abs=1e-15)
    for d in (ph.d1, ph.d2, ph.d3, ph.d4):
        assert d[0] == pytest.approx(0.0, abs=1e-12)
    # after the ramp: constant angular velocity pi rad/s in the chosen direction
    after = t >= c.ramp_time
    np.testing.assert_allclose(ph.d1[after], sign * np.pi, rtol=0, atol=1e-12)
    # each derivative is the time derivative of the previous one (across the ramp end too)
    chain = [ph.phi, ph.d1, ph.d2, ph.d3, ph.d4]
    for lo, hi in zip(chain[:-1], chain[1:]):
        scale = max(1.0, np.abs(hi).max())
        np.testing.assert_allclose(_fd(lo, h), hi[3:-3], rtol=0, atol=1e-6 * scale)
    # phase gained during the ramp: w T / 2 (mean speed half the final one)
    k = np.searchsorted(t, c.ramp_time)
    assert ph.phi[k] - ph.phi[0] == pytest.approx(sign * np.pi * c.ramp_time / 2, abs=1e-9)


def test_abrupt_phase_is_the_reports_constant_speed(cfg):
    c = dataclasses.replace(cfg, start="abrupt", start_phase_deg=0.0)
    t = tr.sample_times(c)
    ph = tr.phase(c, t)
    # seed section 3: pi/1000 rad per 1 ms sample from the first sample, a lap per 2 s
    np.testing.assert_allclose(np.diff(ph.phi), np.pi / 1000, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ph.d1, np.pi, rtol=0, atol=0)
    assert not ph.d2.any() and not ph.d3.any() and not ph.d4.any()
    assert len(t) == 2 * 2000 + 1 and t[-1] == pytest.approx(4.0)


def test_sampling_is_start_plus_laps(cfg):
    t = tr.sample_times(cfg)
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=0, atol=1e-15)
    # the start followed by two full laps at speed (a lap every 2 s: pi rad/s)
    assert t[0] == 0.0 and t[-1] == pytest.approx(cfg.ramp_time + 2 * 2.0)
    ph = tr.phase(cfg, t)
    assert ph.phi[-1] - ph.phi[0] == pytest.approx(np.pi * cfg.ramp_time / 2 + 4 * np.pi, abs=1e-9)


def test_ellipse_and_its_phase_derivatives(cfg):
    phi = np.linspace(0, 2 * np.pi, 2001)
    p = tr.ellipse_position(cfg, phi)
    (cx, cy), (a, b) = cfg.center, cfg.semi_axes
    np.testing.assert_allclose(((p[:, 0] - cx) / a) ** 2 + ((p[:, 1] - cy) / b) ** 2, 1.0,
                               rtol=0, atol=1e-14)
    np.testing.assert_allclose(p[:, 2], 0.65, rtol=0, atol=0)  # seed: 0.65 m height
    h = phi[1] - phi[0]
    for k in range(4):
        lo, hi = tr.ellipse_position(cfg, phi, k), tr.ellipse_position(cfg, phi, k + 1)
        np.testing.assert_allclose(_fd(lo, h), hi[3:-3], rtol=0, atol=1e-10)


def test_orientation_points_the_tool_down(cfg):
    r = tr.orientation(cfg)
    ref = Rotation.from_euler("xyz", cfg.orientation_rpy_deg, degrees=True).as_matrix()
    np.testing.assert_allclose(r, ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r @ r.T, np.eye(3), rtol=0, atol=1e-15)
    np.testing.assert_allclose(r[:, 2], [0, 0, -1], rtol=0, atol=1e-15)


def test_rpy_convention_matches_scipy_extrinsic_xyz():
    rng = np.random.default_rng(3)
    for _ in range(20):
        rpy = rng.uniform(-np.pi, np.pi, 3)
        np.testing.assert_allclose(tr.rpy_matrix(rpy),
                                   Rotation.from_euler("xyz", rpy).as_matrix(), atol=1e-14)


@pytest.mark.parametrize("override, key", [
    ("trajectory.semi_axes=[-0.1, 0.1]", "trajectory.semi_axes.value[0]"),
    ("trajectory.angular_velocity=0.0", "trajectory.angular_velocity.value"),
    ("trajectory.start=sudden", "trajectory.start"),
    ("trajectory.height={value: 650, unit: mm}", "trajectory.height.unit"),
    ("ik.solver=osqp", "ik.solver"),
    ("ik.spectral_samples=31", "ik.spectral_samples"),
])
def test_bad_config_names_the_key(override, key):
    from ur5_hd.errors import ConfigError

    with pytest.raises(ConfigError) as exc:
        load_scenario(overrides=[override])
    assert exc.value.key == key
