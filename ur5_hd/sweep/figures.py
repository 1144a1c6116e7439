"""Figures of a sweep (``DIR/figures/*.png``).

* ``<metric>.png`` -- the metric against each swept parameter (one panel per parameter),
  coloured by grid point; a failed run (status other than complete) is a red cross at the
  top of the panel (it has no metric);
* ``histograms.png`` -- with random parameters: the distribution of each headline metric
  over the draws, one histogram per grid point.

A parameter with text values (e.g. ``control.feedforward``) is drawn at evenly spaced
categories. A metric spanning more than a factor 30 is drawn on a log axis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

#: (column, axis label): the headline metrics drawn
HEADLINE = (("ss_pos_max_mm", "steady-state position error max [mm]"),
            ("pos_max_mm", "whole-run position error max [mm]"),
            ("ori_max_mrad", "orientation error max [mrad]"),
            ("tau_spring_over_TR_max", "peak flexspline torque / TR (worst joint) [1]"),
            ("motor_speed_over_max", "peak motor speed / max input speed [1]"),
            ("pole_max_controlled", "largest closed-loop pole |z| (controlled modes) [1]"))


def with_derived(rows: list[dict]) -> list[dict]:
    """Rows with ``tau_spring_over_TR_max`` (the worst joint's peak over TR [1])."""
    out = []
    for r in rows:
        r = dict(r)
        v = [r.get(f"tau_spring_over_TR_{j}") for j in range(1, 7)]
        v = [x for x in v if x is not None and np.isfinite(x)]
        r["tau_spring_over_TR_max"] = max(v) if v else float("nan")
        out.append(r)
    return out


def _positions(values):
    """x positions of a parameter's values and the category labels (None if numeric)."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return np.array(values, float), None
    cats = list(dict.fromkeys(str(v) for v in values))
    return np.array([cats.index(str(v)) for v in values], float), cats


def grid_labels(rows, grid_names) -> dict[int, str]:
    labels = {}
    for r in rows:
        labels.setdefault(r["grid_point"], ", ".join(f"{n}={r[n]}" for n in grid_names) or "all")
    return labels


def draw(folder: Path, rows: list[dict], params: list[str], grid_names: list[str],
         random_names: list[str], dpi: int = 100) -> list[Path]:
    """Write the figures of ``rows`` into ``folder/figures``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ur5_hd.io import atomic_write_bytes

    rows = with_derived(rows)
    fig_dir = Path(folder) / "figures"
    fig_dir.mkdir(exist_ok=True)
    labels = grid_labels(rows, grid_names)
    cmap = plt.get_cmap("tab10")
    colour = {g: cmap(i % 10) for i, g in enumerate(sorted(labels))}
    ok = [r["status"] == "complete" for r in rows]
    written = []

    def save(fig, name):
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        plt.close(fig)
        written.append(atomic_write_bytes(fig_dir / name, buf.getvalue()))

    for col, label in HEADLINE:
        y = np.array([r.get(col, np.nan) for r in rows], float)
        fig, axes = plt.subplots(1, len(params), figsize=(4.2 * len(params), 3.6), squeeze=False)
        finite = y[np.isfinite(y)]
        log = finite.size and finite.min() > 0 and finite.max() / finite.min() > 30
        top = finite.max() * (1.6 if log else 1.08) if finite.size else 1.0
        for ax, p in zip(axes[0], params):
            x, cats = _positions([r[p] for r in rows])
            jitter = 0.0 if cats is None else 0.08
            for g in sorted(labels):
                sel = np.array([r["grid_point"] == g and k for r, k in zip(rows, ok)])
                if sel.any():
                    off = jitter * (list(sorted(labels)).index(g) - (len(labels) - 1) / 2)
                    ax.scatter(x[sel] + off, y[sel], s=18, color=colour[g], label=labels[g])
            bad = ~np.array(ok)
            if bad.any():
                ax.scatter(x[bad], np.full(bad.sum(), top), marker="x", color="red", s=40,
                           label="failed (status)")
            if cats is not None:
                ax.set_xticks(range(len(cats)), cats, rotation=15)
            if log:
                ax.set_yscale("log")
            ax.set_xlabel(p, fontsize=8)
            ax.grid(alpha=0.3)
        axes[0][0].set_ylabel(label, fontsize=8)
        handles, names = axes[0][0].get_legend_handles_labels()
        if len(labels) > 1 or any(not k for k in ok):
            fig.legend(handles, names, loc="upper center", ncol=min(4, len(names)), fontsize=7)
        fig.tight_layout(rect=(0, 0, 1, 0.88 if len(labels) > 1 else 1))
        save(fig, f"{col}.png")

    if random_names:
        fig, axes = plt.subplots(2, 3, figsize=(13, 7), squeeze=False)
        for ax, (col, label) in zip(axes.ravel(), HEADLINE):
            for g in sorted(labels):
                v = np.array([r.get(col, np.nan) for r, k in zip(rows, ok)
                              if k and r["grid_point"] == g], float)
                v = v[np.isfinite(v)]
                if v.size:
                    ax.hist(v, bins=max(5, min(30, v.size // 2)), alpha=0.6, color=colour[g],
                            label=labels[g])
            ax.set_xlabel(label, fontsize=8)
            ax.set_ylabel("runs", fontsize=8)
            ax.grid(alpha=0.3)
        handles, names = axes[0][0].get_legend_handles_labels()
        if handles:
            fig.legend(handles, names, loc="upper center", ncol=min(4, len(names)), fontsize=7)
        fig.tight_layout(rect=(0, 0, 1, 0.92))
        save(fig, "histograms.png")
    return written
