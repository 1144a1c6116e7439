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
    from ur5_hd.pipeline import inputs

    import math

    from ur5_hd.errors import ConfigError
    from ur5_hd.trajectory import duration

    sc = load_scenario(args.config, args.overrides)
    t_end = duration(sc.config.trajectory)
    if not (math.isfinite(args.time) and 0.0 <= args.time <= t_end):
        raise ConfigError("--time", args.time, f"a time on the reference, 0 .. {t_end:g} s")
    out = Path(args.out) if args.out is not None else timestamped(f"frequency-{sc.config.name}")
    check_output_dir(out, args.overwrite)
    t0 = time.perf_counter()
    use_cache = not args.no_cache
    inp = inputs(sc.config, use_cache, args.quiet)
    res = analyze(sc.config, inp, use_cache=use_cache, quiet=args.quiet, time_s=args.time)
    from ur5_hd.outputs.bode_html import write_bode_html

    write(res, out, args.overwrite, sc.config, figures=not args.no_plots,
          draw=write_bode_html)                         # frequency.html with the figures
    print(f"analyzed {len(res.summary['joints'])} joints in {time.perf_counter() - t0:.1f} s; "
          f"wrote {out}")
    return 0
