"""Frequency responses of every joint, measured on the full flexible arm, next to the
report's 4-state model, and the sampled loop's margins (``ur5-hd analyze frequency``).

Experiment (per joint k, at a pose of the reference, by default its start):

* **others rigid**: a copy of the flexible model in which every other joint's motor and
  spring coordinates carry an armature of :data:`LOCK_ARMATURE` (their link and motor
  angles stay fixed: joint k's link feels ``M_kk - m_ko (M_oo + A)^-1 m_ok`` = M_kk to
  ~1e-8 relative), gravity off (the 4-state model has no gravity stiffness and the joint
  stays at zero torsion, inside K1) and the Coulomb friction off (frictionloss and the
  constant offset: the 4-state model has only the viscous B_mw, which stays);
* **coupled**: the flexible model with the same gravity and friction settings, joint k
  excited open loop and the other five joints held at the pose by their LQR feedback (exact
  states, no delay, 1 kHz zero-order hold, the run's weights).

The motor torque of joint k is a periodic multisine (period :data:`PERIOD` s, lines on its
1 / PERIOD grid: a logarithmic set from 1 Hz to 2 kHz plus dense bands around every joint's
model resonance and anti-resonance; Schroeder phases), updated every physics step, equal
amplitude per line, scaled so that the 4-state model's torsion stays below 30 % of phi1 = T1
/ K1 even if every line added up in phase. The arm starts on the model's periodic
steady state (the spring modes have almost no damping: joint 6's decays in ~30 s), settles
for :data:`SETTLE` s, and two periods are Fourier-analysed under a Hann window: ``H = Y / U`` at each line, with
the input's zero-order hold over a physics step divided out (its half-step delay and sinc
droop) and the output sampled after each step.

Model: section 5's A, B with J_i = M_kk at the pose; ``H_motor = q_w / tau_w``, ``H_link =
q / tau_w`` from ``control.ss`` (python-control). Resonance f_r: where Re(1 / H_link) changes
sign (the undamped two-mass frequency sqrt(k (1/J + 1/(N^2 J_mw))) for the model);
anti-resonance f_a: where Re(H_motor / H_link) does (sqrt(k / J)); on the measured lines by
linear interpolation (the peaks themselves are far narrower than the line spacing: joint 6's
damping ratio is 6e-6).

Margins: the sampled loop of each joint broken at the plant input, L(z) = K_law(z) P(z), P
the ZOH 4-state model with J_i = M_kk, the law the run's (gain, estimator, delay): gain and
phase margin from ``control.stability_margins`` on the discrete loop, sensitivity peak
max |1 / (1 + L)| on the unit circle.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple

import mujoco
import numpy as np

from ur5_hd.config import N_JOINTS

#: Armature [kg m^2] that holds a joint's motor and spring coordinates fixed
LOCK_ARMATURE = 1e9
#: Multisine period [s] (line spacing 1 / PERIOD = 0.25 Hz)
PERIOD = 4.0
#: Settling time before the analysed periods [s]; periods analysed (Hann window)
SETTLE = 1.0
WINDOW_PERIODS = 2
#: Excitation band [Hz]
F_MIN, F_MAX = 1.0, 2000.0
#: Lines of the logarithmic grid; lines per dense band; dense band half-width [1]
N_LOG, N_DENSE, BAND = 80, 41, 0.15
#: Half-width [Hz] around each model resonance / anti-resonance where every line is used
FINE_HZ = 3.0
#: Largest torsion the excitation may cause by the model, as a fraction of phi1
TORSION_FRACTION = 0.3
#: Phase crossings of the loop below this frequency [Hz] are the rigid-body mode's (ignored)
MARGIN_MIN_HZ = 0.5


class JointResponse(NamedTuple):
    """Measured response of one joint at the lines.

    Attributes:
        H_motor, H_link: (n,) complex q_w / tau_w and q / tau_w [rad/Nm].
        max_torsion: largest |s| of the joint during the analysed period [rad].
    """

    H_motor: np.ndarray
    H_link: np.ndarray
    max_torsion: float


# ---- the model -------------------------------------------------------------------------

def model_response(model, freq_hz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Section 5's ``q_w / tau_w`` and ``q / tau_w`` [rad/Nm] of a
    :class:`~ur5_hd.control.linear_model.JointModel` at ``freq_hz`` (python-control)."""
    import control

    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    sys_ = control.ss(model.A, model.B_u, C, np.zeros((2, 1)))
    H = sys_(2j * np.pi * np.asarray(freq_hz, float))          # (2, 1, n)
    return np.asarray(H[0, 0]), np.asarray(H[1, 0])


def model_frequencies(model) -> tuple[float, float]:
    """Undamped resonance and anti-resonance of the 4-state model [Hz]:
    sqrt(k (1/J + 1/(N^2 J_mw))) / 2 pi and sqrt(k / J) / 2 pi."""
    k, N, Jm, J = model.k_f, model.N, model.J_mw, model.J
    return (float(np.sqrt(k * (1 / J + 1 / (N**2 * Jm))) / (2 * np.pi)),
            float(np.sqrt(k / J) / (2 * np.pi)))


def crossing(freq: np.ndarray, values: np.ndarray, near: float) -> float:
    """Frequency [Hz] where the real ``values`` change sign, the crossing closest to
    ``near`` [Hz], by linear interpolation between lines (nan if none)."""
    v = np.asarray(values, float)
    idx = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)
    if not idx.size:
        return float("nan")
    f = freq[idx] - v[idx] * (freq[idx + 1] - freq[idx]) / (v[idx + 1] - v[idx])
    return float(f[np.argmin(np.abs(f - near))])


def resonances(freq, H_motor, H_link, f_r: float, f_a: float) -> tuple[float, float]:
    """Resonance and anti-resonance [Hz] nearest the model's ``f_r``, ``f_a`` [Hz]: where
    Re(1 / H_link) and Re(H_motor / H_link) change sign. For the 4-state model 1 / H_link =
    N D(s) / k and H_motor / H_link = N (J s^2 + k) / k are polynomials, smooth across the
    lines, with real parts zero exactly at the undamped two-mass frequency and at
    sqrt(k / J)."""
    with np.errstate(invalid="ignore", divide="ignore"):   # nan: an experiment not run
        return (crossing(freq, (1.0 / H_link).real, f_r),
                crossing(freq, (H_motor / H_link).real, f_a))


# ---- the excitation --------------------------------------------------------------------

def lines(models) -> np.ndarray:
    """Indices k of the multisine lines f = k / PERIOD: a log grid over [F_MIN, F_MAX] and
    dense bands (+-BAND) around every model's resonance and anti-resonance."""
    grid = set(np.unique(np.round(np.geomspace(F_MIN, F_MAX, N_LOG) * PERIOD)).astype(int))
    for m in models:
        for f in model_frequencies(m):
            band = np.linspace(f * (1 - BAND), f * (1 + BAND), N_DENSE) * PERIOD
            grid |= set(np.unique(np.round(band)).astype(int))
            # every grid line within FINE_HZ: the wrist's resonance and anti-resonance lie
            # 0.6 Hz apart (its rotor inertia N^2 J_mw dwarfs link 6's)
            c = int(round(f * PERIOD))
            w = int(np.ceil(FINE_HZ * PERIOD))
            grid |= set(range(c - w, c + w + 1))
    return np.array(sorted(k for k in grid if 1 <= k <= F_MAX * PERIOD * 1.2))


def multisine(idx: np.ndarray, amplitude: float, dt: float) -> np.ndarray:
    """One period (PERIOD / dt samples) of sum_j amplitude cos(2 pi f_j t + phi_j), Schroeder
    phases phi_j = -pi j (j - 1) / n (low crest factor) [Nm]."""
    m = int(round(PERIOD / dt))
    n = idx.size
    j = np.arange(1, n + 1)
    spec = np.zeros(m // 2 + 1, complex)
    spec[idx] = amplitude * m / 2 * np.exp(-1j * np.pi * j * (j - 1) / n)
    return np.fft.irfft(spec, n=m)


def _phasors(idx, amplitude):
    n = idx.size
    j = np.arange(1, n + 1)
    return amplitude * np.exp(-1j * np.pi * j * (j - 1) / n)


# ---- the experiment --------------------------------------------------------------------

def test_model(arm, joint: int, rigid_others: bool) -> mujoco.MjModel:
    """Copy of the arm's model for the experiment on ``joint`` (0-based): gravity off,
    Coulomb friction off; the other joints locked (``rigid_others``)."""
    import copy

    m = copy.deepcopy(arm.model)
    m.opt.gravity[:] = 0.0
    m.dof_frictionloss[:] = 0.0
    for i in range(m.nu):
        name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or ""
        if name.startswith("coulomb_offset"):
            m.actuator_biasprm[i, :] = 0.0
    if rigid_others:
        for i in range(N_JOINTS):
            if i != joint:
                m.dof_armature[arm.motor_dof[i]] += LOCK_ARMATURE
                m.dof_armature[arm.spring_dof[i]] += LOCK_ARMATURE
    return m


def measure_joint(arm, joint: int, pose: np.ndarray, model, freq: np.ndarray,
                  idx: np.ndarray, amplitude: float, *, K=None, nsub: int = 20,
                  progress=None) -> JointResponse:
    """Excite ``joint`` at ``pose`` [rad] and return its measured response at the lines.

    Args:
        arm: The flexible :class:`~ur5_hd.arm.Arm` (layout; its model is copied).
        model: The joint's 4-state model (the periodic start state is its steady state).
        freq: (n,) line frequencies [Hz]; idx: their indices k (f = k / PERIOD).
        amplitude: Torque per line [Nm, motor side].
        K: None: other joints locked; else (6, >=4) gains: the other joints under their
            feedback u = -K x (exact states, held over ``nsub`` steps), others not locked.
    """
    from ur5_hd.arm import Arm
    from ur5_hd.control.lqr import measurement_matrix

    mm = test_model(arm, joint, rigid_others=K is None)
    a = Arm(mm, arm.robot)
    dt = mm.opt.timestep
    one = multisine(idx, amplitude, dt)
    m_per = one.size * WINDOW_PERIODS                 # analysed samples
    n_settle = int(round(SETTLE / dt))
    u_seq = np.tile(one, int(np.ceil((n_settle + m_per) / one.size)) + 1)
    # periodic steady state of the 4-state model at t = 0: x0 = Re sum_j X_j
    w = 2 * np.pi * freq
    U = _phasors(idx, amplitude)
    X = np.array([np.linalg.solve(1j * wj * np.eye(4) - model.A, model.B_u[:, 0] * uj)
                  for wj, uj in zip(w, U)])
    x0 = X.real.sum(axis=0)                    # [q_w, dq_w, q, dq] about the pose
    N = model.N
    q0 = np.array(pose, float)
    s0 = np.zeros(N_JOINTS)
    dq0, dqw0 = np.zeros(N_JOINTS), np.zeros(N_JOINTS)
    q0[joint] += x0[2]
    s0[joint] = x0[0] / N - x0[2]
    dq0[joint] = x0[3]
    dqw0[joint] = x0[1]
    a.set_state(q0, s0, dq0, dqw0)
    d = a.data
    act = int(a.actuator[joint])
    mq, sq = int(a.motor_qpos[joint]), int(a.spring_qpos[joint])
    total = n_settle + m_per
    y_w = np.empty(m_per)
    y_q = np.empty(m_per)
    smax = 0.0
    others = [i for i in range(N_JOINTS) if i != joint]
    if K is not None:
        C = measurement_matrix(a)[:, :, :mm.nq + mm.nv]
        Kc = np.einsum("ij,ijk->ik", np.asarray(K, float)[:, :4], C)
        Kc[joint] = 0.0
        x_ref = np.concatenate([d.qpos, d.qvel]).copy()
        x_ref[mm.nq:] = 0.0
        x_ref[a.motor_qpos[joint]] = x_ref[a.spring_qpos[joint]] = 0.0   # joint k not fed back
        u_fb = np.zeros(N_JOINTS)
        z = np.empty(mm.nq + mm.nv)
    every = max(1, total // 50)
    for n in range(total):
        if K is not None and n % nsub == 0:
            z[:mm.nq], z[mm.nq:] = d.qpos, d.qvel
            u_fb = -(Kc @ (z - x_ref))
            d.ctrl[a.actuator[others]] = u_fb[others]
        d.ctrl[act] = u_seq[n]
        mujoco.mj_step(mm, d)
        if n >= n_settle:
            i = n - n_settle
            y_w[i] = N * d.qpos[mq]
            y_q[i] = d.qpos[mq] - d.qpos[sq]
            smax = max(smax, abs(d.qpos[sq]))
        if progress is not None and n % every == 0:
            progress(n / total)
    for w_ in d.warning:
        if w_.number:
            from ur5_hd.errors import SimulationError
            raise SimulationError(f"frequency experiment on joint {joint + 1}: MuJoCo warning "
                                  "during the multisine (unstable integration)")
    # Hann window over WINDOW_PERIODS periods: a line at bin P k spreads only to the empty
    # bins P k +- 1, so the periodic response stays exact, while the leakage of what is left
    # of the start transient falls off as 1 / distance^3 instead of 1 / distance
    win = np.hanning(m_per + 1)[:-1]
    b = WINDOW_PERIODS * idx
    u_win = u_seq[n_settle:n_settle + m_per]
    Uf = np.fft.rfft(u_win * win)[b]
    # the input is held over [t_n, t_n + dt): its fundamental is delayed by dt/2 and drooped
    # by sinc(w dt / 2); the output is sampled at t_n + dt
    zoh = np.exp(-1j * w * dt / 2) * np.sinc(w * dt / (2 * np.pi))
    out = np.exp(-1j * w * dt)
    Hw = np.fft.rfft(y_w * win)[b] * out / (Uf * zoh)
    Hq = np.fft.rfft(y_q * win)[b] * out / (Uf * zoh)
    return JointResponse(Hw, Hq, smax)


def excitation_amplitude(model, phi1: float, freq) -> float:
    """Torque per line [Nm, motor side] that keeps the 4-state ``model``'s torsion below
    TORSION_FRACTION ``phi1`` [rad] with every line in phase (torsion = q_w / N - q)."""
    Hw, Hq = model_response(model, freq)
    return float(TORSION_FRACTION * phi1 / np.abs(Hw / model.N - Hq).sum())


# ---- margins -----------------------------------------------------------------------------

class Margins(NamedTuple):
    """Margins of one joint's sampled loop broken at the plant input.

    Attributes:
        gain_margin: factor by which the loop gain may grow before instability [1] (inf:
            none); gain_margin_dB.
        gain_reduction_margin: factor below 1 to which it may shrink (0: none; a loop with a
            lightly damped or unstable open-loop mode has one); gain_reduction_margin_dB.
        phase_margin_deg: smallest phase margin over the gain crossovers [deg].
        phase_crossover_Hz: frequency of the gain margin; gain_crossover_Hz: of the phase
            margin [Hz] (nan: none).
        sensitivity_peak: max |1 / (1 + L)| [1]; sensitivity_peak_Hz [Hz].
        closed_loop_max_pole: largest |z| of the closed joint loop; closed_loop_stable.
    """

    gain_margin: float
    gain_margin_dB: float
    gain_reduction_margin: float
    gain_reduction_margin_dB: float
    phase_margin_deg: float
    phase_crossover_Hz: float
    gain_crossover_Hz: float
    sensitivity_peak: float
    sensitivity_peak_Hz: float
    closed_loop_max_pole: float
    closed_loop_stable: bool


def loop_margins(model, law, period: float, n_grid: int = 20000) -> Margins:
    """Margins of the loop L = law o ZOH plant (4-state ``model``) broken at the plant
    input; ``law`` is the joint's :class:`~ur5_hd.control.estimator.Law`. The crossovers are
    python-control's (``stability_margins`` on the discrete loop, every crossing)."""
    import control

    from ur5_hd.control.linear_model import zoh

    Ad, Bd = zoh(model.A, model.B_u, period)
    Cy = np.eye(4)[list(law.rows)]
    nx, nc = 4, law.Ac.shape[0]
    A = np.zeros((nx + nc, nx + nc))
    A[:nx, :nx] = Ad
    A[nx:, :nx] = law.Bc @ Cy
    A[nx:, nx:] = law.Ac
    B = np.vstack([Bd, np.zeros((nc, 1))])
    Cl = -np.hstack([law.Dc @ Cy, law.Cc])          # L = -(u / v): negative feedback form
    L = control.ss(A, B, Cl, np.zeros((1, 1)), period)
    pole = float(np.abs(np.linalg.eigvals(A - B @ Cl)).max())    # closed: v = u = -Cl x
    gm, pm, _, wpc, wgc, _ = (np.atleast_1d(np.asarray(x, float))
                              for x in control.stability_margins(L, returnall=True))
    hz = lambda x: float(x) / (2 * np.pi) if np.isfinite(x) and x > 0 else float("nan")  # noqa: E731
    # phase crossings below MARGIN_MIN_HZ belong to the free rigid-body mode near DC
    # (|L| huge there): they are not a usable gain-reduction margin
    real = wpc > 2 * np.pi * MARGIN_MIN_HZ
    up = (gm > 1) & real
    down = (gm < 1) & (gm > 0) & real
    g_up = float(gm[up].min()) if up.any() else float("inf")
    g_down = float(gm[down].max()) if down.any() else 0.0
    w_pc = float(wpc[up][np.argmin(gm[up])]) if up.any() else float("nan")
    k = int(np.argmin(np.abs(pm))) if pm.size else None
    db = lambda g: float(20 * np.log10(g)) if 0 < g < np.inf else (float("inf") if g == np.inf else float("-inf"))  # noqa: E731
    w = np.linspace(1e-3, np.pi / period * (1 - 1e-9), n_grid)
    Lz = np.asarray(L(np.exp(1j * w * period))).ravel()
    S = np.abs(1.0 / (1.0 + Lz))
    ks = int(np.argmax(S))
    return Margins(g_up, db(g_up), g_down, db(g_down),
                   float(pm[k]) if k is not None else float("inf"), hz(w_pc),
                   hz(wgc[k]) if k is not None else float("nan"),
                   float(S[ks]), float(w[ks] / (2 * np.pi)), pole, pole < 1.0)


# ---- the command -------------------------------------------------------------------------

class FrequencyResult(NamedTuple):
    """Everything ``analyze frequency`` writes (see :func:`write`)."""

    freq_hz: np.ndarray
    pose_q: np.ndarray
    J: np.ndarray
    J_free: np.ndarray
    H_motor_sim: np.ndarray
    H_motor_model: np.ndarray
    H_link_sim: np.ndarray
    H_link_model: np.ndarray
    H_motor_coupled: np.ndarray
    H_link_coupled: np.ndarray
    summary: dict


def analyze(config, inp, *, use_cache: bool = True, quiet: bool = False, time_s: float = 0.0,
            joints=None, coupled: bool = True) -> FrequencyResult:
    """Measure and model every joint's response at the reference pose at ``time_s`` [s]
    (``joints``: a subset, 0-based; ``coupled`` False skips the coupled experiment, its
    arrays stay zero and its frequencies nan). ``inp``: the reference and identification
    the controller is designed from (:func:`ur5_hd.pipeline.inputs` of ``config``)."""
    from ur5_hd.arm import Arm
    from ur5_hd.control.design import design
    from ur5_hd.control.estimator import joint_law
    from ur5_hd.control.linear_model import joint_models
    from ur5_hd.harmonic_drive import drives
    from ur5_hd.model import build_model
    from ur5_hd.progress import Progress, say

    traj, g = inp.trajectory, inp.gravity_used
    des = design(config, traj, inp.J, g.tau_g, tau_g_rates=g.rates,
                 transmission_maps=inp.transmission_maps, use_cache=use_cache)
    # the coupled experiment holds the other joints with the exact-state gains of the run's
    # weights without delay (a delay-augmented gain applied at once would not be that loop)
    import dataclasses

    from ur5_hd.control.design import design_gains
    from ur5_hd.control.lqr import gain_matrix

    cc0 = dataclasses.replace(config.control, delay_samples=0)
    K_coupled = gain_matrix(design_gains(config.robot, cc0, config.control_period, inp.J,
                                         use_cache=use_cache))
    k0 = int(np.clip(round(time_s / config.control_period), 0, len(traj.t) - 1))
    pose = np.asarray(traj.q[k0], float)
    arm = Arm(build_model(config.robot), config.robot)
    arm.set_state(pose)
    M = arm.link_mass_matrix()
    Jk = np.diag(M).copy()
    J_free = 1.0 / np.diag(np.linalg.inv(M))
    drv = drives(config.robot)
    models = joint_models(drv, Jk)
    free_models = joint_models(drv, J_free)
    idx = lines(models)
    freq = idx / PERIOD
    n = freq.size
    out = {name: np.zeros((n, N_JOINTS), complex) for name in
           ("H_motor_sim", "H_motor_model", "H_link_sim", "H_link_model",
            "H_motor_coupled", "H_link_coupled")}
    joints = range(N_JOINTS) if joints is None else joints
    per_joint = []
    nsub = des.nsub
    for i in joints:
        t0 = time.perf_counter()
        m = models[i]
        amp = excitation_amplitude(m, drv[i].curve.phi1, freq)
        Hw_m, Hq_m = model_response(m, freq)
        out["H_motor_model"][:, i], out["H_link_model"][:, i] = Hw_m, Hq_m

        bar = Progress(f"frequency: joint {i + 1}", 2000, quiet=quiet)
        r = measure_joint(arm, i, pose, m, freq, idx, amp,
                          progress=lambda x: bar.update(int(1000 * x)))
        c = (measure_joint(arm, i, pose, m, freq, idx, amp, K=K_coupled, nsub=nsub,
                           progress=lambda x: bar.update(1000 + int(1000 * x))) if coupled
             else JointResponse(np.full(n, np.nan + 0j), np.full(n, np.nan + 0j), np.nan))
        bar.done()
        out["H_motor_sim"][:, i], out["H_link_sim"][:, i] = r.H_motor, r.H_link
        out["H_motor_coupled"][:, i], out["H_link_coupled"][:, i] = c.H_motor, c.H_link
        f_r, f_a = model_frequencies(m)
        fr_free, fa_free = model_frequencies(free_models[i])
        rs, as_ = resonances(freq, r.H_motor, r.H_link, f_r, f_a)
        rc, ac = resonances(freq, c.H_motor, c.H_link, f_r, f_a)
        ests = des.estimators
        law = joint_law(des.K[i], None if ests is None else ests[i], des.delay)
        mg = loop_margins(m, law, config.control_period)
        per_joint.append({
            "joint": i + 1, "J_kg_m2": float(Jk[i]), "J_free_kg_m2": float(J_free[i]),
            "resonance_Hz": {"model": f_r, "sim": rs, "sim_over_model": rs / f_r,
                             "coupled": rc, "model_other_joints_free": fr_free},
            "antiresonance_Hz": {"model": f_a, "sim": as_, "sim_over_model": as_ / f_a,
                                 "coupled": ac, "model_other_joints_free": fa_free},
            "excitation_Nm_per_line": amp,
            "max_torsion_over_phi1": {"others_rigid": r.max_torsion / drv[i].curve.phi1,
                                      "coupled": c.max_torsion / drv[i].curve.phi1},
            "margins": {k: (None if not np.isfinite(v) else v) for k, v in mg._asdict().items()}})
        if not quiet:
            say(f"joint {i + 1}: J = M_kk = {Jk[i]:.4g} kg m^2; resonance model {f_r:.2f} Hz, sim "
                f"{rs:.2f} Hz ({100 * (rs / f_r - 1):+.2f} %), coupled {rc:.2f} Hz; "
                f"anti-resonance model {f_a:.2f} Hz, sim {as_:.2f} Hz, coupled {ac:.2f} Hz; "
                f"GM {mg.gain_margin_dB:.1f} dB (down {mg.gain_reduction_margin_dB:.1f} dB), "
                f"PM {mg.phase_margin_deg:.1f} deg, "
                f"|S|max {mg.sensitivity_peak:.2f} ({time.perf_counter() - t0:.1f} s)")
    summary = {
        "pose_time_s": float(traj.t[k0]), "pose_q_rad": pose.tolist(),
        "experiment": {
            "others_rigid": f"the other joints' motor and spring coordinates carry an armature "
                            f"of {LOCK_ARMATURE:g} kg m^2 (link and motor angles fixed; the link "
                            "inertia joint k feels is M_kk to ~1e-8)",
            "coupled": "the other joints held at the pose by their LQR feedback (exact states, "
                       "no delay, 1 kHz zero-order hold); joint k open loop",
            "gravity": "off (the 4-state model has no gravity stiffness; zero torsion, K1)",
            "friction": "Coulomb off (frictionloss and the constant offset); viscous B_mw on",
            "excitation": f"multisine, period {PERIOD:g} s, {n} lines {freq[0]:g}..{freq[-1]:g} "
                          f"Hz, Schroeder phases, amplitude per line such that the model's "
                          f"torsion stays below {TORSION_FRACTION:g} phi1",
            "resonance": "Re(1/H_link) = 0; anti-resonance: Re(H_motor/H_link) = 0 "
                         "(linear interpolation between lines)",
            "margins": "loop broken at the plant input: L = law(z) x ZOH 4-state model with "
                       "J_i = M_kk at the pose; control.stability_margins on the discrete "
                       "loop; sensitivity peak max |1/(1+L)| up to the Nyquist frequency",
            "controller": {"sensors": config.control.sensors.preset or "mapping",
                           "delay_samples": des.delay}},
        "joints": per_joint}
    return FrequencyResult(freq, pose, Jk, J_free, out["H_motor_sim"], out["H_motor_model"],
                           out["H_link_sim"], out["H_link_model"], out["H_motor_coupled"],
                           out["H_link_coupled"], summary)


def plot(res: FrequencyResult, folder: Path, size=(1500, 1000), dpi: int = 100) -> list[Path]:
    """A Bode figure per joint (magnitude and phase of q_w / tau_w and q / tau_w: simulated
    with the others rigid, model, simulated coupled), resonance and anti-resonance marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    f = res.freq_hz
    for j in res.summary["joints"]:
        i = j["joint"] - 1
        fig, ax = plt.subplots(2, 2, figsize=(size[0] / dpi, size[1] / dpi), dpi=dpi,
                               sharex=True)
        for col, (name, sim, mod, cpl) in enumerate([
                ("q_w / tau_w", res.H_motor_sim, res.H_motor_model, res.H_motor_coupled),
                ("q / tau_w", res.H_link_sim, res.H_link_model, res.H_link_coupled)]):
            for H, style, label in ((mod[:, i], "k-", "4-state model, J = M_kk"),
                                    (sim[:, i], "C0.", "simulated, others rigid"),
                                    (cpl[:, i], "C1x", "simulated, others controlled")):
                ax[0, col].loglog(f, np.abs(H), style, ms=3, lw=1, label=label)
                ax[1, col].semilogx(f, np.degrees(np.unwrap(np.angle(H))), style, ms=3, lw=1)
            for key, ls, lab in (("resonance_Hz", "--", "resonance"),
                                 ("antiresonance_Hz", ":", "anti-resonance")):
                for r in range(2):
                    ax[r, col].axvline(j[key]["model"], color="k", ls=ls, lw=0.8,
                                       label=f"{lab} model {j[key]['model']:.1f} Hz" if r == 0 else None)
                    if np.isfinite(j[key]["sim"] or np.nan):
                        ax[r, col].axvline(j[key]["sim"], color="C0", ls=ls, lw=0.8,
                                           label=f"{lab} sim {j[key]['sim']:.1f} Hz" if r == 0 else None)
            ax[0, col].set_title(f"joint {i + 1}: {name} [rad/Nm]")
            ax[1, col].set_xlabel("frequency [Hz]")
            ax[0, col].grid(True, which="both", alpha=0.3)
            ax[1, col].grid(True, which="both", alpha=0.3)
        ax[1, 0].set_ylabel("phase [deg]")
        ax[0, 0].set_ylabel("magnitude [rad/Nm]")
        ax[0, 0].legend(fontsize=7)
        fig.tight_layout()
        p = folder / f"bode_joint{i + 1}.png"
        fig.savefig(p)
        plt.close(fig)
        paths.append(p)
    return paths


def write(res: FrequencyResult, out: Path, overwrite: bool, config, figures: bool = True,
          draw=None) -> Path:
    """``out/frequency.npz``, ``out/frequency.json``, ``out/figures/bode_joint{i}.png`` and
    what ``draw(stage)`` adds with the figures (the command: ``frequency.html``),
    staged and renamed into place (:func:`ur5_hd.io.staged_output_dir`, kind
    ``frequency``)."""
    from ur5_hd.io import atomic_savez, atomic_write_json, staged_output_dir

    with staged_output_dir(out, "frequency", overwrite) as stage:
        atomic_savez(stage / "frequency.npz", freq_hz=res.freq_hz, pose_q=res.pose_q,
                     J_kg_m2=res.J, J_free_kg_m2=res.J_free, H_motor_sim=res.H_motor_sim,
                     H_motor_model=res.H_motor_model, H_link_sim=res.H_link_sim,
                     H_link_model=res.H_link_model, H_motor_coupled=res.H_motor_coupled,
                     H_link_coupled=res.H_link_coupled)
        atomic_write_json(stage / "frequency.json", res.summary)
        if figures:
            oc = config.output
            plot(res, stage / "figures", oc.figure_size_px, oc.figure_dpi)
            if draw is not None:
                draw(stage)                             # e.g. frequency.html, the Bode page
    return out
