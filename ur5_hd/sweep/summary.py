"""``DIR/summary.md`` of a sweep: what ran, how many runs ended how, per grid point the
median / worst of the headline metrics over the random draws, the worst runs, every failure
with its message, and the figures."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np

from ur5_hd.sweep.figures import HEADLINE, grid_labels, with_derived


def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "-"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def write(folder: Path, spec, rows: list[dict], n_runs: int, backend: str, wall: float,
          figures: list[Path]) -> Path:
    """Write ``folder/summary.md`` (atomically) and return its path."""
    from ur5_hd.io import atomic_write_text

    rows = with_derived(rows)
    grid_names = list(spec.grid)
    labels = grid_labels(rows, grid_names)
    status = Counter(r["status"] for r in rows)
    lines = [f"# Sweep `{spec.name}`", "",
             f"{len(rows)} of {n_runs} runs in the table ("
             + ", ".join(f"{n} {s}" for s, n in sorted(status.items())) + f"); "
             f"{spec.n_grid} grid point(s) x {max(spec.samples, 1)} draw(s), seed {spec.seed}, "
             f"accuracy {spec.accuracy or 'of the scenario'}; last session on {backend}, "
             f"{wall:.1f} s wall.", ""]
    if spec.set:
        lines += ["Every run: " + ", ".join(f"`--set {s}`" for s in spec.set), ""]
    lines += ["Parameters: " + ", ".join(
        f"`{n}` ({'grid' if n in spec.grid else 'random'}: {', '.join(f'`{k}`' for k in ks)}"
        + (", factor" if (n in spec.random and spec.random[n].scale)
           or (n in spec.grid and getattr(spec.grid[n], 'scale', False)) else "") + ")"
        for n, ks in spec.parameters()), ""]
    lines += ["## Per grid point (over the completed draws: median / worst)", "",
              "| grid point | runs ok | " + " | ".join(lab for _, lab in HEADLINE) + " |",
              "|---" * (len(HEADLINE) + 2) + "|"]
    for g in sorted(labels):
        sel = [r for r in rows if r["grid_point"] == g]
        okr = [r for r in sel if r["status"] == "complete"]
        cells = []
        for col, _ in HEADLINE:
            v = np.array([r.get(col, np.nan) for r in okr], float)
            v = v[np.isfinite(v)]
            cells.append(f"{np.median(v):.4g} / {v.max():.4g}" if v.size else "-")
        lines.append(f"| {labels[g]} | {len(okr)}/{len(sel)} | " + " | ".join(cells) + " |")
    params = [n for n, _ in spec.parameters()]
    okr = sorted((r for r in rows if r["status"] == "complete"
                  and np.isfinite(r.get("ss_pos_max_mm", np.nan))),
                 key=lambda r: -r["ss_pos_max_mm"])
    if okr:
        lines += ["", "## Largest steady-state position errors", "",
                  "| index | " + " | ".join(params) + " | ss max [mm] | whole-run max [mm] |",
                  "|---" * (len(params) + 3) + "|"]
        for r in okr[:5]:
            lines.append(f"| {r['index']} | " + " | ".join(_fmt(r[p]) for p in params)
                         + f" | {_fmt(r['ss_pos_max_mm'])} | {_fmt(r['pos_max_mm'])} |")
    bad = [r for r in rows if r["status"] != "complete"]
    lines += ["", "## Failures", ""]
    if not bad:
        lines.append("None.")
    else:
        lines += ["| index | status | " + " | ".join(params) + " | message |",
                  "|---" * (len(params) + 3) + "|"]
        for r in bad:
            msg = str(r["message"]).replace("|", "\\|")
            lines.append(f"| {r['index']} | {r['status']} | "
                         + " | ".join(_fmt(r[p]) for p in params) + f" | {msg} |")
    if figures:
        lines += ["", "## Figures", ""]
        lines += [f"![{p.stem}](figures/{p.name})" for p in figures]
    lines += ["", "Table: `results.parquet` / `results.csv` (one row per run, sorted by index); "
              "runs: `sweep.json`.", ""]
    return atomic_write_text(Path(folder) / "summary.md", "\n".join(lines))
