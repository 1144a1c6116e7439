"""``ur5-hd identify inertia|gravity``: run an experiment and write its files.

Both experiments write into one identify folder (default ``runs/identify-<scenario name>``),
each adding its own files: inertia.csv + inertia.npz, gravity.npz. The folder is checked
before the experiment runs; ``--overwrite`` replaces only the experiment's own files. The
folder is staged like every output folder (:func:`ur5_hd.io.staged_output_dir`, the other
experiment's files carried over), so an interrupt leaves it as it was.
"""

from __future__ import annotations

from pathlib import Path

from ur5_hd.config import load_scenario
from ur5_hd.io import check_shared_dir, staged_output_dir

#: Files each experiment writes into the identify folder.
FILES = {"inertia": ("inertia.csv", "inertia.npz"), "gravity": ("gravity.npz",)}
KIND = "identify"


def default_out(config) -> Path:
    """Default identify folder, shared by both experiments: ``runs/identify-<name>``."""
    return Path("runs") / f"identify-{config.name}"


def cli_identify(args) -> int:
    """``args.experiment`` in {inertia, gravity}; adds its files to the identify folder
    ``args.out`` (default :func:`default_out`), prints the summary."""
    from ur5_hd.identification import gravity, inertia
    from ur5_hd.outputs.text import format_gravity, format_inertia

    config = load_scenario(args.config, args.overrides).config
    use_cache = not args.no_cache
    out = Path(args.out) if args.out else default_out(config)
    files = FILES[args.experiment]
    check_shared_dir(out, KIND, files, args.overwrite)
    if args.experiment == "inertia":
        result = inertia.identify_inertia(config, use_cache=use_cache, quiet=args.quiet)
        text = format_inertia(result)
        write = lambda stage: inertia.write_inertia(stage, result)  # noqa: E731
    else:
        from ur5_hd.ik import solve_trajectory

        traj = solve_trajectory(config, use_cache=use_cache, quiet=args.quiet)
        result = gravity.identify_gravity(config, traj, use_cache=use_cache, quiet=args.quiet)
        text = format_gravity(result, config.identification.hold_start)
        write = lambda stage: gravity.write_gravity(stage, result)  # noqa: E731
    with staged_output_dir(out, KIND, args.overwrite, keep_except=files) as stage:
        write(stage)
    print(text)
    print("wrote " + ", ".join(str(out / name) for name in files))
    return 0
