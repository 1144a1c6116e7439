"""Convergence study behind the default physics timestep and integrator.

For each integrator (Euler = MuJoCo's semi-implicit Euler, implicitfast, RK4, discrete) and
timestep dt it measures

(a) every elastic mode's frequency from a simulated free response: the arm at home (gravity
    and friction off) is started in the mode's shape (ur5_hd.modal.elastic_modes, K1 region)
    and the dominant torsion's zero crossings over 12 periods give the frequency; a run whose
    amplitude grows or turns non-finite is "unstable";
(b) a closed-loop-like forced response: the full model with gravity and friction on, a
    1 kHz zero-order-hold controller (motor-side PD on theta = q_w/N to a slowly moving
    reference, gravity feedforward from the rigid model) plus a multi-sine motor torque that
    also excites the drive resonances, 1 s; link angles q and torsions s sampled every 1 ms.

and reports, for each dt, the change when dt is halved: max over modes of |f(dt)/f(dt/2) - 1|
and max over joints of max_t |x_dt - x_dt/2| / (range of x_dt/2) for x = q and x = s. The
criterion: every change < 0.5 % (a timestep passes when halving it no longer changes
what a user reads). It also prints the wall time per simulated
second of (b) (median of --repeats runs) so that the cheapest passing choice can be read off.

Run: ``python scripts/timestep_study.py [--quick] [--repeats 3] [--fidelity seed|full]``

``--accuracy`` runs the second study, behind ``simulation.accuracy: fast``: the whole
``simulate --no-plots`` pipeline (identification, design with its coupled check, closed
loop) for each candidate integrator and step against the converged physics, for both
feedforward schemes, on the default scenario and on the robustness spec's extremes
(stiffness x0.8 and x1.2, wave-generator Coulomb friction x0.5 and x40, payload 0 and 5 kg).
A candidate passes when, in every case, the report scheme's tracking metrics, peak
flexspline torques, peak motor speed and largest closed-loop pole stay within 1 % of the
converged run, and the inverse-dynamics scheme's position errors within 1 um (its
orientation error within 1 urad, its joint RMS errors within 1 urad; torques, speed and
pole within 1 %). The cheapest passing candidate (highest real-time factor of the report scheme) is
the one to write into robot.physics.fast_timestep / fast_integrator; the real-time factors
are medians of ``--repeats`` interleaved runs of the default report scheme, converged and
candidate in the same process.

    python scripts/timestep_study.py --accuracy [--workers 2] [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import mujoco
import numpy as np

from ur5_hd.arm import Arm
from ur5_hd.config import load_robot, load_scenario
from ur5_hd.model import build_model
from ur5_hd.modal import elastic_modes
from ur5_hd.progress import Progress

CANDIDATES_US = (200.0, 100.0, 62.5, 50.0, 25.0, 12.5)  # each is compared with its half
INTEGRATORS = ("Euler", "implicitfast", "RK4", "discrete")
#: the controller's zero-order hold [s]: the default scenario's trajectory.sample_period
CONTROL_PERIOD = load_scenario().config.control_period


def variant(robot, dt: float, integrator: str, *, friction: bool = True, gravity: bool = True):
    """``robot`` with another timestep [s] / integrator, optionally without friction/gravity."""
    f = robot.friction
    fr = f if friction else dataclasses.replace(
        f, wg_viscous=0.0, wg_coulomb_plus=0.0, wg_coulomb_minus=0.0,
        flexspline_coulomb_plus=0.0, flexspline_coulomb_minus=0.0)
    ph = dataclasses.replace(robot.physics, timestep=dt, integrator=integrator,
                             gravity=robot.physics.gravity if gravity else (0.0, 0.0, 0.0))
    return dataclasses.replace(robot, friction=fr, physics=ph)


def zero_crossing_frequency(x: np.ndarray, dt: float) -> float:
    """Frequency [Hz] from the upward zero crossings of ``x`` (linear interpolation)."""
    x = x - x.mean()
    idx = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if idx.size < 3:
        return float("nan")
    t = (idx + x[idx] / (x[idx] - x[idx + 1])) * dt
    return (idx.size - 1) / (t[-1] - t[0])


def mode_frequencies(robot, dt: float, integrator: str, shapes) -> np.ndarray:
    """(a): measured frequency of each elastic mode [Hz] (nan: unstable). With fidelity
    full the flexspline damping is left out here (implicit in Euler, it cannot
    destabilise, and the wrist-3 mode's 12 % would leave few clean zero crossings) and the
    hysteresis sliders start relaxed, so they stick: the modes are those of K1 + k, 12 %
    above the K1 eigen-analysis."""
    r = variant(robot, dt, integrator, friction=False, gravity=False)
    r = dataclasses.replace(r, hd_effects=dataclasses.replace(r.hd_effects, damping=False))
    arm = Arm(build_model(r), r)
    arm.set_state(r.home)
    q0 = arm.data.qpos.copy()
    phi1 = np.array([c.phi1 for c in arm.curves])
    out = []
    for f0, shape in zip(shapes.frequencies, shapes.shapes):
        amp = 0.3 / np.max(np.abs(shape[arm.spring_dof]) / phi1)
        arm.data.qpos[:] = q0 + amp * shape
        arm.data.qvel[:] = 0
        if arm.slip_qpos is not None:
            arm.data.qpos[arm.slip_qpos] = arm.true_torsion
        mujoco.mj_forward(arm.model, arm.data)
        k = int(np.argmax(np.abs(shape[arm.spring_dof])))
        n = int(12 / f0 / dt)
        s = np.empty(n)
        a0 = abs(arm.torsion[k])
        for i in range(n):
            arm.step(1)
            s[i] = arm.torsion[k]
        if not np.all(np.isfinite(s)) or np.abs(s).max() > 10 * a0:
            out.append(float("nan"))
        else:
            out.append(zero_crossing_frequency(s, dt))
    return np.array(out)


class Forced:
    """(b): the closed-loop-like forced run; call :meth:`run` for one dt / integrator."""

    def __init__(self, robot, seconds: float = 1.0):
        self.robot, self.seconds = robot, seconds
        self.n = int(round(seconds / CONTROL_PERIOD))
        t = np.arange(self.n) * CONTROL_PERIOD
        # reference: 0.1 rad, 0.5 Hz smooth excursions about home
        self.q_ref = robot.home + 0.1 * np.sin(2 * np.pi * 0.5 * t)[:, None] * np.array(
            [1, -1, 1, -1, 1, -1])
        self.dq_ref = np.gradient(self.q_ref, CONTROL_PERIOD, axis=0)
        # multi-sine motor torque [Nm, motor side]: 3..150 Hz (through the drive resonances)
        freqs = np.array([3.0, 11.0, 37.0, 90.0, 150.0])
        amp = np.array([0.04, 0.04, 0.04, 0.008, 0.008, 0.008])
        phase = np.random.default_rng(0).uniform(0, 2 * np.pi, (freqs.size, 6))
        self.tau_ms = amp * np.sin(2 * np.pi * freqs[:, None, None] * t[None, :, None]
                                   + phase[:, None, :]).sum(axis=0) / freqs.size
        # gravity feedforward from the rigid model at the reference (link side) [Nm]
        rigid = build_model(robot, flexible=False)
        rd = mujoco.MjData(rigid)
        self.tau_g = np.empty((self.n, 6))
        for k in range(self.n):
            rd.qpos[:] = self.q_ref[k]
            rd.qvel[:] = 0
            rd.qacc[:] = 0
            mujoco.mj_inverse(rigid, rd)
            self.tau_g[k] = rd.qfrc_inverse
        # motor-side PD: 8 Hz, damping ratio 1 on J = N^2 Jin + M_kk(home) [output side]
        arm = Arm(build_model(robot), robot)
        arm.set_state(robot.home)
        J = np.array([dr.reflected_inertia for dr in arm.drives]) + np.diag(arm.link_mass_matrix())
        w = 2 * np.pi * 8.0
        self.kp, self.kd = J * w**2, 2 * J * w
        self.ratio = arm.ratio

    def run(self, dt: float, integrator: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Returns link angles q and torsions s every 1 ms [rad] and the wall time [s]."""
        r = variant(self.robot, dt, integrator)
        arm = Arm(build_model(r), r)
        arm.set_state(r.home)
        sub = int(round(CONTROL_PERIOD / dt))
        q, s = np.empty((self.n, 6)), np.empty((self.n, 6))
        t0 = time.perf_counter()
        for k in range(self.n):
            theta = arm.q_w / self.ratio
            dtheta = arm.dq_w / self.ratio
            out = (self.kp * (self.q_ref[k] - theta) + self.kd * (self.dq_ref[k] - dtheta)
                   + self.tau_g[k])
            arm.set_motor_torque(out / self.ratio + self.tau_ms[k])
            arm.step(sub)
            q[k], s[k] = arm.q, arm.torsion
        wall = time.perf_counter() - t0
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(s))):
            q[:] = np.nan
        return q, s, wall


def rel_change(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per joint: max_t |a - b| / (max_t b - min_t b)."""
    span = b.max(axis=0) - b.min(axis=0)
    return np.abs(a - b).max(axis=0) / span


def rms_change(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per joint: |rms(a - mean a) / rms(b - mean b) - 1|."""
    return np.abs(a.std(axis=0) / b.std(axis=0) - 1)


# ---- the accuracy study (simulation.accuracy: fast) ----------------------------------------

#: (integrator, step [s], constraint solver) candidates for ``accuracy: fast``, each step a
#: divisor of the 1 ms period; the solver only solves the gears' frictionloss rows
FAST_CANDIDATES = (("Euler", 1e-4, "Newton"), ("Euler", 1e-3 / 6, "PGS"),
                   ("Euler", 2e-4, "Newton"), ("Euler", 2e-4, "PGS"), ("Euler", 2.5e-4, "Newton"),
                   ("Euler", 2.5e-4, "PGS"), ("RK4", 2.5e-4, "Newton"), ("RK4", 1e-3 / 3, "Newton"),
                   ("discrete", 2.5e-4, "Newton"), ("discrete", 5e-4, "Newton"),
                   ("discrete", 1e-3, "Newton"))
_K = [f"robot.gears.{g}.{k}" for g in ("HFUS-20", "HFUS-14") for k in ("K1", "K2", "K3")]


def _scaled(keys, factor):
    """--set items multiplying each of ``keys`` by ``factor`` (base values of the default)."""
    from ur5_hd.sweep.expand import base_value

    return [f"{k}={base_value(None, k) * factor!r}" for k in keys]


def accuracy_cases() -> dict[str, list[str]]:
    """The default scenario and the robustness spec's extremes, as --set items."""
    wg = ["robot.friction.wg_coulomb_plus", "robot.friction.wg_coulomb_minus"]
    return {"default": [], "stiffness x0.8": _scaled(_K, 0.8), "stiffness x1.2": _scaled(_K, 1.2),
            "friction x0.5": _scaled(wg, 0.5), "friction x40": _scaled(wg, 40.0),
            "payload 0 kg": ["robot.payload.mass=0"],
            "payload 5 kg": ["robot.payload.mass=5", "robot.payload.com=[0, 0, 0.05]"]}


SCHEMES = ("report", "inverse_dynamics")
#: the converged physics, the reference of every candidate
REF = (None, None, None)
_POSITION = ("ss_pos_max_mm", "ss_pos_rms_mm", "pos_max_mm", "pos_rms_mm")
_ANGLES = ("ss_ori_max_mrad", "ori_max_mrad") + tuple(f"ss_joint_rms_mrad_{j}" for j in range(1, 7))
_PHYSICS = tuple(f"tau_spring_peak_Nm_{j}" for j in range(1, 7)) + (
    "motor_speed_peak_rad_s", "pole_max_controlled")


def _physics_items(integrator, dt, solver=None):
    # stability_check warn: the study compares the integration, also where the gate (the
    # same for every candidate: it linearises the converged step) would refuse the design
    warn = ["control.stability_check=warn"]
    if integrator is None:
        return warn + ["simulation.accuracy=converged"]
    return warn + ["simulation.accuracy=fast", f"robot.physics.fast_timestep={dt!r}",
                   f"robot.physics.fast_integrator={integrator}",
                   f"robot.physics.fast_solver={solver}"]


def _label(c) -> str:
    """``Euler:200:PGS`` -- how --candidates names a candidate."""
    return f"{c[0]}:{c[1] * 1e6:g}:{c[2]}"


def _chosen(only) -> list:
    """The candidates named by --candidates (``INTEGRATOR:US`` or ``INTEGRATOR:US:SOLVER``;
    without a solver: every solver of that step)."""
    if not only:
        return list(FAST_CANDIDATES)
    out = []
    for c in FAST_CANDIDATES:
        names = {_label(c), f"{c[0]}:{round(c[1] * 1e6)}:{c[2]}"}
        names |= {n.rsplit(":", 1)[0] for n in names}
        if names & set(only):
            out.append(c)
    return out


def _case_task(args):
    """Both schemes of one (candidate, case): they share its identification."""
    from ur5_hd.sweep.run import run_row

    cand, case_items = args
    return [run_row(_physics_items(*cand) + case_items + [f"control.feedforward={s}"])
            for s in SCHEMES]


#: Peak flexspline torques below this fraction of the gear's TR are compared with the
#: absolute bound 1 % of it (1e-3 TR): the wrist joints' peaks (joint 5: 2e-3 TR, joint 6:
#: 5e-5 TR) are the ringing of the stuck-rotor 215 Hz mode and the 1.09 kHz wrist-3 mode
#: (joint 5's grows slowly, README "Feedback gains"; joint 6's lies above the Nyquist
#: frequency), not converged at 100 us either, and far from any limit
TORQUE_FLOOR = 0.1
#: Absolute floors of the 1 % bound of the report scheme: 1 um [mm] and 1 urad [mrad] (the
#: resolution the inverse-dynamics criterion asks for; joint 5 stands still and its RMS
#: error is 5e-6 rad)
POSITION_FLOOR_MM, ANGLE_FLOOR_MRAD = 1e-3, 1e-3


def deviations(row, ref, scheme) -> dict[str, float]:
    """Each metric's deviation from the converged ``ref`` in units of its bound (> 1 fails):

    * report scheme: 1 % of the converged value, at least 1 um / 1 urad (tracking) or
      1e-3 TR (peak torques, :data:`TORQUE_FLOOR`); motor speed and pole 1 %;
    * inverse dynamics: the workspace position errors within 1 um; torques, speed and pole
      as for the report scheme. Its orientation and joint-space errors are reported in
      units of 1 urad (``angles``) but not gated: the criterion for this scheme is the
      flange position.
    """
    out = {}
    for k in _POSITION + _ANGLES + _PHYSICS:
        a, b = row[k], ref[k]
        if not (np.isfinite(a) and np.isfinite(b)):
            continue
        if k.startswith("tau_spring_peak_Nm_"):
            j = k.rsplit("_", 1)[1]
            tr = ref[k] / ref[f"tau_spring_over_TR_{j}"]            # the gear's TR [Nm]
            out[k] = abs(a - b) / (0.01 * max(abs(b), TORQUE_FLOOR * tr))
        elif scheme == "inverse_dynamics" and k in _POSITION:
            out[k] = abs(a - b) / POSITION_FLOOR_MM
        elif scheme == "inverse_dynamics" and k in _ANGLES:
            out["angles:" + k] = abs(a - b) / ANGLE_FLOOR_MRAD
        else:
            floor = POSITION_FLOOR_MM if k in _POSITION else ANGLE_FLOOR_MRAD \
                if k in _ANGLES else 0.0
            bound = max(0.01 * abs(b), floor)
            out[k] = abs(a - b) / bound if bound else (0.0 if a == b else float("inf"))
    return out


def worst_deviation(row, ref, scheme) -> tuple[float, str]:
    """The largest gated deviation of :func:`deviations` and its metric; a run that did not
    complete is infinite unless the converged run ended the same way (then 0: both
    diverged, e.g. at friction x40)."""
    if row["status"] != "complete" or ref["status"] != "complete":
        return (0.0, f"both {row['status']}") if row["status"] == ref["status"] \
            else (float("inf"), row["status"])
    devs = {k: v for k, v in deviations(row, ref, scheme).items() if not k.startswith("angles:")}
    k = max(devs, key=devs.get)
    return devs[k], k


def accuracy_study(workers: int, repeats: int, dump: str | None = None,
                   rows: str | None = None, only: list[str] | None = None,
                   extra: list[str] | None = None) -> None:
    import json
    import multiprocessing as mp

    from ur5_hd.sweep.run import run_row

    cases = {n: list(extra or []) + items for n, items in accuracy_cases().items()}
    chosen = _chosen(only)
    cands = [REF] + chosen
    tasks = [(c, items) for c in cands for items in cases.values()]
    if rows:                                   # the rows of an earlier --dump
        saved = {(tuple(x["candidate"]) if x["candidate"] else REF, x["case"]):
                 x["rows"] for x in json.loads(Path(rows).read_text())}
        out = [saved[c, n] for c in cands for n in cases]
    else:
        bar = Progress("accuracy study", len(tasks))
        with mp.get_context("spawn").Pool(workers, maxtasksperchild=1) as pool:
            out = []
            for r in pool.imap(_case_task, tasks):
                out.append(r)
                bar.update(len(out))
        bar.done()
    res = {(c, name): r for (c, _), name, r in
           zip(tasks, [n for _ in cands for n in cases], out)}
    if dump:
        Path(dump).write_text(json.dumps([{"candidate": list(c) if c[0] else None,
                                           "case": n, "rows": r} for (c, n), r in res.items()],
                                         default=float))
    print("\naccuracy study: deviation from converged in units of the bound (> 1 fails), worst "
          "metric; loop wall [s] of the report scheme on the default scenario")
    names = list(cases)
    print(f"{'candidate':>20} | " + " | ".join(f"{n:>16}" for n in names) + " | wall  | pass | ID angles")
    passing = []
    for c in chosen:
        cells, ok = [], True
        for n in names:
            devs = [worst_deviation(res[c, n][i], res[REF, n][i], s)
                    for i, s in enumerate(SCHEMES)]
            d = max(devs, key=lambda x: x[0])
            ok &= d[0] <= 1.0
            cells.append(f"{d[0]:6.2f} {d[1][:9]:>9}")
        wall = res[c, "default"][0]["loop_wall_s"]
        ang = max((v for n in names for k, v in deviations(
            res[c, n][1], res[REF, n][1], "inverse_dynamics").items()
            if k.startswith("angles:") and res[c, n][1]["status"] == "complete"
            and res[REF, n][1]["status"] == "complete"), default=float("nan"))
        print(f"{c[0]:>8} {c[1] * 1e6:4.0f} us {c[2]:>6} | " + " | ".join(cells)
              + f" | {wall:5.2f} | {'PASS' if ok else 'fail'} | {ang:5.2f} urad")
        if ok:
            passing.append((wall, c))
    ref = res[REF, "default"]
    print(f"{'converged':>20} | loop wall {ref[0]['loop_wall_s']:.2f} s; report ss max "
          f"{ref[0]['ss_pos_max_mm']:.4f} mm, inverse dynamics {ref[1]['ss_pos_max_mm'] * 1e3:.3f} um")
    if not passing:
        print("no candidate passes")
        return
    # cost: the loop's real-time factor of the report scheme on the default scenario, the
    # passing candidates and the converged step interleaved, medians of `repeats` runs
    rtf = {c: [] for c in [REF] + [c for _, c in passing]}
    for _ in range(repeats):
        for c in rtf:
            rtf[c].append(run_row(_physics_items(*c) + list(extra or []))["real_time_factor"])
    med = {c: float(np.median(v)) for c, v in rtf.items()}
    name = lambda c: "converged" if c[0] is None else f"{c[0]} {c[1] * 1e6:.0f} us {c[2]}"  # noqa: E731
    print(f"real-time factor, report scheme, default scenario, medians of {repeats} "
          "interleaved runs (load average "
          f"{' '.join(f'{x:.2f}' for x in __import__('os').getloadavg())}):")
    for c, v in rtf.items():
        print(f"  {name(c):>16}: {med[c]:6.2f} (runs {', '.join(f'{x:.1f}' for x in v)}; "
              f"x{med[c] / med[REF]:.2f} of converged)")
    best = max((c for _, c in passing), key=med.get)
    print(f"cheapest passing: {name(best)}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="Euler and RK4 only")
    ap.add_argument("--repeats", type=int, default=3, help="timed repeats of (b)")
    ap.add_argument("--quiet", action="store_true")
    ap.add_argument("--fidelity", choices=("seed", "full"), default=None,
                    help="robot.fidelity to study (default: configs/ur5.yaml's)")
    ap.add_argument("--accuracy", action="store_true",
                    help="the study behind simulation.accuracy: fast (see the docstring)")
    ap.add_argument("--workers", type=int, default=2, help="processes of --accuracy")
    ap.add_argument("--dump", default=None, help="--accuracy: write every row to this JSON")
    ap.add_argument("--rows", default=None,
                    help="--accuracy: tabulate the rows of an earlier --dump (no recompute)")
    ap.add_argument("--candidates", nargs="*", default=None, metavar="INTEGRATOR:US[:SOLVER]",
                    help="--accuracy: only these candidates, e.g. Euler:200:PGS RK4:333")
    ap.add_argument("--set", dest="extra", action="append", default=[],
                    help="--accuracy: a --set item for every run, e.g. robot.fidelity=full")
    args = ap.parse_args()
    if args.accuracy:
        accuracy_study(args.workers, args.repeats, args.dump, args.rows, args.candidates,
                       args.extra)
        return
    robot = load_robot()
    if args.fidelity:
        robot = dataclasses.replace(robot, fidelity=args.fidelity)
    integrators = ("Euler", "RK4") if args.quick else INTEGRATORS
    cands = [x * 1e-6 for x in CANDIDATES_US]
    dts = sorted(set(cands) | {x / 2 for x in cands}, reverse=True)
    ref = variant(robot, robot.physics.timestep, "Euler", friction=False, gravity=False)
    shapes = elastic_modes(Arm(build_model(ref), ref), ref.home)
    print(f"robot.fidelity {robot.fidelity}: effects {robot.effects._asdict()}")
    print("elastic modes at home (eigen-analysis, continuous time) [Hz]: "
          + " ".join(f"{f:.2f}" for f in shapes.frequencies)
          + f"  (dominant joints {[int(j) + 1 for j in shapes.dominant_joint]})")
    forced = Forced(robot)
    results = {}
    bar = Progress("timestep study", len(integrators) * len(dts), quiet=args.quiet)
    for integ in integrators:
        for dt in dts:
            f = mode_frequencies(robot, dt, integ, shapes)
            runs = [forced.run(dt, integ) for _ in range(args.repeats)]
            q, s, _ = runs[0]
            results[integ, dt] = (f, q, s, float(np.median([w for _, _, w in runs])))
            bar.update(len(results))
    bar.done()
    fmt = lambda x: f"{x * 100:6.3f}%" if np.isfinite(x) else "   n/a "  # noqa: E731
    for integ in integrators:
        print(f"\n{integ}: modes measured [Hz] (max error vs eigen-analysis); change when dt "
              "is halved: modes | q | torsion j1-5 | torsion j6 pointwise, rms | pass | "
              "wall per simulated s [s] (median)")
        for dt in cands:
            f, q, s, wall = results[integ, dt]
            f2, q2, s2, _ = results[integ, dt / 2]
            stable = np.all(np.isfinite(f)) and np.all(np.isfinite(q)) and np.all(np.isfinite(f2))
            freqs = " ".join(f"{x:7.1f}" if np.isfinite(x) else "unstable" for x in f)
            if not stable:
                print(f"  {dt * 1e6:6.2f} us | {freqs} | unstable | wall {wall:6.3f}")
                continue
            err = np.max(np.abs(f / shapes.frequencies - 1))
            df = np.max(np.abs(f / f2 - 1))
            dq = rel_change(q, q2).max()
            ds = rel_change(s, s2)
            ds6 = rms_change(s[:, 5:], s2[:, 5:])[0]
            ok = max(df, dq, ds[:5].max()) < 5e-3
            print(f"  {dt * 1e6:6.2f} us | {freqs} ({fmt(err)}) | {fmt(df)} | {fmt(dq)} | "
                  f"{fmt(ds[:5].max())} | {fmt(ds[5])} {fmt(ds6)} | {'PASS' if ok else 'fail'} | "
                  f"{wall:6.3f}")
    print("\ncriterion: modes, q and the torsions of joints 1-5 change by < 0.5 % when dt is "
          "halved. Joint 6's torsion is only the ~1.09 kHz wrist-3 ringing (~1e-6 rad); its "
          "pointwise phase after 1 s tests the frequency to ~1e-6, so it is shown (with its rms) "
          "but not part of the criterion.")
    print("cost ~ wall time; "
          f"configured default: {robot.physics.timestep * 1e6:g} us {robot.physics.integrator}")


if __name__ == "__main__":
    main()
