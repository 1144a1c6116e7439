"""``DIR/sweep.html`` of a sweep: its runs against their keys, interactive, in one
self-contained page (the page machinery of :mod:`ur5_hd.outputs.html`).

* per headline metric, the metric against each swept parameter (one panel per parameter),
  coloured by grid point; a failed run (status other than ``complete``) is a red cross at
  the top of its panel;
* with two or more parameters, the complete runs in parallel coordinates (every parameter
  and headline metric an axis, coloured by the steady-state position error);
* the table of every run: index, status and message, the parameters, the headline metrics
  and the ``ur5-hd simulate --set ...`` command that reruns it as a run folder of its own
  (with its report.html). A click on a point scrolls to its row.
"""

from __future__ import annotations

import html
import math
import shlex
from pathlib import Path

import numpy as np

from ur5_hd.io import atomic_write_text
from ur5_hd.outputs.html import COLOURS, page, plot_divs, typed
from ur5_hd.sweep.figures import HEADLINE, grid_labels, with_derived


def _numeric(values) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _positions(values):
    """x values of a parameter (numbers as they are, text as category names)."""
    return ([float(v) for v in values] if _numeric(values) else [str(v) for v in values])


def _finite(x) -> float | None:
    try:
        x = float(x)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def metric_figure(rows: list[dict], params: list[str], col: str, label: str,
                  labels: dict[int, str]) -> dict:
    """``col`` against each parameter, one panel per parameter (see the module docstring)."""
    n = len(params)
    lay = {"title": {"text": label, "font": {"size": 14}}, "height": 380,
           "margin": {"l": 60, "r": 20, "t": 50, "b": 60}, "legend": {"orientation": "h"}}
    gap = 0.06
    w = (1 - gap * (n - 1)) / n
    ok = [r["status"] == "complete" for r in rows]
    y_all = [_finite(r.get(col)) for r, k in zip(rows, ok) if k]
    y_all = [y for y in y_all if y is not None]
    top = max(y_all) * 1.08 if y_all else 1.0
    data = []
    for a, p in enumerate(params):
        sfx = "" if a == 0 else str(a + 1)
        lay[f"xaxis{sfx}"] = {"domain": [a * (w + gap), a * (w + gap) + w],
                              "anchor": f"y{sfx}", "title": {"text": p}}
        lay[f"yaxis{sfx}"] = {"anchor": f"x{sfx}", **({"matches": "y"} if a else {})}
        for g, (gp, name) in enumerate(sorted(labels.items())):
            sel = [r for r, k in zip(rows, ok) if k and r["grid_point"] == gp
                   and _finite(r.get(col)) is not None]
            if sel:
                data.append({"type": "scatter", "mode": "markers", "name": name,
                             "legendgroup": name, "showlegend": a == 0,
                             "x": _positions([r[p] for r in sel]),
                             "y": typed([float(r[col]) for r in sel]),
                             "customdata": [int(r["index"]) for r in sel],
                             "marker": {"color": COLOURS[g % len(COLOURS)], "size": 7},
                             "hovertemplate": "run %{customdata}<br>%{x}: %{y}<extra></extra>",
                             **({} if a == 0 else {"xaxis": f"x{a + 1}", "yaxis": f"y{a + 1}"})})
        bad = [r for r, k in zip(rows, ok) if not k]
        if bad:
            data.append({"type": "scatter", "mode": "markers", "name": "failed (status)",
                         "legendgroup": "failed", "showlegend": a == 0,
                         "x": _positions([r[p] for r in bad]), "y": [top] * len(bad),
                         "customdata": [int(r["index"]) for r in bad],
                         "text": [f"{r['status']}: {r.get('message', '')}" for r in bad],
                         "marker": {"color": "red", "symbol": "x", "size": 10},
                         "hovertemplate": "run %{customdata}: %{text}<extra></extra>",
                         **({} if a == 0 else {"xaxis": f"x{a + 1}", "yaxis": f"y{a + 1}"})})
    return {"id": f"metric-{col}", "time": False, "data": data, "layout": lay}


def parallel_figure(rows: list[dict], params: list[str]) -> dict | None:
    """The complete runs in parallel coordinates, or None (fewer than two of them)."""
    done = [r for r in rows if r["status"] == "complete"]
    if len(done) < 2:
        return None
    dims = []
    for p in params:
        vals = [r[p] for r in done]
        if _numeric(vals):
            dims.append({"label": p, "values": [float(v) for v in vals]})
        else:
            cats = list(dict.fromkeys(str(v) for v in vals))
            dims.append({"label": p, "values": [cats.index(str(v)) for v in vals],
                         "tickvals": list(range(len(cats))), "ticktext": cats})
    for col, label in HEADLINE:
        vals = [_finite(r.get(col)) for r in done]
        if all(v is not None for v in vals):
            dims.append({"label": col, "values": vals})
    colour = [_finite(r.get("ss_pos_max_mm")) for r in done]
    line = ({"color": colour, "colorscale": "Viridis", "showscale": True,
             "colorbar": {"title": {"text": "ss_pos_max_mm"}}}
            if all(c is not None for c in colour) else {})
    return {"id": "parallel", "time": False,
            "data": [{"type": "parcoords", "dimensions": dims, "line": line}],
            "layout": {"title": {"text": "Complete runs: parameters and headline metrics",
                                 "font": {"size": 14}}, "height": 460,
                       "margin": {"l": 80, "r": 80, "t": 90, "b": 30}}}


def _cell(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.4g}"
    return html.escape(str(v))


def table_html(rows: list[dict], params: list[str], overrides: dict[int, tuple],
               spec_name: str) -> str:
    """The table of every run (see the module docstring)."""
    cols = [c for c, _ in HEADLINE]
    head = "".join(f"<th>{html.escape(c)}</th>"
                   for c in ["index", "status", *params, *cols, "rerun as a run folder"])
    body = []
    for r in rows:
        i = int(r["index"])
        sets = " ".join(f"--set {shlex.quote(s)}" for s in overrides.get(i, ()))
        cmd = f"ur5-hd simulate {sets} --out runs/{spec_name}-{i}".replace("  ", " ")
        status = html.escape(r["status"])
        if r["status"] != "complete" and r.get("message"):
            status = f"<span class='bad' title='{html.escape(str(r['message']))}'>{status}</span>"
        cells = [str(i), status, *(_cell(r[p]) for p in params),
                 *(_cell(r.get(c, float("nan"))) for c in cols), f"<code>{html.escape(cmd)}</code>"]
        body.append(f"<tr id='run-{i}'>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return (f"<table class='runs'><thead><tr>{head}</tr></thead><tbody>{''.join(body)}"
            "</tbody></table>")


def render(rows: list[dict], params: list[str], grid_names: list[str],
           overrides: dict[int, tuple], spec_name: str) -> str:
    rows = with_derived(rows)
    labels = grid_labels(rows, grid_names)
    figs = [metric_figure(rows, params, col, label, labels) for col, label in HEADLINE]
    par = parallel_figure(rows, params) if len(params) >= 2 else None
    figs += [par] if par else []
    counts = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    summary = ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))
    body = (f"<p>{len(rows)} runs: {html.escape(summary)}. A click on a point shows its row; "
            "each row's command reruns it as a run folder with its own report.html.</p>"
            f"{plot_divs(figs)}<h2>Runs</h2>"
            f"{table_html(rows, params, overrides, spec_name)}")
    return page(f"ur5-hd sweep {spec_name}", body, figs)


def write(folder: Path, rows: list[dict], params: list[str], grid_names: list[str],
          runs, spec_name: str) -> Path:
    """Write ``folder/sweep.html`` (atomically) for ``rows`` (the table's, sorted) of the
    expanded ``runs`` (their ``--set`` items make each row's command)."""
    overrides = {int(r.index): tuple(r.overrides) for r in runs}
    clean = [{k: (v.item() if isinstance(v, np.generic) else v) for k, v in r.items()}
             for r in rows]
    return atomic_write_text(Path(folder) / "sweep.html",
                             render(clean, params, grid_names, overrides, spec_name))
