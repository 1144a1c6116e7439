"""``ur5-hd simulate``: the whole pipeline into a run folder (:mod:`ur5_hd.pipeline`)."""

from __future__ import annotations

from ur5_hd.config import load_scenario


def cli_simulate(args) -> int:
    """Run :func:`ur5_hd.pipeline.run_folder` and say what it wrote."""
    from ur5_hd.pipeline import run_folder

    sc = load_scenario(args.config, args.overrides)
    out = run_folder(sc, args.out, overwrite=args.overwrite, use_cache=not args.no_cache,
                     quiet=args.quiet, plots=not args.no_plots, video=args.video)
    extra = [f"{len(list((out / 'figures').glob('*.png')))} figures"] \
        if (out / "figures").is_dir() else []
    extra += [f for f in ("report.md", "report.html", "video.mp4") if (out / f).is_file()]
    print(f"wrote {out}" + (f" (with {', '.join(extra)})" if extra else ""))
    return 0
