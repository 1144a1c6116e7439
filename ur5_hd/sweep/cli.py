"""``ur5-hd sweep SPEC.yaml [--out DIR] [--workers N] [--scheduler ADDRESS | --dask-local N]
[--resume] [--quiet] [--overwrite]``.

Checks the spec and every grid point's scenario before computing, then computes the runs
missing from ``DIR`` (all of them unless ``--resume``) on the chosen backend, writing the
table as rows finish, then the figures, ``summary.md`` and ``sweep.html``. ``DIR`` (default
``runs/sweep-<name>-<UTC time>``) carries the ur5-hd marker (kind ``sweep``): an existing
one is replaced only with ``--overwrite``, continued only with ``--resume`` (and only if it
holds the same expanded runs). Ctrl-C stops the workers and leaves the table of the rows
finished so far; ``--resume`` computes the rest.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ur5_hd.errors import ConfigError
from ur5_hd.progress import say


def add_parser(sub) -> None:
    p = sub.add_parser("sweep", help="many runs over a grid / random draws of config keys, "
                                     "on all cores or a Dask cluster, into one table")
    p.add_argument("spec", type=Path, help="sweep spec YAML (see docs/sweeps.md; its JSON "
                                            "Schema: ur5-hd schema sweep)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default runs/sweep-<name>-<UTC time>)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: one per usable core)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on an existing Dask scheduler, e.g. tcp://host:8786")
    g.add_argument("--dask-local", type=int, default=None, metavar="N",
                   help="run on a Dask LocalCluster of N worker processes")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in --out: compute only the missing rows")
    p.add_argument("--overwrite", action="store_true", help="replace the output folder")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    p.set_defaults(handler="ur5_hd.sweep.cli:cli_sweep")


def _prepare_folder(out: Path, resume: bool, overwrite: bool, runs, spec_data) -> None:
    from ur5_hd import io
    from ur5_hd.sweep import table as T

    if resume and overwrite:
        raise ConfigError("--resume", True, "either --resume or --overwrite")
    if resume:
        kind = io.output_kind(out)
        if kind != "sweep":
            raise ConfigError("--resume", str(out), "an existing sweep folder written by "
                              "ur5-hd sweep (give it with --out)")
        T.check_resume(out, runs)
        return
    io.prepare_output_dir(out, overwrite, kind="sweep")
    T.write_runs(out, runs, spec_data)


def cli_sweep(args) -> int:
    from ur5_hd.config import read_yaml
    from ur5_hd.io import timestamped
    from ur5_hd.sweep import backends, execute, expand, figures, spec, summary, table

    data = read_yaml(args.spec)
    sp = spec.parse_spec(data, str(args.spec))
    scenario = spec.scenario_path(sp, args.spec)
    runs = expand.expand(sp, scenario)
    expand.check_keys(sp, scenario)
    if args.resume and args.out is None:
        raise ConfigError("--resume", True, "with --out DIR, the folder of the sweep to continue")
    out = args.out or timestamped(f"sweep-{sp.name}")
    _prepare_folder(out, args.resume, args.overwrite, runs, data)
    params = [n for n, _ in sp.parameters()]
    tab = table.Table(out, params, table.read_rows(out) if args.resume else None)
    if args.resume:
        say(f"resume: {len(tab.done)} of {len(runs)} rows already in {out}", args.quiet)
    backend = backends.make_backend(args.workers, args.scheduler, args.dask_local)
    t0 = time.perf_counter()
    try:
        n = execute.execute(runs, scenario, backend, tab, quiet=args.quiet)
    except KeyboardInterrupt:
        tab.write()                         # every finished row, also the last second's
        backend.close()
        print(f"\ninterrupted: {len(tab.done)} of {len(runs)} rows in {out / table.PARQUET}; "
              f"`ur5-hd sweep {args.spec} --out {out} --resume` computes the rest",
              file=sys.stderr)
        raise
    backend.close()
    wall = time.perf_counter() - t0
    rows = tab.sorted_rows()
    figs = figures.draw(out, rows, params, list(sp.grid), list(sp.random))
    summary.write(out, sp, rows, len(runs), backend.name, wall, figs)
    from ur5_hd.sweep import html as sweep_html

    sweep_html.write(out, rows, params, list(sp.grid), runs, sp.name)
    bad = sum(r["status"] != "complete" for r in rows)
    print(f"wrote {out}: {len(rows)} rows ({n} computed now in {wall:.1f} s"
          + (f", {bad} not complete: see summary.md" if bad else "") + "), results.parquet, "
          f"results.csv, summary.md, sweep.html, {len(figs)} figures")
    return 0
