"""``ur5-hd analyze frequency``: every joint's frequency response and the loop's margins
(:mod:`ur5_hd.analysis.frequency`)."""

from __future__ import annotations

import time
from pathlib import Path

from ur5_hd.config import load_scenario


def cli_analyze(args) -> int:
    """``ur5-hd analyze frequency``."""
    from ur5_hd.analysis.frequency import analyze, write
    from ur5_hd.io import check_output_dir, timestamped

    sc = load_scenario(args.config, args.overrides)
    out = Path(args.out) if args.out is not None else timestamped(f"frequency-{sc.config.name}")
    check_output_dir(out, args.overwrite)
    t0 = time.perf_counter()
    res = analyze(sc.config, use_cache=not args.no_cache, quiet=args.quiet, time_s=args.time)
    write(res, out, args.overwrite, sc.config, figures=not args.no_plots)
    print(f"analyzed {len(res.summary['joints'])} joints in {time.perf_counter() - t0:.1f} s; "
          f"wrote {out}")
    return 0
