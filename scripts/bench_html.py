#!/usr/bin/env python
"""Load time of a run's report.html in headless Chromium against a plain Plotly page of the
same size with six plots (the issue's yardstick: at most 1.5 x).

The plain page is ``plotly.io.to_html`` of six line plots of random data, as many points as
make it as large as the report (plotly.js embedded once in both). Each page is loaded
``--repeat`` times, alternating, each in a new tab with the network off; the time is
``performance.now()`` when the page's last plot is drawn (the report: its
``window.ur5Report.done``; the plain page: six ``.js-plotly-plot`` elements, polled every
animation frame). Prints both medians, their ratio, every sample, the report's size and
the machine (CPUs, load average).

    python scripts/bench_html.py [--run DIR] [--repeat 3]

Without ``--run`` it runs ``ur5-hd simulate`` (default scenario) into a temporary folder.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import browser  # noqa: E402  (tests/browser.py: Chromium with the network off)

TIMEOUT_MS = 300_000


def plain_page(size: int, path: Path) -> Path:
    """Six Plotly line plots, plotly.js once, about ``size`` bytes."""
    import plotly.graph_objects as go
    import plotly.io as pio

    rng = np.random.default_rng(0)

    def text(n: int) -> str:
        figs = [go.Figure(go.Scatter(x=np.arange(n, dtype=np.float32),
                                     y=rng.standard_normal(n).astype(np.float32)))
                for _ in range(6)]
        parts = [pio.to_html(f, include_plotlyjs=(i == 0), full_html=False)
                 for i, f in enumerate(figs)]
        return "<!DOCTYPE html><html><body>" + "".join(parts) + "</body></html>"

    a, b = len(text(1000).encode()), len(text(2000).encode())   # linear in the points
    n = max(10, round(1000 + (size - a) * 1000 / (b - a)))
    path.write_text(text(n))
    return path


def load_ms(b, path: Path, report: bool) -> float:
    page, messages, blocked = browser.open_offline(b, path)
    try:
        if report:
            h = page.wait_for_function("window.ur5Report && window.ur5Report.done "
                                       "&& window.ur5Report.lastDrawnMs", timeout=TIMEOUT_MS)
        else:
            h = page.wait_for_function("document.querySelectorAll('.js-plotly-plot').length >= 6"
                                       " && performance.now()", polling="raf",
                                       timeout=TIMEOUT_MS)
        errors = [m for m in messages if m[0] in ("error", "pageerror")]
        if errors or blocked:
            raise SystemExit(f"{path}: console errors {errors}, blocked requests {blocked}")
        return float(h.json_value())
    finally:
        page.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, default=None)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    why = browser.unavailable()
    if why:
        raise SystemExit(f"bench_html: {why}")
    with tempfile.TemporaryDirectory() as tmp:
        run = args.run
        if run is None:
            run = Path(tmp) / "run"
            subprocess.run([sys.executable, "-m", "ur5_hd.cli", "simulate", "--quiet",
                            "--out", str(run)], check=True, stdout=subprocess.DEVNULL)
        report = run / "report.html"
        size = report.stat().st_size
        plain = plain_page(size, Path(tmp) / "plain.html")
        plain_size = plain.stat().st_size
        samples = {"report": [], "plain": []}
        with browser.browser() as b:
            for _ in range(args.repeat):
                samples["plain"].append(load_ms(b, plain, False))
                samples["report"].append(load_ms(b, report, True))
    med = {k: statistics.median(v) for k, v in samples.items()}
    print(f"report.html {size / 1e6:.2f} MB; plain page {plain_size / 1e6:.2f} MB "
          f"(six plots); {os.cpu_count()} CPUs, load average "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    for k in ("report", "plain"):
        print(f"{k:7s} median {med[k] / 1e3:.2f} s to the last plot drawn; samples "
              + " ".join(f"{x / 1e3:.2f}" for x in samples[k]))
    print(f"ratio report / plain: {med['report'] / med['plain']:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
