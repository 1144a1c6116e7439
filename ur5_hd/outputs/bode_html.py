"""``DIR/frequency.html`` of ``ur5-hd analyze frequency``: the Bode plots of every joint in
one self-contained interactive page (the page machinery of :mod:`ur5_hd.outputs.html`).

Per joint, magnitude [dB] and phase [deg] against frequency [Hz] (log axis) of the
responses from the motor torque tau_w to the motor angle q_w and to the link angle q:
simulated on the flexible arm with the other joints held, the report's 4-state model, and
simulated with the other joints under their feedback (``frequency.npz``); then the
per-joint summary of ``frequency.json`` (resonances, anti-resonances, margins) as a table.

Display decimation: the frequency axis is cut into :data:`LOG_BUCKETS` buckets equal on a
log scale, and each bucket keeps, for every response, the samples of its smallest and its
largest magnitude (the union, so that every trace is drawn at the same frequencies): the
resonance peaks and anti-resonance notches survive at any width of the plot.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ur5_hd.config import N_JOINTS
from ur5_hd.io import atomic_write_text
from ur5_hd.outputs.html import _flat_table, page, plot_divs, typed
from ur5_hd.outputs.plots import JOINT_NAMES

#: log-spaced frequency buckets of the display decimation (see the module docstring)
LOG_BUCKETS = 400
#: (npz key suffix, legend name, line dash) of the three responses drawn for each output
CASES = (("sim", "simulated, others held", None), ("model", "4-state model", "dash"),
         ("coupled", "simulated, others controlled", "dot"))
OUTPUTS = (("H_motor", "q_w / tau_w", "#1f77b4"), ("H_link", "q / tau_w", "#d62728"))


def keep(freq: np.ndarray, mags: list[np.ndarray], buckets: int = LOG_BUCKETS) -> np.ndarray:
    """Sorted indices of the samples to draw (see the module docstring)."""
    f = np.asarray(freq, float)
    if len(f) <= 2 * buckets:
        return np.arange(len(f))
    edges = np.geomspace(f.min(), f.max() * (1 + 1e-12), buckets + 1)
    which = np.clip(np.searchsorted(edges, f, side="right") - 1, 0, buckets - 1)
    out = {0, len(f) - 1}
    for m in mags:
        m = np.asarray(m, float)
        for b in np.unique(which):
            idx = np.nonzero(which == b)[0]
            out.add(int(idx[np.argmin(m[idx])]))
            out.add(int(idx[np.argmax(m[idx])]))
    return np.array(sorted(out))


def joint_figure(z: dict, j: int) -> dict:
    """Joint ``j``'s magnitude and phase of both responses, three cases each."""
    f = np.asarray(z["freq_hz"], float)
    series = [(out, case) for out, _, _ in OUTPUTS for case, _, _ in CASES
              if f"{out}_{case}" in z]
    k = keep(f, [np.abs(z[f"{o}_{c}"][:, j]) for o, c in series])
    data = []
    for (out, label, colour) in OUTPUTS:
        for case, name, dash in CASES:
            key = f"{out}_{case}"
            if key not in z:
                continue
            H = np.asarray(z[key][:, j])[k]
            common = {"type": "scatter", "mode": "lines", "x": typed(f[k]),
                      "legendgroup": f"{out}{case}", "line": {"color": colour, "width": 1.3}}
            if dash:
                common["line"]["dash"] = dash
            data.append({**common, "name": f"{label}: {name}",
                         "y": typed(20 * np.log10(np.maximum(np.abs(H), 1e-300)))})
            data.append({**common, "name": f"{label}: {name}", "showlegend": False,
                         "y": typed(np.rad2deg(np.unwrap(np.angle(H)))),
                         "xaxis": "x2", "yaxis": "y2"})
    lay = {"title": {"text": f"Joint {j + 1} ({JOINT_NAMES[j]}): from the motor torque tau_w",
                     "font": {"size": 14}}, "height": 560,
           "margin": {"l": 70, "r": 20, "t": 50, "b": 45},
           "xaxis": {"type": "log", "domain": [0, 1], "anchor": "y", "matches": "x2",
                     "showticklabels": False},
           "yaxis": {"domain": [0.55, 1], "title": {"text": "magnitude [dB rad/Nm]"}},
           "xaxis2": {"type": "log", "anchor": "y2", "title": {"text": "frequency [Hz]"}},
           "yaxis2": {"domain": [0, 0.45], "title": {"text": "phase [deg]"}}}
    return {"id": f"bode-{j + 1}", "time": False, "data": data, "layout": lay}


def render(folder: Path) -> str:
    folder = Path(folder)
    with np.load(folder / "frequency.npz") as npz:
        z = {k: npz[k] for k in npz.files}
    summary = json.loads((folder / "frequency.json").read_text())
    n = int(np.shape(z["H_link_sim"])[1]) if "H_link_sim" in z else N_JOINTS
    figs = [joint_figure(z, j) for j in range(n)]
    body = (f"{plot_divs(figs)}<section><h2>Summary (frequency.json)</h2>"
            f"{_flat_table(summary, 'resonances, anti-resonances and margins per joint')}"
            "</section>")
    return page(f"ur5-hd frequency responses {folder.name}", body, figs)


def write_bode_html(folder: str | Path) -> Path:
    """Write ``folder/frequency.html`` (atomically) from its frequency.npz and .json."""
    return atomic_write_text(Path(folder) / "frequency.html", render(Path(folder)))
