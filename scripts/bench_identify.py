"""Benchmark of ``ur5-hd identify`` (targets: both experiments < 10 s, a cached rerun
< 1 s).

Prints medians over ``--repeat`` runs of

* the two CLI commands end to end (``ur5-hd identify inertia`` + ``ur5-hd identify gravity``,
  separate processes, so Python start-up and imports are included) with an empty cache (this
  includes the IK of the reference trajectory) and again with the cache filled;
* in-process: identify_inertia and identify_gravity without the cache (the trajectory
  solved beforehand), and the same calls reading the cache.

The machine is shared: compare the ratios measured in the same run rather than absolute
numbers. Usage: python scripts/bench_identify.py [--repeat 3]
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


def _cli(cache: Path, out: Path) -> float:
    env = dict(os.environ, UR5_HD_CACHE=str(cache))
    t0 = time.perf_counter()
    for exp in ("inertia", "gravity"):
        subprocess.run([sys.executable, "-m", "ur5_hd.cli", "identify", exp, "--quiet",
                        "--out", str(out / exp), "--overwrite"], env=env, check=True,
                       stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    cold, warm = [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            cold.append(_cli(tmp / "cache", tmp))
            warm.append(_cli(tmp / "cache", tmp))

    from ur5_hd.config import load_scenario
    from ur5_hd.identification import identify_gravity, identify_inertia
    from ur5_hd.ik import solve_trajectory

    config = load_scenario().config
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["UR5_HD_CACHE"] = tmp
        traj = solve_trajectory(config)
        inertia = [_timed(lambda: identify_inertia(config, use_cache=False))
                   for _ in range(args.repeat)]
        gravity = [_timed(lambda: identify_gravity(config, traj, use_cache=False))
                   for _ in range(args.repeat)]
        identify_inertia(config)
        identify_gravity(config, traj)
        hit = [_timed(lambda: (identify_inertia(config), identify_gravity(config, traj)))
               for _ in range(args.repeat)]

    med = statistics.median
    print(f"median of {args.repeat} runs [s]")
    print(f"  CLI identify inertia + gravity, empty cache (incl. IK): {med(cold):7.3f}  (target < 10)")
    print(f"  CLI identify inertia + gravity, cached rerun:           {med(warm):7.3f}  (target < 1)")
    print(f"  identify_inertia, no cache:                             {med(inertia):7.3f}")
    print(f"  identify_gravity, no cache ({config.identification.hold_samples} holds):"
          f"{med(gravity):22.3f}")
    print(f"  both from the cache (in process):                       {med(hit):7.3f}")
    print(f"  ratio cold / cached CLI: {med(cold) / med(warm):.1f}")


if __name__ == "__main__":
    main()
