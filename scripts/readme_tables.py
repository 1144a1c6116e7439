#!/usr/bin/env python
"""The documentation's measured results, written from runs instead of by hand.

Runs the documented schemes with ``ur5-hd simulate --no-plots`` (or reads run folders
written before) and prints, from each run's ``metrics.json``, the blocks of the pages in
docs/ that quote them: the results table of the default scenario, the peak torques and
speeds against the gear and UR5 limits, the coupled check's margins, the table of the loop
with sensors and delay. ``--write`` puts each into the docs page that holds its
``<!-- readme_tables:NAME -->`` ... ``<!-- /readme_tables:NAME -->`` markers, and into each
such page a ``measured`` block naming the machine (CPU model, core count) and the date of
the runs (their metrics.json). tests/test_simulation.py checks that the pages hold what a
fresh run gives.

    python scripts/readme_tables.py --simulate runs/readme [--write]   # run, then print
    python scripts/readme_tables.py runs/readme [--write]              # from those folders
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent.parent / "docs"
#: the blocks written from the runs (``measured`` is the stamp of each page holding one)
NAMES = ("results", "limits", "margins", "sensors")

#: (folder name, label in the table, --set overrides) of each scheme in the results table
SCHEMES = (
    ("report", "report scheme (default: measured gravity)", []),
    ("model_gravity", "`identification.gravity_source=model` (exact gravity)",
     ["identification.gravity_source=model"]),
    ("nonlinear", "`control.torsion=nonlinear`", ["control.torsion=nonlinear"]),
    ("inverse_dynamics", "`control.feedforward=inverse_dynamics` (friction on, compensated)",
     ["control.feedforward=inverse_dynamics"]),
    ("least_squares", "`identification.inertia_source=least_squares`",
     ["identification.inertia_source=least_squares"]),
    ("abrupt", "`trajectory.start=abrupt` (the report's start)", ["trajectory.start=abrupt"]),
)

#: (folder name, scheme, sensors label, --set overrides) of the table of the loop as it runs
#: on the arm: both schemes with ideal sensors, the realistic preset, and with one period of
#: delay
SENSOR_SCHEMES = tuple(
    (f"{ff}_{tag}", label, sensors, [f"control.feedforward={ff}"] + sets)
    for ff, label in (("report", "report"), ("inverse_dynamics", "inverse dynamics"))
    for tag, sensors, sets in (
        ("ideal", "ideal (default)", []),
        ("realistic", "`control.sensors=realistic`", ["control.sensors=realistic"]),
        ("realistic_delay", "realistic + `control.delay_samples=1`",
         ["control.sensors=realistic", "control.delay_samples=1"])))


def simulate(base: Path, overwrite: bool = False) -> None:
    """Run every scheme into ``base/<name>`` with ``ur5-hd simulate --no-plots --quiet``."""
    from ur5_hd.cli import main

    runs = [(name, sets) for name, _, sets in SCHEMES]
    runs += [(f"sensors_{name}", sets) for name, _, _, sets in SENSOR_SCHEMES]
    for name, sets in runs:
        argv = ["simulate", "--no-plots", "--quiet", "--out", str(base / name)]
        argv += ["--overwrite"] if overwrite else []
        for s in sets:
            argv += ["--set", s]
        if main(argv) != 0:
            raise SystemExit(f"ur5-hd {' '.join(argv)} failed")


def load(base: Path) -> dict[str, dict]:
    """metrics.json of every scheme's folder under ``base``, by scheme name."""
    out = {name: json.loads((base / name / "metrics.json").read_text())
           for name, _, _ in SCHEMES}
    out.update({f"sensors_{name}": json.loads((base / f"sensors_{name}" / "metrics.json")
                                              .read_text())
                for name, _, _, _ in SENSOR_SCHEMES})
    return out


def _g(x: float, digits: int = 3) -> str:
    """``digits`` significant digits, trailing zeros kept (0.370, 0.00580, 27.9)."""
    return f"{x:#.{digits}g}".rstrip(".")


def results_table(metrics: dict[str, dict]) -> str:
    """The results table: steady-state and whole-run workspace errors [mm], orientation
    [mrad] and per-joint steady-state RMS errors [mrad] of every scheme."""
    lines = ["| scheme (`--set ...`) | workspace error, steady state max / RMS [mm] | whole run "
             "max [mm] | orientation max [mrad] | joint RMS, steady state [mrad] j1 ... j6 |",
             "|---|---|---|---|---|"]
    lines += [results_row(label, metrics[name]) for name, label, _ in SCHEMES]
    return "\n".join(lines)


def results_row(label: str, m: dict) -> str:
    """One row of the results table from one run's metrics."""
    ss, whole = m["steady_state"], m["whole_run"]
    joint = " ".join(_g(1e3 * x) for x in ss["joint_error_rad"]["rms"])
    return (f"| {label} | **{_g(ss['position_error_mm']['max'])}** / "
            f"{_g(ss['position_error_mm']['rms'])} | {_g(whole['position_error_mm']['max'])} | "
            f"{_g(ss['orientation_error_mrad']['max'])} | {joint} |")


def sensors_table(metrics: dict[str, dict]) -> str:
    """Tracking of both schemes with ideal sensors, the realistic preset and one period of
    delay, with the coupled check's largest controlled |z| and the speed estimates' RMS
    error (largest over the joints, motor / link side)."""
    lines = ["| scheme | sensors | workspace error, steady state max / RMS [mm] | joint RMS, "
             "steady state [mrad] j1 ... j6 | coupled check: largest controlled \\|z\\| / "
             "stuck-rotor mode growth [1/s] | speed estimate error RMS, worst joint, motor / "
             "link [rad/s] |",
             "|---|---|---|---|---|---|"]
    for name, label, sensors, _ in SENSOR_SCHEMES:
        m = metrics[f"sensors_{name}"]
        ss = m["steady_state"]
        c = m["controller"]["coupled_check"]
        growth = c.get("stuck_rotor_spring_mode", {}).get("mean_growth_rate_per_s")
        se = m.get("sensors", {}).get("speed_estimate_error_rms")
        est = ("exact" if se is None else
               f"{_g(max(se['motor_rad_s']), 2)} / {_g(max(se['link_rad_s']), 2)}")
        joint = " ".join(_g(1e3 * x) for x in ss["joint_error_rad"]["rms"])
        lines.append(f"| {label} | {sensors} | **{_g(ss['position_error_mm']['max'])}** / "
                     f"{_g(ss['position_error_mm']['rms'])} | {joint} | "
                     f"{c['largest_pole_magnitude_without_wrist3_spring_mode']:.4f} / "
                     f"{'-' if growth is None else f'{growth:+.2f}'} | {est} |")
    return "\n".join(lines)


def limits_sentence(m: dict) -> str:
    """Peak flexspline torques and input speeds of one run against the gear limits."""
    lim = m["limits"]
    peak = lim["flexspline_torque_peak_Nm"]
    tr = lim["repeated_peak_torque_TR_Nm"]
    speed, vmax = lim["input_speed_peak_rad_s"], lim["max_input_speed_rad_s"]
    joint_t, joint_t_max = peak, lim["joint_torque_limit_Nm"]
    dq, dq_max = lim["joint_speed_peak_rad_s"], lim["joint_speed_limit_rad_s"]
    exceeded = any(p > t for p, t in zip(peak, tr)) or any(
        v > w for v, w in zip(speed, vmax)) or any(
        p > t for p, t in zip(joint_t, joint_t_max)) or any(v > w for v, w in zip(dq, dq_max))
    k = max(range(len(speed)), key=lambda i: speed[i])
    head = "A gear or UR5 limit is exceeded" if exceeded else "No gear or UR5 limit is exceeded"
    return (f"{head} (peak flexspline torques {' / '.join(_g(x) for x in peak)} Nm against "
            f"TR {' / '.join(f'{x:g}' for x in sorted(set(tr), reverse=True))} Nm; peak motor "
            f"speed {speed[k]:.0f} rad/s on joint {k + 1} against its {vmax[k]:.0f} rad/s).")


def margins_sentence(m: dict) -> str:
    """The coupled check's largest controlled mode and the wrist-3 mode of one run."""
    c = m["controller"]["coupled_check"]
    w = c["wrist3_spring_mode"]
    return (f"largest controlled mode |z| = {c['largest_pole_magnitude_without_wrist3_spring_mode']:.4f}; "
            f"wrist-3 mode {max(w['closed_loop']):.6f} ({max(w['open_loop']):.6f} with the "
            "controller off)")


def blocks(metrics: dict[str, dict]) -> dict[str, str]:
    """Every docs block, by marker name."""
    report = metrics["report"]
    return {"results": results_table(metrics), "limits": limits_sentence(report),
            "margins": margins_sentence(report), "sensors": sensors_table(metrics)}


def _pattern(name: str) -> re.Pattern:
    return re.compile(rf"(<!-- readme_tables:{name} -->)(.*?)(<!-- /readme_tables:{name} -->)",
                      re.S)


def readme_blocks(text: str) -> dict[str, str]:
    """The text between each pair of markers in ``text`` (stripped), by marker name."""
    out = {}
    for name in NAMES:
        found = _pattern(name).search(text)
        out[name] = found.group(2).strip() if found else None
    return out


def doc_blocks(docs: Path = DOCS) -> dict[str, str]:
    """Every block of the docs pages (stripped), by marker name."""
    out = dict.fromkeys(NAMES)
    for page in sorted(docs.glob("*.md")):
        out.update({k: v for k, v in readme_blocks(page.read_text()).items() if v is not None})
    return out


def machine(base: Path) -> str:
    """The measured stamp: CPU model and count of this machine, the runs' date (UTC)."""
    import datetime
    import os
    import platform

    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    stamps = [p.stat().st_mtime for p in base.glob("*/metrics.json")]
    when = datetime.datetime.fromtimestamp(max(stamps), datetime.timezone.utc)
    return (f"Measured on {model}, {os.cpu_count()} CPUs, {when:%Y-%m-%d} (UTC), by "
            "`python scripts/readme_tables.py --simulate DIR --write`.")


def write_docs(new: dict[str, str], stamp: str, docs: Path = DOCS) -> list[Path]:
    """Write each block into the docs page that holds its markers, and ``stamp`` into the
    ``measured`` block of each such page."""
    written = []
    for page in sorted(docs.glob("*.md")):
        text = page.read_text()
        here = {k: v for k, v in new.items() if _pattern(k).search(text)}
        if here:
            page.write_text(replace_blocks(text, {**here, "measured": stamp}))
            written.append(page)
    missing = set(new) - {k for p in written for k in new if _pattern(k).search(p.read_text())}
    if missing:
        raise SystemExit(f"no docs page holds the block(s) {sorted(missing)}")
    return written


def replace_blocks(text: str, new: dict[str, str]) -> str:
    """``text`` with each marked block replaced by ``new[name]``."""
    for name, body in new.items():
        inline = "\n" not in body
        sep = "" if inline else "\n"
        text, n = _pattern(name).subn(lambda mt: f"{mt.group(1)}{sep}{body}{sep}{mt.group(3)}",
                                      text)
        if n != 1:
            raise SystemExit(f"a page has {n} '<!-- readme_tables:{name} -->' blocks, not 1")
    return text


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", type=Path, nargs="?", help="folder holding one run per scheme")
    ap.add_argument("--simulate", type=Path, metavar="DIR",
                    help="run the schemes into DIR first (ur5-hd simulate --no-plots)")
    ap.add_argument("--overwrite", action="store_true", help="with --simulate: replace runs")
    ap.add_argument("--write", action="store_true", help="write the blocks into docs/*.md")
    args = ap.parse_args()
    base = args.simulate or args.runs
    if base is None:
        ap.error("give a runs folder or --simulate DIR")
    if args.simulate:
        simulate(args.simulate, args.overwrite)
    new = blocks(load(base))
    for name, body in new.items():
        print(f"<!-- readme_tables:{name} -->\n{body}\n")
    if args.write:
        for page in write_docs(new, machine(base)):
            print(f"wrote {page}", file=sys.stderr)


if __name__ == "__main__":
    main()
