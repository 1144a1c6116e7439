"""Run the missing rows of a sweep on a backend, writing the table as rows finish.

Shared inputs are computed once: runs whose reference, identification and control period
agree (a digest of the ``trajectory``, ``ik``, ``robot`` and ``identification`` sections
and the period, the inputs of the IK and identification cache keys) form a group. A group
of more than one run first gets a *prepare* task that computes the IK and both
identification experiments into the on-disk cache (:mod:`ur5_hd.cache`, atomic files); its
runs are submitted when it has finished and read them from the cache. Groups prepare in
parallel. (On a multi-machine Dask cluster the cache is each machine's own: a run on
another machine recomputes its inputs once there.)

A crash of the worker running a task becomes the row's ``crashed`` status with the crash
description; a crashed prepare task only releases its runs (each then computes its inputs
itself, and reports its own failure).
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

from ur5_hd.progress import Progress
from ur5_hd.sweep.run import empty_metrics, run_row


def task_run(index: int, overrides: tuple, scenario: str | None) -> dict:
    """One row (the worker side)."""
    row = run_row(list(overrides), scenario)
    row["index"] = index
    return row


def task_prepare(overrides: tuple, scenario: str | None) -> bool:
    """Compute a group's IK and identification into the cache; False when that failed
    (its runs then report why)."""
    from ur5_hd.config import load_scenario
    from ur5_hd.control.design import check_length
    from ur5_hd.pipeline import inputs

    try:
        config = load_scenario(scenario, list(overrides)).config
        check_length(config.trajectory)
        inputs(config, True, True)
        return True
    except Exception:  # noqa: BLE001 -- the runs report the failure themselves
        return False


def inputs_group(overrides, scenario) -> str | None:
    """Digest of everything the IK and identification of a run depend on (None: the
    scenario does not load; the run reports that itself)."""
    from ur5_hd.config import digest, load_scenario

    try:
        c = load_scenario(scenario, list(overrides)).config
    except Exception:  # noqa: BLE001
        return None
    return digest(c.trajectory, c.ik, c.robot, c.identification, c.control_period)


def crashed_row(run, message: str) -> dict:
    return {"index": run.index, "status": "crashed", "message": message,
            "wall_s": float("nan"), **empty_metrics()}


def execute(runs, scenario: str | Path | None, backend, table, *, quiet: bool = False,
            task=task_run) -> int:
    """Compute the runs of ``runs`` missing from ``table`` on ``backend``; each finished row
    is added to the table (rewritten atomically) at once. Returns the rows computed.
    ``task(index, overrides, scenario)`` computes one row (:func:`task_run`)."""
    scen = None if scenario is None else str(scenario)
    todo = [r for r in runs if r.index not in table.done]
    by_index = {r.index: r for r in runs}
    groups = defaultdict(list)
    for r in todo:
        groups[inputs_group(r.overrides, scen)].append(r)
    waiting = {}
    for g, members in groups.items():
        if g is None or len(members) == 1:
            for r in members:
                backend.submit(("run", r.index), task, r.index, r.overrides, scen)
        else:
            waiting[g] = members
            backend.submit(("prepare", g), task_prepare, members[0].overrides, scen)
    bar = Progress(f"sweep ({backend.name}, {backend.workers} workers)", len(runs),
                   quiet=quiet, eta=True, start=len(table.done))
    bar.update(len(table.done))
    n = 0
    while backend.pending():
        out = backend.next()
        kind, key = out.key
        if kind == "prepare":
            for r in waiting.pop(key):
                backend.submit(("run", r.index), task, r.index, r.overrides, scen)
            continue
        run = by_index[key]
        row = out.result if out.crash is None else crashed_row(run, out.crash)
        row.update(grid_point=run.grid_point, sample=run.sample, **run.values)
        table.add(row)
        n += 1
        bar.update(len(table.done))
    table.write()
    if n:
        bar.done()
    return n
