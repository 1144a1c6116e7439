"""The results table of a sweep: ``DIR/results.parquet`` (pyarrow) and ``DIR/results.csv``.

One row per finished run, sorted by ``index``: the index, the grid point and sample, every
swept parameter's value (column = parameter name; a ``scale: true`` parameter holds its
factor), ``status``, ``message``, ``wall_s`` [s] and the metric columns of
:data:`ur5_hd.sweep.run.METRICS`. Both files are rewritten through a temporary file and an
atomic rename when rows have finished (:meth:`Table.add`, at most every
:data:`WRITE_EVERY` seconds, and :meth:`Table.write` at the end and on Ctrl-C), so an
interrupted sweep leaves a valid table of the rows finished so far; ``--resume`` reads it
back (:func:`read_rows`) and computes only the missing indices.

``DIR/sweep.json`` records the expanded runs (index, values, ``--set`` items): a resumed
sweep must expand to the same runs.
"""

from __future__ import annotations

import io
import json
import math
import time
from pathlib import Path

from ur5_hd.errors import ConfigError
from ur5_hd.io import atomic_write_bytes, atomic_write_json
from ur5_hd.sweep.run import METRICS

PARQUET, CSV, RUNS = "results.parquet", "results.csv", "sweep.json"
#: Shortest time between two rewrites of the table [s] (each is two fsync'ed files: with
#: runs of a fraction of a second, rewriting per row would cost as much as the runs)
WRITE_EVERY = 1.0
FIXED = ("index", "grid_point", "sample")
TAIL = ("status", "message", "wall_s")


def columns(param_names) -> list[str]:
    """Column order: index, grid_point, sample, the parameters, status, message, wall_s,
    the metrics."""
    return list(FIXED) + list(param_names) + list(TAIL) + list(METRICS)


def _arrow_table(rows: list[dict], names: list[str]):
    import pyarrow as pa

    data = {}
    for c in names:
        vals = [r.get(c) for r in rows]
        nums = [v for v in vals if v is not None]
        if c in FIXED:
            data[c] = pa.array(vals, pa.int64())
        elif nums and all(isinstance(v, bool) for v in nums):
            data[c] = pa.array(vals, pa.bool_())
        elif all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in nums):
            data[c] = pa.array([None if v is None else float(v) for v in vals], pa.float64())
        else:
            data[c] = pa.array([None if v is None else str(v) for v in vals], pa.string())
    return pa.table(data)


class Table:
    """The rows of one sweep folder, written atomically after every :meth:`add`."""

    def __init__(self, folder: Path, param_names, rows: list[dict] | None = None):
        self.folder = Path(folder)
        self.names = columns(param_names)
        self.rows = {int(r["index"]): r for r in (rows or [])}
        self.unwritten = 0
        self._last = -float("inf")

    @property
    def done(self) -> set[int]:
        return set(self.rows)

    def add(self, *rows: dict) -> None:
        """Add finished rows; rewrite both files (sorted by index) unless they were written
        less than :data:`WRITE_EVERY` ago (then :meth:`write` or a later add does)."""
        for r in rows:
            self.rows[int(r["index"])] = r
        self.unwritten += len(rows)
        if time.monotonic() - self._last >= WRITE_EVERY:
            self.write()

    def sorted_rows(self) -> list[dict]:
        return [self.rows[i] for i in sorted(self.rows)]

    def write(self) -> None:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq

        table = _arrow_table(self.sorted_rows(), self.names)
        buf = io.BytesIO()
        pq.write_table(table, buf)
        atomic_write_bytes(self.folder / PARQUET, buf.getvalue())
        buf = io.BytesIO()
        pacsv.write_csv(table, buf)
        atomic_write_bytes(self.folder / CSV, buf.getvalue())
        self.unwritten = 0
        self._last = time.monotonic()


def read_rows(folder: Path) -> list[dict]:
    """The rows of ``folder/results.parquet`` (empty when it does not exist). The file is
    read whole through one open descriptor and parsed from memory, so a table that a running
    sweep replaces meanwhile (an atomic rename) is read as one version or the other, never
    a footer of one with the pages of another."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(folder) / PARQUET
    try:
        data = path.read_bytes()
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        return []
    try:
        rows = pq.read_table(pa.BufferReader(data)).to_pylist()
    except Exception as exc:  # noqa: BLE001 -- any unreadable table is reported the same way
        raise ConfigError("--resume", str(path), f"a readable results table ({exc})") from None
    for r in rows:      # parquet nulls of float columns come back as None: NaN as written
        for k, v in r.items():
            if v is None and k in METRICS:
                r[k] = math.nan
    return rows


def runs_record(runs) -> dict:
    """The JSON record of the expanded runs (DIR/sweep.json)."""
    return {"runs": [{"index": r.index, "grid_point": r.grid_point, "sample": r.sample,
                      "values": r.values, "overrides": list(r.overrides)} for r in runs]}


def write_runs(folder: Path, runs, spec_data: dict) -> None:
    atomic_write_json(Path(folder) / RUNS, {"spec": spec_data, **runs_record(runs)})


def check_resume(folder: Path, runs) -> None:
    """ConfigError unless ``folder/sweep.json`` records exactly ``runs``."""
    path = Path(folder) / RUNS
    try:
        old = json.loads(path.read_text())["runs"]
    except (OSError, ValueError, KeyError):
        raise ConfigError("--resume", str(folder), f"a sweep folder with a readable {RUNS}") from None
    new = json.loads(json.dumps(runs_record(runs)))["runs"]
    if old != new:
        k = next((i for i, (a, b) in enumerate(zip(old, new)) if a != b), min(len(old), len(new)))
        raise ConfigError("--resume", str(folder),
                          f"the sweep of the same spec: run {k} differs ({len(old)} runs recorded, "
                          f"{len(new)} in the spec); use another --out or --overwrite")
