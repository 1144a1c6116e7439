"""``ur5-hd simulate``: the whole pipeline into a run folder (:mod:`ur5_hd.pipeline`)."""

from __future__ import annotations

from functools import partial
from pathlib import Path

from ur5_hd.config import Scenario, load_scenario


def simulate_run(sc: Scenario, out: Path | None = None, *, overwrite: bool = False,
                 use_cache: bool = True, quiet: bool = False, plots: bool = True,
                 video: bool = False) -> Path:
    """:func:`ur5_hd.pipeline.run_folder` with its figures and report (unless ``plots`` is
    False or ``output.figures`` false) and video (``video``), the gears' experiments and
    the figures in forked workers (:mod:`ur5_hd.commands.parallel`); the run folder."""
    from ur5_hd.commands.parallel import forked_map, forked_start
    from ur5_hd.outputs.report import draw_run
    from ur5_hd.pipeline import run_folder

    figures = plots and sc.config.output.figures
    draw = (partial(draw_run, figures=figures, video=video, quiet=quiet, mapper=forked_map())
            if figures or video else None)
    return run_folder(sc, out, overwrite=overwrite, use_cache=use_cache, quiet=quiet,
                      start=forked_start, draw=draw)


def cli_simulate(args) -> int:
    """Run :func:`simulate_run` and say what it wrote."""
    sc = load_scenario(args.config, args.overrides)
    out = simulate_run(sc, args.out, overwrite=args.overwrite, use_cache=not args.no_cache,
                       quiet=args.quiet, plots=not args.no_plots, video=args.video)
    extra = [f"{len(list((out / 'figures').glob('*.png')))} figures"] \
        if (out / "figures").is_dir() else []
    extra += [f for f in ("report.md", "report.html", "video.mp4") if (out / f).is_file()]
    print(f"wrote {out}" + (f" (with {', '.join(extra)})" if extra else ""))
    return 0
