"""The gravity identification of a periodic reference (ur5_hd.identification.gravity
.periodic_prefix): computed over the ramp and first lap and repeated, against the same
computation over every sample of the run."""

from __future__ import annotations

import os

import numpy as np
import pytest

from ur5_hd import ik
from ur5_hd import trajectory as tr
from ur5_hd.config import load_scenario
from ur5_hd.identification import gravity as grav
from ur5_hd.identification import rig


@pytest.fixture(scope="module", autouse=True)
def cache_dir(tmp_path_factory):
    old = os.environ.get("UR5_HD_CACHE")
    os.environ["UR5_HD_CACHE"] = str(tmp_path_factory.mktemp("cache"))
    yield
    if old is None:
        os.environ.pop("UR5_HD_CACHE", None)
    else:
        os.environ["UR5_HD_CACHE"] = old


def _short_holds(overrides):
    return load_scenario(overrides=overrides + ["identification.hold_samples=5",
                                                "identification.hold_time=0.05",
                                                "identification.hold_read_window=0.02"]).config


def test_periodic_gravity_equals_the_computation_over_every_sample():
    config = _short_holds(["trajectory.laps=3.5"])
    traj = ik.solve_trajectory(config)
    res = grav.identify_gravity(config, traj, use_cache=False)
    assert grav.periodic_prefix(rig.at_converged_step(config), traj.t, traj.q) is not None
    full = grav._compute(rig.at_converged_step(config), traj.t, traj.q, True)
    assert res.tau_hold_model.shape == traj.q.shape
    assert np.abs(res.tau_hold_model - full["tau_hold_model"]).max() < 1e-10
    np.testing.assert_array_equal(res.t_measured, full["t_measured"])
    np.testing.assert_array_equal(res.tau_hold_measured, full["tau_hold_measured"])
    np.testing.assert_array_equal(res.q_ref, traj.q)


def test_runs_of_any_length_share_the_experiments(monkeypatch):
    short = _short_holds(["trajectory.laps=2"])
    first = grav.identify_gravity(short, ik.solve_trajectory(short))
    monkeypatch.setattr(grav, "_compute", lambda *a, **k: pytest.fail("held again"))
    longer = _short_holds(["trajectory.laps=6"])
    again = grav.identify_gravity(longer, ik.solve_trajectory(longer))
    np.testing.assert_array_equal(again.tau_hold_measured, first.tau_hold_measured)
    n = len(first.t)
    np.testing.assert_array_equal(again.tau_hold_model[:n], first.tau_hold_model)


@pytest.mark.parametrize("start", ["smooth", "abrupt"])
def test_held_poses_from_the_first_lap_equal_those_from_the_whole_run(start):
    cfg = load_scenario(overrides=[f"trajectory.start={start}",
                                   "trajectory.laps=4"]).config.trajectory
    lay = ik.lap_layout(cfg)
    phi = tr.phase(cfg, tr.sample_times(cfg)).phi
    p = lay.start + lay.length + 1
    for count in (5, 24, 64):
        np.testing.assert_array_equal(grav.measured_indices(phi[:p], count, True),
                                      grav.measured_indices(phi, count))


def test_a_reference_that_does_not_repeat_is_computed_sample_by_sample():
    config = load_scenario(overrides=["trajectory.laps=2.5"]).config
    traj = ik.solve_trajectory(config)
    q = traj.q.copy()
    q[-1, 2] += 1e-9                                    # the last sample leaves the lap
    assert grav.periodic_prefix(config, traj.t, q) is None
    q = traj.q.copy()
    lay = ik.lap_layout(config.trajectory)
    q[lay.start + lay.length:, 0] += 2 * np.pi          # a whole turn is the same pose
    assert grav.periodic_prefix(config, traj.t, q) is not None
