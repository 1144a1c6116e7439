#!/usr/bin/env python
"""Wall time of ``ur5-hd simulate`` end to end (the cold / warm targets of docs/accuracy.md:
< 15 s from an empty cache, < 5 s warm with figures).

Each repetition runs, as separate processes (Python start-up and imports included), the
default scenario (plus ``--set`` overrides) into a temporary folder: once with an empty
cache folder (``UR5_HD_CACHE``: trajectory, identification, gear experiments and LQR all
computed), then warm with figures, then warm with ``--no-plots``. Prints the medians and
every sample. The machine is shared: compare medians measured in one run.

    python scripts/bench_pipeline.py [--repeat 3] [--set key=value ...]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _simulate(cache: Path, out: Path, extra: list[str]) -> float:
    env = dict(os.environ, UR5_HD_CACHE=str(cache))
    cmd = [sys.executable, "-m", "ur5_hd.cli", "simulate", "--quiet", "--overwrite",
           "--out", str(out), *extra]
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    args = ap.parse_args()
    sets = [x for kv in args.overrides for x in ("--set", kv)]
    times: dict[str, list[float]] = {"cold": [], "warm": [], "warm --no-plots": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeat):
            cache = Path(tmp) / f"cache{r}"
            out = Path(tmp) / "run"
            times["cold"].append(_simulate(cache, out, sets))
            times["warm"].append(_simulate(cache, out, sets))
            times["warm --no-plots"].append(_simulate(cache, out, sets + ["--no-plots"]))
    for name, ts in times.items():
        print(f"ur5-hd simulate {name}: median {statistics.median(ts):.2f} s "
              f"({', '.join(f'{t:.2f}' for t in ts)})")


if __name__ == "__main__":
    main()
