"""The gears' datasheet experiments on the simulated drive: the torsional-stiffness loop
(input locked, torque at the output) and the transmission error (output unloaded, one
output turn). The numbers compared against are the datasheet's, typed in below
(Harmonic Drive AG doc. 1019645, docs/references.md), and closed forms of the read-back on
constructed loops; never the package's own constants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ur5_hd.cli import main
from ur5_hd.config import load_scenario
from ur5_hd.identification import stiffness as st
from ur5_hd.identification import transmission as tr

ARCMIN = np.pi / (180 * 60)                                     # [rad]
# ---- datasheet, typed in (Table 22.1, Tables 13.1 / 11.1, Table 21) ----------------------
K_DATASHEET = {"hfus20": (1.6e4, 2.5e4, 2.9e4), "hfus14": (4.7e3, 6.1e3, 7.1e3)}  # [Nm/rad]
T12 = {"hfus20": (7.0, 25.0), "hfus14": (2.0, 6.9)}             # T1, T2 [Nm]
TN = {"hfus20": 40.0, "hfus14": 7.8}                            # rated torque [Nm]
TR = {"hfus20": 82.0, "hfus14": 28.0}                           # repeated peak torque [Nm]
LOST_MOTION_AT = 0.04                                           # +-4 % of TN
HYSTERESIS_BOUND = 1.0 * ARCMIN                                 # < 1 arcmin (both sizes)
LOST_MOTION_BOUND = 1.0 * ARCMIN                                # < 1 arcmin (both sizes)
TE_BOUND = {"hfus20": 1.0 * ARCMIN, "hfus14": 1.5 * ARCMIN}     # transmission accuracy
N = 100.0


@pytest.fixture(scope="module")
def seed_config():
    """The report's (seed) gear: lossless flexspline, no transmission error."""
    return load_scenario(overrides=["robot.fidelity=seed"]).config


@pytest.fixture(scope="module")
def seed_stiffness(seed_config):
    return st.identify_stiffness(seed_config, use_cache=False)


@pytest.fixture(scope="module")
def seed_transmission(seed_config):
    return tr.identify_transmission(seed_config, use_cache=False)


# ---- read-back on constructed loops (closed forms) --------------------------------------

def _datasheet_torsion(T, K, T1, T2):
    """phi(T) of the datasheet (Eq. 35.x), written here from the typed numbers."""
    K1, K2, K3 = K
    a = np.abs(T)
    phi1, phi2 = T1 / K1, T1 / K1 + (T2 - T1) / K2
    phi = np.where(a <= T1, a / K1, np.where(a <= T2, phi1 + (a - T1) / K2,
                                             phi2 + (a - T2) / K3))
    return np.sign(T) * phi


def _constructed_loop(key, peak, h, n=6000):
    """A loop 0 -> +peak -> -peak -> +peak on the datasheet curve whose unloading branch
    is shifted by +h/2 and loading branch by -h/2 once the first peak is passed (width h
    everywhere, a parallelogram hysteresis), and the virgin curve unshifted."""
    x = np.linspace(0, 1, n)
    u = x**3 * (10 - 15 * x + 6 * x**2)
    T = peak * np.sin(2.5 * np.pi * u)
    phi = _datasheet_torsion(T, K_DATASHEET[key], *T12[key])
    rate = np.gradient(T)
    first = np.argmax(T[: n // 2])
    shift = np.where(np.arange(n) <= first, 0.0, np.where(rate < 0, h / 2, -h / 2))
    return st.Loop(x, T, phi + shift)


@pytest.mark.parametrize("key", ["hfus20", "hfus14"])
def test_read_back_of_a_constructed_loop(key):
    """On a loop built from the datasheet curve with a known width h, the read-back gives
    K1/K2/K3 (centre line), the width at zero torque and lost motion 2 TL / K1 + h."""
    h = 0.4 * ARCMIN
    peak = st.Loop(*_constructed_loop(key, TR[key], h))
    rated = st.Loop(*_constructed_loop(key, TN[key], h))
    TL = LOST_MOTION_AT * TN[key]
    r = st.read_back(peak, rated, *T12[key], TL)
    np.testing.assert_allclose(r.K, K_DATASHEET[key], rtol=1e-6)
    assert abs(r.hysteresis_loss - h) < 1e-6 * h
    lm = 2 * TL / K_DATASHEET[key][0] + h
    assert abs(r.lost_motion - lm) < 1e-6 * lm


def _maxwell_slip_loop(key, T_path, k, F):
    """Torsion along a torque path T_path [Nm] of the datasheet curve in parallel with one
    Maxwell-slip element (spring k [Nm/rad] in series with a slider of torque F [Nm]),
    solved sample by sample: while the slider sticks at z, T = phi^-1(x) + k (x - z);
    once |k (x - z)| would exceed F it slides and T = phi^-1(x) +- F."""
    K1, K2, K3 = K_DATASHEET[key]
    T1, T2 = T12[key]
    grid = np.linspace(-0.02, 0.02, 400001)                   # torsion grid [rad]
    curve = np.interp(grid, _datasheet_torsion(np.linspace(-500, 500, 200001), (K1, K2, K3),
                                               T1, T2), np.linspace(-500, 500, 200001))
    z, out = 0.0, []
    for T in T_path:
        stick = curve + k * (grid - z)                        # increasing in x
        x = float(np.interp(T, stick, grid))
        if abs(k * (x - z)) > F:
            h = F if x > z else -F
            x = float(np.interp(T - h, curve, grid))
            z = x - h / k
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize("key", ["hfus20", "hfus14"])
def test_read_back_of_a_maxwell_slip_loop(key):
    """A loop of the datasheet curve with a Maxwell-slip element (stiffness K1/4, slip
    torque F = K1 h/2 for a loss h = 0.4 arcmin), solved here on its own: the read-back
    gives K1/K2/K3 within 0.2 %, the loss 2 F/K1 = h and the lost motion 2 (TL + F)/K1 (the
    slider slides on both branches at zero torque and at +-TL), to the torsion grid."""
    h = 0.4 * ARCMIN
    K1 = K_DATASHEET[key][0]
    k, F = K1 / 4, K1 * h / 2
    TL = LOST_MOTION_AT * TN[key]
    loops = []
    for peak, dw in ((TR[key], ()), (TN[key], (0.0, TL))):
        T = st.loop_torque(peak, 2.0, 1e-3, dw, 0.01)
        loops.append(st.Loop(np.arange(len(T)) * 1e-3, T, _maxwell_slip_loop(key, T, k, F)))
    r = st.read_back(*loops, *T12[key], TL)
    np.testing.assert_allclose(r.K, K_DATASHEET[key], rtol=2e-3)
    assert r.hysteresis_loss == pytest.approx(2 * F / K1, abs=2e-7)
    assert r.lost_motion == pytest.approx(2 * (TL + F) / K1, abs=2e-7)


def test_loop_profile_is_zero_up_down_up_in_time_order():
    """0 -> +T -> -T -> +T, monotone between the turning points, at rest (a repeated
    sample) at each dwell torque on both closed branches."""
    T = st.loop_torque(10.0, 2.0, 1e-3, dwell_torques=(0.0, 0.4), dwell=0.01)
    assert T[0] == 0.0
    i1 = int(np.argmax(T[: len(T) // 2]))
    i2 = i1 + int(np.argmin(T[i1:]))
    assert np.isclose(T[i1], 10.0) and np.isclose(T[i2], -10.0) and np.isclose(T[-1], 10.0)
    d = np.diff(T)
    assert (d[:i1] >= 0).all() and (d[i1:i2] <= 0).all() and (d[i2:] >= 0).all()
    for lo, hi, levels in ((i1, i2, (0.4, 0.0)), (i2, len(T), (-0.4, 0.0))):
        for level in levels:
            assert np.sum(np.isclose(T[lo:hi], level, rtol=0, atol=1e-12)) >= 10, level
    # without dwells the unloading branch at +x and the loading branch at +x pass at the
    # same torque rate (the profile is symmetric: a damping torque cancels in the centre line)
    T = st.loop_torque(10.0, 2.0, 1e-3)
    i1 = int(np.argmax(T[: len(T) // 2]))
    i2 = i1 + int(np.argmin(T[i1:]))
    for x in (1.0, 5.0, 9.0):
        k_down = i1 + int(np.argmin(np.abs(T[i1:i2] - x)))
        k_up = i2 + int(np.argmin(np.abs(T[i2:] - x)))
        assert abs(abs(T[k_down + 1] - T[k_down - 1]) - abs(T[k_up + 1] - T[k_up - 1])) \
            < 0.02 * abs(T[k_up + 1] - T[k_up - 1])


# ---- the seed's lossless gear on the rig --------------------------------------------------

@pytest.mark.parametrize("key", ["hfus20", "hfus14"])
def test_seed_loop_gives_the_datasheet_stiffness_back(seed_stiffness, key):
    """K1/K2/K3 read back from the seed's loop to 1e-5 (the rig's output damper keeps the
    output from ringing after the curve's corners; what is left is the quasi-static lag)."""
    np.testing.assert_allclose(seed_stiffness[f"K_{key}"], K_DATASHEET[key], rtol=1e-5)
    # the loops reach +-TR and +-TN (to the sampling of the turning point; the last sample
    # is the final peak)
    peak, rated = st.loops_of(seed_stiffness, key)
    assert np.isclose(peak.torque[-1], TR[key], rtol=1e-6)
    assert np.isclose(peak.torque.min(), -TR[key], rtol=1e-4)
    assert np.isclose(rated.torque[-1], TN[key], rtol=1e-6)


@pytest.mark.parametrize("key", ["hfus20", "hfus14"])
def test_seed_loop_has_no_hysteresis(seed_stiffness, key):
    """A lossless curve: the two branches meet at zero torque (read at the dwell) and the
    lost motion is the K1 line's 2 TL / K1."""
    assert abs(float(seed_stiffness[f"hysteresis_loss_{key}"])) < 1e-12
    TL = LOST_MOTION_AT * TN[key]
    assert float(seed_stiffness[f"lost_motion_torque_{key}"]) == pytest.approx(TL, rel=1e-12)
    lm = 2 * TL / K_DATASHEET[key][0]
    assert float(seed_stiffness[f"lost_motion_{key}"]) == pytest.approx(lm, rel=1e-6)
    assert lm < LOST_MOTION_BOUND


def test_locked_input_stays_put(seed_config):
    """The locked wave generator moves < 1e-9 rad under TR (the lock's softness), far
    below the torsion read."""
    robot = seed_config.robot
    arm = st.stiffness_rig(robot, "HFUS-20", seed_config.identification.stiffness_output_inertia)
    torque = st.loop_torque(TR["hfus20"], 0.2, 1e-3)
    theta = []
    import mujoco

    m, d = arm.model, arm.data
    act = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, "output_torque")
    arm.set_state(np.zeros(1))
    for k in range(len(torque) - 1):
        d.ctrl[act] = (torque[k + 1] - torque[k]) / 1e-3
        arm.step(20)
        theta.append(d.qpos[arm.motor_qpos[0]])
    assert np.abs(theta).max() < 1e-9
    assert abs(d.act[m.actuator_actadr[act]] - torque[-1]) < 1e-9 * TR["hfus20"]


def test_slower_loop_changes_the_read_back_little(seed_config):
    """Quasi-static: the loop at half the rate reads K back within 1e-5 of the default's."""
    slow = dataclasses.replace(seed_config, identification=dataclasses.replace(
        seed_config.identification,
        stiffness_loop_time=2 * seed_config.identification.stiffness_loop_time))
    a = st.identify_stiffness(seed_config, use_cache=False)
    b = st.identify_stiffness(slow, use_cache=False)
    for key in ("hfus20", "hfus14"):
        np.testing.assert_allclose(a[f"K_{key}"], b[f"K_{key}"], rtol=1e-5)


@pytest.mark.parametrize("key", ["hfus20", "hfus14"])
def test_seed_transmission_error_is_nil(seed_transmission, key):
    """The seed's gear output is q_w / N exactly: the unloaded turn's error is the output's
    inertial torsion J ddq / K1 only (< 1e-6 arcmin here), and the table spans one output
    turn, increasing."""
    qw = seed_transmission[f"motor_angle_{key}"]
    assert (np.diff(qw) > 0).all()
    span = qw[-1] - qw[0]
    step = np.diff(qw).max()
    assert 2 * np.pi * N - step <= span < 2 * np.pi * N
    p = float(seed_transmission[f"peak_to_peak_{key}"])
    e = seed_transmission[f"error_{key}"]
    assert p == pytest.approx(e.max() - e.min(), rel=1e-12)
    assert p < 1e-3 * TE_BOUND[key]


@pytest.fixture(scope="module")
def full_config():
    """The default gear (robot.fidelity: full): damping, hysteresis, transmission error."""
    return load_scenario(overrides=["robot.fidelity=full"]).config


@pytest.mark.parametrize("key", ["hfus20", "hfus14"])
def test_full_gear_meets_the_datasheet(full_config, key):
    """The full gear measured as the datasheet measures it: K1/K2/K3 within 2 % of the
    datasheet, a hysteresis loss (> 0) and a lost motion within their < 1 arcmin, the
    transmission error's peak-to-peak (> 0) within its < 1 / < 1.5 arcmin."""
    a = st.identify_stiffness(full_config, use_cache=False) if key == "hfus20" else \
        st.identify_stiffness(full_config)
    np.testing.assert_allclose(a[f"K_{key}"], K_DATASHEET[key], rtol=2e-2)
    h = float(a[f"hysteresis_loss_{key}"])
    assert 0.0 < h < HYSTERESIS_BOUND
    lm = float(a[f"lost_motion_{key}"])
    assert 2 * LOST_MOTION_AT * TN[key] / K_DATASHEET[key][0] < lm < LOST_MOTION_BOUND
    b = tr.identify_transmission(full_config)
    p = float(b[f"peak_to_peak_{key}"])
    assert 0.1 * TE_BOUND[key] < p < TE_BOUND[key]


def test_error_map_interpolates_a_periodic_table():
    """A table of e = a sin(2 q_w) + b cos(q_w / N) over one output turn (start anywhere):
    the map reproduces e and de/dq_w between the samples and across the period."""
    a, b = 1e-4, 3e-5
    qw = np.linspace(-np.pi * N, np.pi * N, 40001)[:-1] + 0.3
    e = a * np.sin(2 * qw) + b * np.cos(qw / N) + 7e-5               # offset: removed
    mp = tr.error_map(qw, e, N)
    x = np.random.default_rng(0).uniform(-5 * np.pi * N, 5 * np.pi * N, 500)
    np.testing.assert_allclose(mp(x), a * np.sin(2 * x) + b * np.cos(x / N), atol=2e-3 * a)
    np.testing.assert_allclose(mp(x, 1), 2 * a * np.cos(2 * x) - b / N * np.sin(x / N),
                               atol=2e-3 * 2 * a)


def test_cache_keys_cover_the_experiments_inputs(seed_config):
    base_s, base_t = st.cache_key(seed_config), tr.cache_key(seed_config)
    ident = seed_config.identification
    for name in st.KEY_FIELDS + tr.KEY_FIELDS:
        changed = dataclasses.replace(seed_config, identification=dataclasses.replace(
            ident, **{name: getattr(ident, name) * 1.1}))
        assert (st.cache_key(changed) != base_s) == (name in st.KEY_FIELDS), name
        assert (tr.cache_key(changed) != base_t) == (name in tr.KEY_FIELDS), name


@pytest.mark.parametrize("experiment,files", [
    ("stiffness", ("stiffness.npz", "stiffness.png")),
    ("transmission", ("transmission.npz", "transmission.png"))])
def test_cli_identify_gear_experiments(tmp_path, capsys, experiment, files):
    out = tmp_path / "id"
    args = ["identify", experiment, "--out", str(out), "--quiet"]
    assert main(args) == 0
    for f in files:
        assert (out / f).is_file()
    text = capsys.readouterr().out
    assert "HFUS-20" in text and "HFUS-14" in text
    with np.load(out / files[0]) as z:
        keys = set(z.files)
    if experiment == "stiffness":
        for k in ("hfus20", "hfus14"):
            assert {f"torque_{k}", f"torsion_{k}", f"torque_rated_{k}", f"torsion_rated_{k}",
                    f"K_{k}", f"hysteresis_loss_{k}", f"lost_motion_{k}"} <= keys
    else:
        for k in ("hfus20", "hfus14"):
            assert {f"motor_angle_{k}", f"error_{k}"} <= keys
    assert main(args) == 2                          # exists, no --overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main(args + ["--overwrite"]) == 0


def test_bad_experiment_settings_name_the_key():
    from ur5_hd.errors import ConfigError

    with pytest.raises(ConfigError, match="lost_motion_torque"):
        load_scenario(overrides=["identification.lost_motion_torque=1.5"])
    with pytest.raises(ConfigError, match="stiffness_loop_time"):
        load_scenario(overrides=["identification.stiffness_loop_time=0"])
