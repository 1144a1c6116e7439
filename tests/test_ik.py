"""Inverse kinematics of the desired trajectory (ur5_hd.ik), checked against independent
results: MuJoCo forward kinematics, a closed-form UR5 IK (tests/ur5_analytic_ik.py),
finite differences and the ellipse's analytic velocity."""

from __future__ import annotations

import dataclasses
import math
import os
import re
import typing

import mujoco
import numpy as np
import pytest

from ur5_analytic_ik import forward, inverse, nearest
from ur5_hd import ik
from ur5_hd import trajectory as tr
from ur5_hd.cli import main
from ur5_hd.config import load_scenario
from ur5_hd.errors import TrajectoryError
from ur5_hd.model import build_model

SHORT = ["trajectory.laps=0.25"]


@pytest.fixture(scope="module", autouse=True)
def cache_dir(tmp_path_factory):
    """A private, empty cache for this module."""
    old = os.environ.get("UR5_HD_CACHE")
    path = tmp_path_factory.mktemp("cache")
    os.environ["UR5_HD_CACHE"] = str(path)
    yield path
    if old is None:
        os.environ.pop("UR5_HD_CACHE", None)
    else:
        os.environ["UR5_HD_CACHE"] = old


@pytest.fixture(scope="module")
def default():
    """The default scenario and its trajectory (solved once per module)."""
    sc = load_scenario()
    return sc, ik.solve_trajectory(sc.config, use_cache=False)


@pytest.fixture(scope="module")
def abrupt():
    sc = load_scenario(overrides=["trajectory.start=abrupt"] + SHORT)
    return sc, ik.solve_trajectory(sc.config, use_cache=False)


class Rigid:
    """MuJoCo rigid model: flange pose and Jacobian at q."""

    def __init__(self, robot):
        self.m = build_model(robot, flexible=False)
        self.d = mujoco.MjData(self.m)
        self.site = self.m.site("flange").id

    def pose(self, q):
        self.d.qpos[:] = q
        mujoco.mj_kinematics(self.m, self.d)
        mujoco.mj_comPos(self.m, self.d)
        return self.d.site_xpos[self.site].copy(), self.d.site_xmat[self.site].reshape(3, 3).copy()

    def jacobian(self, q):
        self.pose(q)
        jp, jr = np.zeros((3, 6)), np.zeros((3, 6))
        mujoco.mj_jacSite(self.m, self.d, jp, jr, self.site)
        return np.vstack([jp, jr])


def _angle(r_des, r):
    """Rotation angle between two rotation matrices [rad] (small-angle exact)."""
    e = r_des.T @ r
    return np.linalg.norm([e[2, 1] - e[1, 2], e[0, 2] - e[2, 0], e[1, 0] - e[0, 1]]) / 2


def _fd(x, h):
    """6th-order central first difference (drops 3 samples at each end)."""
    c = np.array([-1 / 60, 3 / 20, -3 / 4, 0.0, 3 / 4, -3 / 20, 1 / 60])
    return sum(c[i] * x[i:len(x) - 6 + i] for i in range(7)) / h


def test_shapes_and_desired_pose(default):
    sc, traj = default
    n = len(traj.t)
    assert n == len(tr.sample_times(sc.config.trajectory))
    for name in ("q", "dq", "ddq", "d3q", "d4q"):
        assert getattr(traj, name).shape == (n, 6)
    assert traj.pos_des.shape == (n, 3) and traj.rot_des.shape == (n, 3, 3)
    np.testing.assert_allclose(traj.pos_des[:, 2], 0.65, rtol=0, atol=0)  # seed: 0.65 m
    np.testing.assert_allclose(traj.rot_des[:, :, 2], np.tile([0, 0, -1.0], (n, 1)), atol=1e-15)


def test_flange_pose_equals_desired_at_every_sample(default):
    sc, traj = default
    rigid = Rigid(sc.robot)
    ep = er = 0.0
    for k in range(len(traj.t)):
        p, r = rigid.pose(traj.q[k])
        ep = max(ep, np.linalg.norm(p - traj.pos_des[k]))
        er = max(er, _angle(traj.rot_des[k], r))
    assert ep < 1e-9 and er < 1e-9


def test_agrees_with_closed_form_ik(default):
    """Hawkins' closed form, branch chosen by proximity: to home at the first sample, then to
    the previous closed-form solution (continuation, independent of mink)."""
    sc, traj = default
    dh = sc.robot.dh
    ref = np.deg2rad(sc.robot.home_deg)
    worst = 0.0
    T = np.eye(4)
    for k in range(len(traj.t)):
        T[:3, :3], T[:3, 3] = traj.rot_des[k], traj.pos_des[k]
        ref = nearest(dh.d, dh.a, dh.alpha, T, ref)
        worst = max(worst, np.abs(ref - traj.q[k]).max())
    assert worst < 1e-8
    # the closed form itself is consistent with the DH chain
    T[:3, :3], T[:3, 3] = traj.rot_des[-1], traj.pos_des[-1]
    for s in inverse(dh.d, dh.a, dh.alpha, T):
        np.testing.assert_allclose(forward(dh.d, dh.a, dh.alpha, s), T, atol=1e-9)


def test_derivatives_match_finite_differences(default):
    sc, traj = default
    h = sc.config.trajectory.sample_period
    chain = [traj.q, traj.dq, traj.ddq, traj.d3q, traj.d4q]
    for lo, hi in zip(chain[:-1], chain[1:]):
        err = np.abs(_fd(lo, h) - hi[3:-3]).max()
        assert err < 1e-6 * np.abs(hi).max(), err


def test_jacobian_times_dq_is_the_ellipse_velocity(default):
    sc, traj = default
    c = sc.config.trajectory
    ph = tr.phase(c, traj.t)
    (a, b) = c.semi_axes
    v_ref = np.column_stack([-a * np.sin(ph.phi), b * np.cos(ph.phi), 0 * ph.phi]) * ph.d1[:, None]
    rigid = Rigid(sc.robot)
    worst = 0.0
    for k in range(0, len(traj.t), 7):
        twist = rigid.jacobian(traj.q[k]) @ traj.dq[k]
        worst = max(worst, np.abs(twist[:3] - v_ref[k]).max(), np.abs(twist[3:]).max())
    assert worst < 1e-9


def test_smooth_start_is_at_rest(default):
    _, traj = default
    np.testing.assert_allclose(traj.dq[0], 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.ddq[0], 0.0, rtol=0, atol=1e-12)
    # jerk and snap start at zero too: the feedforward starts from exactly nothing
    np.testing.assert_allclose(traj.d3q[0], 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.d4q[0], 0.0, rtol=0, atol=1e-12)
    assert np.abs(traj.dq[1500]).max() > 0.1  # ... and moving once at speed


def test_abrupt_start_turns_at_pi_from_the_first_sample(abrupt):
    sc, traj = abrupt
    c = sc.config.trajectory
    (cx, cy), (a, b) = c.center, c.semi_axes
    rigid = Rigid(sc.robot)
    p = np.array([rigid.pose(q)[0] for q in traj.q])
    phi = np.unwrap(np.arctan2((p[:, 1] - cy) / b, (p[:, 0] - cx) / a))
    # seed section 3: pi/1000 rad per 1 ms sample, from the very first sample
    np.testing.assert_allclose(np.diff(phi), np.pi / 1000, rtol=0, atol=1e-8)
    v0 = rigid.jacobian(traj.q[0]) @ traj.dq[0]
    np.testing.assert_allclose(v0[:3], np.pi * np.array([0.0, b, 0.0]), atol=1e-9)


def _perturb(value, tp):
    """A different valid value for a config field."""
    origin = typing.get_origin(tp)
    if origin is typing.Annotated:
        return _perturb(value, typing.get_args(tp)[0])
    if origin is typing.Literal:
        return next(x for x in typing.get_args(tp) if x != value)
    if value is None:
        return (0.0, -90.0, 90.0, -90.0, -90.0, 1.0)
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return value + 2
    if isinstance(value, float):
        return value * 1.01 + 1e-3
    if isinstance(value, tuple):
        return (_perturb(value[0], type(value[0])),) + value[1:]
    if isinstance(value, str):
        return value + "x"
    raise TypeError(tp)


def test_cache_key_changes_with_every_input():
    config = load_scenario().config
    base = ik.cache_key(config)
    keys = {base}
    for section in ("trajectory", "ik"):
        sub = getattr(config, section)
        hints = typing.get_type_hints(type(sub), include_extras=True)
        for f in dataclasses.fields(sub):
            new = dataclasses.replace(sub, **{f.name: _perturb(getattr(sub, f.name),
                                                               hints[f.name])})
            key = ik.cache_key(dataclasses.replace(config, **{section: new}))
            assert key not in keys, f"{section}.{f.name} does not change the cache key"
            keys.add(key)
    robot = config.robot
    dh = robot.dh
    variants = [
        dataclasses.replace(robot, dh=dataclasses.replace(dh, d=(dh.d[0] + 1e-3,) + dh.d[1:])),
        dataclasses.replace(robot, dh=dataclasses.replace(dh, a=(dh.a[0],) + (dh.a[1] - 1e-3,) + dh.a[2:])),
        dataclasses.replace(robot, limits=dataclasses.replace(
            robot.limits, speed_deg_s=(170.0,) + robot.limits.speed_deg_s[1:])),
        dataclasses.replace(robot, limits=dataclasses.replace(
            robot.limits, position_deg=(350.0,) + robot.limits.position_deg[1:])),
        dataclasses.replace(robot, home_deg=(1.0,) + robot.home_deg[1:]),
    ]
    for r in variants:
        key = ik.cache_key(dataclasses.replace(config, robot=r))
        assert key not in keys
        keys.add(key)
    # a periodic reference is cached as its solved laps, whatever its length
    assert ik.cache_key(load_scenario(overrides=["trajectory.laps=3"]).config) == \
        ik.cache_key(load_scenario(overrides=["trajectory.laps=200"]).config)
    # inputs that do not change the trajectory keep the key (link masses, other sections)
    heavier = dataclasses.replace(robot, links=(dataclasses.replace(
        robot.links[0], mass=robot.links[0].mass + 1.0),) + robot.links[1:])
    assert ik.cache_key(dataclasses.replace(config, robot=heavier)) == base


def test_second_solve_reads_the_cache(monkeypatch):
    config = load_scenario(overrides=SHORT).config
    first = ik.solve_trajectory(config)

    def boom(*args, **kwargs):
        raise AssertionError("recomputed although cached")

    monkeypatch.setattr(ik, "solve_full", boom)
    monkeypatch.setattr(ik, "solve_lap", boom)
    second = ik.solve_trajectory(config)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)
    other = load_scenario(overrides=SHORT + ["trajectory.height=0.6"]).config
    with pytest.raises(AssertionError, match="recomputed"):
        ik.solve_trajectory(other)


def test_periodic_runs_of_any_length_share_one_cache_entry(monkeypatch, default):
    """A periodic run's laps are solved once; a longer run reads them, and its solved
    samples are the default run's (solved sample by sample, the same warm starts)."""
    sc, traj = default
    assert ik.lap_layout(sc.config.trajectory) is None
    ik.solve_trajectory(load_scenario(overrides=["trajectory.laps=3"]).config)
    monkeypatch.setattr(ik, "solve_lap", lambda *a, **k: pytest.fail("lap solved again"))
    longer = ik.solve_trajectory(load_scenario(overrides=["trajectory.laps=5"]).config)
    lay = ik.lap_layout(load_scenario(overrides=["trajectory.laps=5"]).config.trajectory)
    n = len(traj.t)
    assert len(longer.t) == n + 3 * lay.length and lay.start + lay.length == n - 1
    for key in ("q", "d4q"):
        np.testing.assert_array_equal(getattr(longer, key)[:n - 1], getattr(traj, key)[:n - 1])


def test_write_and_load(tmp_path, abrupt):
    _, traj = abrupt
    path = ik.write_trajectory(tmp_path / "trajectory.npz", traj)
    with np.load(path) as z:
        assert sorted(z.files) == sorted(["t", "q", "dq", "ddq", "d3q", "d4q", "pos_des",
                                          "rot_des"])
    back = ik.load_trajectory(path)
    for a, b in zip(traj, back):
        np.testing.assert_array_equal(a, b)


def test_cli_writes_trajectory_and_refuses_to_clobber(tmp_path, capsys):
    out = tmp_path / "run"
    args = ["ik", "--quiet", "--out", str(out)] + sum((["--set", s] for s in SHORT), [])
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "peak speed" in text and "residual" in text
    assert (out / "trajectory.npz").exists()
    assert main(args) == 2
    assert "exists" in capsys.readouterr().err
    assert main(args + ["--overwrite"]) == 0


def _error(overrides):
    with pytest.raises(TrajectoryError) as exc:
        ik.solve_trajectory(load_scenario(overrides=overrides).config, use_cache=False)
    return str(exc.value)


def _first_unreachable_time(sc):
    """First sample whose pose has no closed-form IK solution [s]."""
    dh = sc.robot.dh
    path = tr.desired_path(sc.config.trajectory)
    T = np.eye(4)
    T[:3, :3] = path.rot
    for k in range(len(path.t)):
        T[:3, 3] = path.pos[k]
        if len(inverse(dh.d, dh.a, dh.alpha, T)) == 0:
            return path.t[k], path.pos[k]
    return None, None


def test_error_unreachable_first_sample():
    msg = _error(["trajectory.center=[1.5, 0.0]"])
    assert "t = 0.0000 s" in msg and "[1.6500, 0.0000, 0.6500] m" in msg
    assert "residual reached" in msg


def test_error_names_the_first_unreachable_sample_mid_path():
    over = ["trajectory.semi_axes=[0.3, 0.1]", "trajectory.start_phase_deg=90.0",
            "trajectory.start=abrupt", "trajectory.laps=0.5"]
    t_ref, p_ref = _first_unreachable_time(load_scenario(overrides=over))
    assert t_ref is not None and t_ref > 0.1
    msg = _error(over)
    t_msg = float(re.search(r"t = ([0-9.]+) s", msg).group(1))
    assert abs(t_msg - t_ref) < 1.5e-3  # the sample the closed form cannot reach
    assert f"[{p_ref[0]:.4f}, {p_ref[1]:.4f}, {p_ref[2]:.4f}] m" in msg


def test_error_orientation_through_wrist_singularity():
    # tool axis horizontal: the path crosses q5 = 0 (wrist singular)
    msg = _error(["trajectory.orientation_rpy_deg=[90.0, 0.0, 0.0]"] + SHORT)
    assert "singular" in msg and "residual reached" in msg


def test_error_joint_speed_limit(default):
    sc, traj = default
    peak = np.rad2deg(np.abs(traj.dq).max())
    factor = 1.2 * 180.0 / peak  # 20 % above the UR5's 180 deg/s
    msg = _error([f"trajectory.angular_velocity={np.pi * factor}", "trajectory.laps=0.5"])
    assert "180 deg/s" in msg
    speed = float(re.search(r"at ([0-9.]+) deg/s", msg).group(1))
    assert speed == pytest.approx(1.2 * 180.0, rel=2e-3)


def test_error_singularity_reports_smallest_singular_value(default):
    sc, traj = default
    rigid = Rigid(sc.robot)
    smin = min(np.linalg.svd(rigid.jacobian(q), compute_uv=False)[-1] for q in traj.q[::5])
    msg = _error([f"ik.min_singular_value={smin * 1.5}"] + SHORT)
    got = float(re.search(r"along the path ([0-9.]+) m", msg).group(1))
    assert got == pytest.approx(smin, rel=1e-2)


def test_cli_error_writes_nothing(tmp_path, capsys):
    out = tmp_path / "bad"
    assert main(["ik", "--quiet", "--no-cache", "--out", str(out),
                 "--set", "trajectory.center=[1.5, 0.0]"]) == 2
    assert "error:" in capsys.readouterr().err
    assert not out.exists()


def test_error_branch_jump_is_reported(monkeypatch):
    # with a zero jump allowance every warm-started sample counts as a jump: the guard
    # must stop at the second sample and name it
    monkeypatch.setattr(ik, "MAX_JUMP", 0.0)
    msg = _error(["trajectory.start=abrupt"] + SHORT)
    assert "another branch at t = 0.0010 s" in msg


def _fd_weights(offsets, order):
    """Finite-difference weights for the ``order``-th derivative on integer ``offsets``."""
    offsets = np.asarray(offsets, dtype=float)
    vander = np.vander(offsets, increasing=True).T
    rhs = np.zeros(len(offsets))
    rhs[order] = math.factorial(order)
    return np.linalg.solve(vander, rhs)


def test_higher_derivatives_match_closed_form_phase_derivatives(abrupt):
    """At constant phase speed w = pi, d^k q/dt^k = Q^(k)(phi) w^k. Q' = J^-1 p'(phi) is
    evaluated on the closed-form IK (no mink) at phi + j h; its 8th-order central
    differences in phase (h = 0.005 rad) are the reference for the second to fourth phase
    derivatives, and the 10th-order ones measure the reference's own error.

    The package's error bound, derived: mink stops once the flange residual is below
    ik.position_tolerance, so each IK sample of the spectral lap is off by up to
    eps = tol / sigma_min [rad] (sigma_min: smallest singular value of J along the path),
    and so is Q' = J^-1 p' to first order. That noise, spread over the N = ik.spectral_samples
    grid, gives each one-sided Fourier coefficient an error of 2 eps / sqrt(N); the series
    keeps the K harmonics above 10 x the noise floor eps / sqrt(N) (K read off the
    closed-form spectrum of Q'), and differentiating m more times multiplies harmonic k
    by k^m: the error of the (m+1)-th phase derivative is 2 eps / sqrt(N) sqrt(sum k^2m),
    k = 1 .. K."""
    sc, traj = abrupt
    c = sc.config.trajectory
    dh = sc.robot.dh
    rigid = Rigid(sc.robot)
    rot = tr.orientation(c)
    w = c.angular_velocity

    def q_prime(phi, near):
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rot, tr.ellipse_position(c, phi)
        q = nearest(dh.d, dh.a, dh.alpha, T, near)
        twist = np.zeros(6)
        twist[:3] = tr.ellipse_position(c, phi, 1)
        return np.linalg.solve(rigid.jacobian(q), twist), q

    h = 0.005
    stencils = [(off, [_fd_weights(off, k) / h ** k for k in (1, 2, 3)])
                for off in (np.arange(-4, 5), np.arange(-5, 6))]
    worst, ref_err = np.zeros(3), np.zeros(3)
    for k in range(0, len(traj.t), 50):
        phi = tr.phase(c, traj.t[k:k + 1]).phi[0]
        refs = []
        for offsets, weights in stencils:
            dQ = np.array([q_prime(phi + j * h, traj.q[k])[0] for j in offsets])
            refs.append([wt @ dQ for wt in weights])          # phase derivatives 2..4
        for i, got in enumerate((traj.ddq[k], traj.d3q[k], traj.d4q[k])):
            worst[i] = max(worst[i], np.abs(got / w ** (i + 2) - refs[0][i]).max())
            ref_err[i] = max(ref_err[i], np.abs(refs[0][i] - refs[1][i]).max())
    # the bound
    N = sc.config.ik.spectral_samples
    sigma_min = min(np.linalg.svd(rigid.jacobian(q), compute_uv=False)[-1] for q in traj.q)
    eps = sc.config.ik.position_tolerance / sigma_min
    phis = tr.phase(c, traj.t[:1]).phi[0] + 2 * np.pi * np.arange(N) / N
    near, lap = traj.q[0], []
    for phi in phis:
        qp, near = q_prime(phi, near)
        lap.append(qp)
    C = 2 * np.abs(np.fft.rfft(np.array(lap), axis=0) / N).max(axis=1)
    K = int(np.nonzero(C > 10 * eps / np.sqrt(N))[0].max())
    kk = np.arange(1, K + 1, dtype=float)
    bound = np.array([2 * eps / np.sqrt(N) * np.sqrt(np.sum(kk ** (2 * m))) for m in (1, 2, 3)])
    assert 5 < K < N // 2, K
    assert np.all(worst < bound + ref_err), (worst, bound, ref_err)
    assert np.all(ref_err < 0.1 * bound), (ref_err, bound)       # the reference is sharp
