"""Shared fixtures of the test suite.

Numbers that a test compares against are typed in the test from the seed report or the
datasheet (never read back from the config); the fixtures here only build models and
variants of the robot config (friction or gravity switched off) and measure frequencies.

MuJoCo warnings fail the test in which they arrive: MuJoCo reports an unstable or
overfull simulation (NaN/Inf/huge qpos, qvel, qacc or ctrl, a full contact or constraint
buffer, a bad inertia) through ``mju_warning``, prints it and carries on, often after
resetting the data; a test that passes on such a run has not tested the physics. The guard
installs a process-wide ``mju_user_warning`` hook that collects every message and fails
the test at teardown if any arrived. A test that provokes a warning on purpose (a divergence
test) carries ``@pytest.mark.mujoco_warning`` and asserts the message itself through the
``mujoco_warnings`` fixture. A CLI run in a subprocess is outside the hook; there MuJoCo's
own handler prints ``WARNING: ...`` to stderr, which :func:`no_mujoco_warning` checks.

The whole session uses its own cache folder (``UR5_HD_CACHE``, set before ur5_hd is
imported, removed at exit): the user's cache is never read nor written by the tests, and
subprocesses inherit the setting.
"""

from __future__ import annotations

import atexit
import dataclasses
import os
import shutil
import tempfile

SESSION_CACHE = tempfile.mkdtemp(prefix="ur5_hd-test-cache-")
os.environ["UR5_HD_CACHE"] = SESSION_CACHE
atexit.register(shutil.rmtree, SESSION_CACHE, ignore_errors=True)

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from ur5_hd.config import RobotConfig, load_robot  # noqa: E402


pytest_plugins = ["pytester"]

#: MuJoCo warning messages since the last test's teardown (module and session fixtures set
#: up for a test count as that test's)
_MUJOCO_WARNINGS: list[str] = []


def _record_mujoco_warning(message: str) -> None:
    _MUJOCO_WARNINGS.append(message)


mujoco.set_mju_user_warning(_record_mujoco_warning)


@pytest.fixture(autouse=True)
def _fail_on_mujoco_warning(request):
    """Fail the test if MuJoCo warned during it, unless it is marked ``mujoco_warning``."""
    # installed again per test: a nested pytest run (pytester) may have replaced the hook
    mujoco.set_mju_user_warning(_record_mujoco_warning)
    yield
    caught = list(_MUJOCO_WARNINGS)
    _MUJOCO_WARNINGS.clear()
    if caught and request.node.get_closest_marker("mujoco_warning") is None:
        pytest.fail(f"MuJoCo warned {len(caught)} time(s) during this test: "
                    + " | ".join(caught[:5])
                    + " (mark the test @pytest.mark.mujoco_warning if it provokes this on "
                      "purpose, and assert the message)", pytrace=False)


def no_mujoco_warning(res):
    """``res`` (a finished ``subprocess.run`` of the CLI), after checking that MuJoCo did not
    warn in that process (its default handler prints ``WARNING: <message>`` to stderr)."""
    assert "WARNING: " not in res.stderr, res.stderr
    return res


@pytest.fixture
def mujoco_warnings() -> list[str]:
    """The MuJoCo warning messages of this test so far (live list), for tests marked
    ``mujoco_warning`` that provoke one and assert it."""
    return _MUJOCO_WARNINGS


@pytest.fixture(scope="session")
def robot() -> RobotConfig:
    """configs/ur5.yaml, validated."""
    return load_robot()


def robot_variant(robot: RobotConfig, *, viscous: bool = True, coulomb: bool = True,
                  gravity: bool = True, timestep: float | None = None,
                  integrator: str | None = None) -> RobotConfig:
    """``robot`` with friction terms and/or gravity switched off (or another timestep [s] /
    integrator)."""
    f = robot.friction
    fr = dataclasses.replace(
        f, wg_viscous=f.wg_viscous if viscous else 0.0,
        wg_coulomb_plus=f.wg_coulomb_plus if coulomb else 0.0,
        wg_coulomb_minus=f.wg_coulomb_minus if coulomb else 0.0,
        flexspline_coulomb_plus=f.flexspline_coulomb_plus if coulomb else 0.0,
        flexspline_coulomb_minus=f.flexspline_coulomb_minus if coulomb else 0.0)
    ph = dataclasses.replace(robot.physics,
                             gravity=robot.physics.gravity if gravity else (0.0, 0.0, 0.0),
                             timestep=timestep or robot.physics.timestep,
                             integrator=integrator or robot.physics.integrator)
    return dataclasses.replace(robot, friction=fr, physics=ph)


@pytest.fixture(scope="session")
def variant():
    """Factory: ``variant(robot, viscous=False, coulomb=False, gravity=False, ...)``."""
    return robot_variant


def zero_crossing_frequency(x: np.ndarray, dt: float) -> float:
    """Frequency [Hz] of a (near) single-frequency signal sampled every ``dt`` [s]: mean
    period between the first and last upward zero crossing (linear interpolation)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    idx = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if idx.size < 3:
        raise AssertionError(f"only {idx.size} upward zero crossings: signal too short")
    t = (idx + x[idx] / (x[idx] - x[idx + 1])) * dt
    return (idx.size - 1) / (t[-1] - t[0])


def fft_peaks(x: np.ndarray, dt: float, pad: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Hann-windowed, zero-padded amplitude spectrum of ``x``: (frequencies [Hz], |X|)."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = x.size * pad
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n=n))
    return np.fft.rfftfreq(n, dt), spec


def peak_near(freqs: np.ndarray, spec: np.ndarray, f0: float, rel: float = 0.05) -> float:
    """Frequency [Hz] of the largest spectral peak within +-rel of ``f0`` (parabolic
    interpolation of the log amplitude)."""
    sel = np.nonzero(np.abs(freqs - f0) <= rel * f0)[0]
    k = sel[np.argmax(spec[sel])]
    a, b, c = np.log(spec[k - 1:k + 2])
    return freqs[k] + 0.5 * (a - c) / (a - 2 * b + c) * (freqs[1] - freqs[0])


@pytest.fixture(scope="session")
def measure():
    """Frequency measurement helpers (tested in test_harmonic_drive.py on sinusoids)."""
    return type("Measure", (), {"zero_crossing": staticmethod(zero_crossing_frequency),
                                "spectrum": staticmethod(fft_peaks),
                                "peak_near": staticmethod(peak_near)})
