#!/usr/bin/env python
"""Speed of ``ur5-hd sweep``: the parallel backends against the same runs one after another.

A 16-run sweep of the default scenario (both feedforward schemes x 8 draws of joint 1's
input weight control.lqr_r.0, x0.5 ... x2: the runs share one IK and identification, each
has its own LQR design and coupled check) is timed

1. one after another in this process (``run_row`` per run, the cache warm: the baseline);
2. on the process pool with ``--workers`` workers (default 2);
3. on a Dask LocalCluster of as many workers (``--dask-local``; the cluster's start-up is
   timed separately and not counted);

each ``--repeat`` times, interleaved, after one untimed pass that warms the cache (IK,
identification, the LQR gains of every draw). Each repeat also measures what the machine
gives two processes at that moment (:func:`capacity`: a fixed MuJoCo workload, two copies
at once against one alone; 0.5 with two free cores): on a shared machine that is the best
pool / serial ratio reachable in the same session. It prints the medians and the ratios pool /
serial (target <= 0.6 with 2 workers) and Dask / pool (target within 15 %), and the per-run
overhead outside the closed loop, ``wall_s - loop_wall_s`` of the serial rows (median;
target < 0.5 s warm). The load average is printed: on a shared machine the figures are
noisy, the ratios measured in one session are what counts.

    python scripts/bench_sweep.py [--repeat 2] [--workers 2] [--accuracy fast]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from ur5_hd.sweep import backends, execute, expand, spec, table
from ur5_hd.sweep.run import run_row

SPEC = {"name": "bench",
        "grid": {"control.feedforward": ["report", "inverse_dynamics"]},
        "random": {"control.lqr_r.0": {"distribution": "loguniform", "low": 0.5, "high": 2.0,
                                       "scale": True}},
        "samples": 8, "seed": 0}


def _spin(seconds_of_work: int) -> float:
    """A fixed CPU-bound workload (bare MuJoCo steps of the arm); its wall time [s]."""
    import mujoco

    from ur5_hd.arm import make_arm

    arm = make_arm()
    t0 = time.perf_counter()
    mujoco.mj_step(arm.model, arm.data, 20000 * seconds_of_work)
    return time.perf_counter() - t0


def capacity(workers: int) -> float:
    """What the machine gives ``workers`` processes right now: the wall time of ``workers``
    copies of a fixed workload run at once over that of one copy alone, divided by
    ``workers`` (0.5 for two free cores, 1.0 when they get one core between them): the
    best ratio a pool of that size can reach in this session."""
    import multiprocessing as mp

    one = _spin(1)
    with mp.get_context("forkserver").Pool(workers) as pool:
        t0 = time.perf_counter()
        pool.map(_spin, [1] * workers)
        together = time.perf_counter() - t0
    return together / one / workers


def timed_backend(runs, make, folder: Path, params) -> tuple[float, list[dict]]:
    backend = make()
    try:
        tab = table.Table(folder, params)
        t0 = time.perf_counter()
        execute.execute(runs, None, backend, tab, quiet=True)
        return time.perf_counter() - t0, tab.sorted_rows()
    finally:
        backend.close()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--accuracy", default="fast", choices=["converged", "fast"])
    args = ap.parse_args()
    sp = spec.parse_spec({**SPEC, "accuracy": args.accuracy})
    runs = expand.expand(sp)
    params = [n for n, _ in sp.parameters()]
    print(f"{len(runs)} runs (accuracy {args.accuracy}); load average before: "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}; usable cores "
          f"{backends.usable_cores()}")
    t0 = time.perf_counter()
    for r in runs:                                          # warm the cache, untimed
        row = run_row(list(r.overrides))
        assert row["status"] == "complete", row["message"]
    print(f"warm-up pass {time.perf_counter() - t0:.1f} s")
    serial, pool, dask, overhead, start, cap = [], [], [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeat):
            t0 = time.perf_counter()
            rows = [run_row(list(r.overrides)) for r in runs]
            serial.append(time.perf_counter() - t0)
            overhead += [r["wall_s"] - r["loop_wall_s"] for r in rows]
            w, _ = timed_backend(runs, lambda: backends.ProcessPool(args.workers),
                                 Path(tmp) / f"p{k}", params)
            pool.append(w)
            t0 = time.perf_counter()
            b = backends.DaskBackend(local=args.workers)
            start.append(time.perf_counter() - t0)
            w, _ = timed_backend(runs, lambda: b, Path(tmp) / f"d{k}", params)
            dask.append(w)
            cap.append(capacity(args.workers))
            print(f"repeat {k + 1}: serial {serial[-1]:.1f} s, pool {pool[-1]:.1f} s, "
                  f"dask {dask[-1]:.1f} s (cluster start {start[-1]:.1f} s); load "
                  f"{os.getloadavg()[0]:.2f}; machine capacity ratio {cap[-1]:.2f}")
    med = statistics.median
    print(f"median wall [s]: serial {med(serial):.2f}, pool ({args.workers} workers) "
          f"{med(pool):.2f}, Dask LocalCluster ({args.workers}) {med(dask):.2f}")
    print(f"ratio pool / serial: {med(pool) / med(serial):.3f} (per repeat "
          f"{', '.join(f'{p / s:.3f}' for p, s in zip(pool, serial))}; target <= 0.6)")
    print(f"machine capacity ratio (fixed workload, {args.workers} copies at once / one alone "
          f"/ {args.workers}; 0.5 = two free cores): median {med(cap):.3f} (per repeat "
          f"{', '.join(f'{c:.3f}' for c in cap)})")
    print(f"ratio Dask / pool: {med(dask) / med(pool):.3f} (per repeat "
          f"{', '.join(f'{d / p:.3f}' for d, p in zip(dask, pool))}; target within 15 %)")
    print(f"per-run overhead outside the loop (warm, serial): median {med(overhead):.3f} s, "
          f"max {max(overhead):.3f} s (target < 0.5 s)")


if __name__ == "__main__":
    main()
