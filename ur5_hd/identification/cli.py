"""``ur5-hd identify inertia|gravity|stiffness|transmission``: run an experiment and write
its files.

Every experiment writes into one identify folder (default ``runs/identify-<scenario name>``),
each adding its own files: inertia.csv + inertia.npz, gravity.npz, stiffness.npz +
stiffness.png (the torque-torsion loops, like the seed's Figure 8), transmission.npz +
transmission.png. The folder is checked before the experiment runs; ``--overwrite``
replaces only the experiment's own files.
"""

from __future__ import annotations

from pathlib import Path

from ur5_hd.config import load_scenario
from ur5_hd.io import check_shared_dir, prepare_shared_dir

#: Files each experiment writes into the identify folder.
FILES = {"inertia": ("inertia.csv", "inertia.npz"), "gravity": ("gravity.npz",),
         "stiffness": ("stiffness.npz", "stiffness.png"),
         "transmission": ("transmission.npz", "transmission.png")}
KIND = "identify"


def default_out(config) -> Path:
    """Default identify folder, shared by both experiments: ``runs/identify-<name>``."""
    return Path("runs") / f"identify-{config.name}"


def cli_identify(args) -> int:
    """CLI handler: ``args.experiment`` in :data:`FILES`; adds its files to the identify
    folder ``args.out`` (default :func:`default_out`), prints the summary."""
    from ur5_hd.identification import gravity, inertia

    config = load_scenario(args.config, args.overrides).config
    use_cache = not args.no_cache
    out = Path(args.out) if args.out else default_out(config)
    files = FILES[args.experiment]
    check_shared_dir(out, KIND, files, args.overwrite)
    if args.experiment == "inertia":
        result = inertia.identify_inertia(config, use_cache=use_cache, quiet=args.quiet)
        directory = prepare_shared_dir(out, KIND, files, args.overwrite)
        written = inertia.write_inertia(directory, result)
        text = inertia.summary(result)
    elif args.experiment in ("stiffness", "transmission"):
        return _gear_experiment(args, config, out, files, use_cache)
    else:
        from ur5_hd.ik import solve_trajectory

        traj = solve_trajectory(config, use_cache=use_cache, quiet=args.quiet)
        result = gravity.identify_gravity(config, traj, use_cache=use_cache, quiet=args.quiet)
        directory = prepare_shared_dir(out, KIND, files, args.overwrite)
        written = (gravity.write_gravity(directory, result),)
        text = gravity.summary(result, config.identification.hold_start)
    print(text)
    print("wrote " + ", ".join(str(f) for f in written))
    return 0


def _gear_experiment(args, config, out: Path, files: tuple[str, ...], use_cache: bool) -> int:
    """``identify stiffness|transmission``: the experiment's npz and its figure."""
    from matplotlib import rc_context

    from ur5_hd.identification import stiffness, transmission
    from ur5_hd.outputs import plots

    mod = stiffness if args.experiment == "stiffness" else transmission
    run = (stiffness.identify_stiffness if mod is stiffness
           else transmission.identify_transmission)
    arrays = run(config, use_cache=use_cache, quiet=args.quiet)
    directory = prepare_shared_dir(out, KIND, files, args.overwrite)
    write = stiffness.write_stiffness if mod is stiffness else transmission.write_transmission
    npz = write(directory, arrays)
    draw = plots.fig_stiffness if mod is stiffness else plots.fig_transmission
    with rc_context(plots.RC):
        png = plots.save_figure(draw(arrays, config.robot, plots.Style.of(config.output)),
                                directory / files[1])
    print(mod.summary(arrays, config.robot))
    print(f"wrote {npz}, {png}")
    return 0
