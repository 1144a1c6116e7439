"""Where the runs of a sweep execute: a local process pool (default) or Dask distributed.

Both backends take tasks ``(key, function, args)`` and hand back :class:`Outcome` s as the
tasks finish, in any order (the table is sorted by index, so the order never shows).

* :class:`ProcessPool` -- ``workers`` long-lived worker processes (default: one per usable
  core, ``len(os.sched_getaffinity(0))``), each running one task at a time. The parent
  knows which task each worker holds, so a worker that dies (``os._exit``, a segfault in
  native code, the OOM killer) fails exactly that task (``crash`` says how it died) and is
  replaced; the other tasks go on. Workers are started by a fork server that has imported
  the pipeline once, so a new worker costs a fork, not an import.
* :class:`DaskBackend` -- ``distributed.Client`` on an existing scheduler
  (``--scheduler tcp://host:port``) or on a ``LocalCluster`` of N single-threaded worker
  processes (``--dask-local N``). A task whose worker dies is a crash (for the LocalCluster
  the scheduler gives up after the first death: ``allowed-failures`` 0; an existing
  cluster applies its own retry setting, then reports ``KilledWorker``).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
from collections import deque
from multiprocessing.connection import wait
from typing import Any, Callable, NamedTuple

from ur5_hd.errors import ConfigError

#: Threads per worker for the numerical libraries: one process per core already fills it
_SINGLE_THREAD = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


class Outcome(NamedTuple):
    """A finished task: its ``key``, the function's return value (None after a crash) and
    None or a one-line description of how its worker died."""

    key: Any
    result: Any
    crash: str | None


def usable_cores() -> int:
    """Cores this process may run on [1]."""
    return len(os.sched_getaffinity(0))


def _signal_name(code: int) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def _worker(conn) -> None:
    """A pool worker: run tasks from ``conn`` until it is closed. Ctrl-C is the parent's
    business (it stops the pool), not the worker's."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        key, fn, args = task
        try:
            out = (key, fn(*args), None)
        except BaseException as exc:  # noqa: BLE001 -- reported as the task's crash
            out = (key, None, f"{type(exc).__name__}: {exc}")
        conn.send(out)


class ProcessPool:
    """Local worker processes, one task each at a time; see the module docstring."""

    name = "process pool"

    def __init__(self, workers: int | None = None,
                 preload=("ur5_hd.sweep.run", "ur5_hd.pipeline", "control")):
        self.n = workers or usable_cores()
        if self.n < 1:
            raise ConfigError("--workers", workers, "an integer >= 1")
        for k, v in _SINGLE_THREAD.items():
            os.environ.setdefault(k, v)
        self.ctx = mp.get_context("forkserver")
        import importlib.util

        self.ctx.set_forkserver_preload([m for m in preload if importlib.util.find_spec(m)])
        from multiprocessing import forkserver

        forkserver.ensure_running()       # the server imports the pipeline now, once
        self.queue: deque = deque()
        self.idle: list = []
        self.busy: dict = {}          # conn -> (process, key)
        self.ready: deque = deque()

    @property
    def workers(self) -> int:
        return self.n

    def _start(self):
        parent, child = self.ctx.Pipe()
        p = self.ctx.Process(target=_worker, args=(child,), daemon=True)
        p.start()
        child.close()
        return p, parent

    def submit(self, key, fn: Callable, *args) -> None:
        self.queue.append((key, fn, args))
        self._dispatch()

    def _dispatch(self) -> None:
        while self.queue and (self.idle or len(self.busy) < self.n):
            p, conn = self.idle.pop() if self.idle else self._start()
            if not p.is_alive():                     # died after its last answer
                conn.close()
                continue
            key, fn, args = self.queue.popleft()
            conn.send((key, fn, args))
            self.busy[conn] = (p, key)

    def pending(self) -> int:
        return len(self.queue) + len(self.busy) + len(self.ready)

    def next(self) -> Outcome:
        """Block until a task finishes; its :class:`Outcome`."""
        while not self.ready:
            if not self.busy:
                raise RuntimeError("no task is running")
            sentinels = {p.sentinel: conn for conn, (p, _) in self.busy.items()}
            for obj in wait(list(self.busy) + list(sentinels)):
                conn = sentinels.get(obj, obj)
                if conn not in self.busy:
                    continue
                p, key = self.busy[conn]
                try:
                    if not conn.poll():
                        raise EOFError
                    k, result, error = conn.recv()
                except (EOFError, OSError):
                    p.join(5)
                    del self.busy[conn]
                    conn.close()
                    self.ready.append(Outcome(key, None, f"worker process died "
                                                         f"({_signal_name(p.exitcode)})"))
                    continue
                del self.busy[conn]
                self.idle.append((p, conn))
                self.ready.append(Outcome(k, result, error))
            self._dispatch()
        return self.ready.popleft()

    def close(self) -> None:
        """Stop every worker (running tasks are abandoned)."""
        self.queue.clear()
        for p, conn in self.idle + [(p, c) for c, (p, _) in self.busy.items()]:
            conn.close()
            if p.is_alive():
                p.terminate()
        for p, _ in self.idle + [(p, c) for c, (p, _) in self.busy.items()]:
            p.join(5)
        self.idle, self.busy = [], {}


def _preload() -> None:
    """Import what every task needs (a Dask worker's first task would pay for it)."""
    import importlib
    import importlib.util

    for m in ("ur5_hd.sweep.run", "ur5_hd.pipeline", "control"):
        if importlib.util.find_spec(m):
            importlib.import_module(m)


class DaskBackend:
    """Tasks on Dask distributed; see the module docstring."""

    def __init__(self, scheduler: str | None = None, local: int | None = None):
        try:
            import dask
            from distributed import Client, LocalCluster, as_completed
        except ImportError:
            raise ConfigError("--scheduler/--dask-local", scheduler or local,
                              "an installed Dask distributed (pip install 'ur5-hd[sweep]')") from None
        self.cluster = None
        if local is not None:
            if local < 1:
                raise ConfigError("--dask-local", local, "an integer >= 1 (worker processes)")
            dask.config.set({"distributed.scheduler.allowed-failures": 0})
            self.cluster = LocalCluster(n_workers=local, threads_per_worker=1, processes=True,
                                        dashboard_address=None, env=dict(_SINGLE_THREAD))
            self.client = Client(self.cluster)
            self.client.run(_preload)     # import the pipeline once per worker, now
            self.name = f"Dask LocalCluster ({local} workers)"
        else:
            try:
                self.client = Client(scheduler, timeout="20s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise ConfigError("--scheduler", scheduler, "the address of a running Dask "
                                  f"scheduler, e.g. tcp://host:8786 ({exc})") from None
            self.name = f"Dask scheduler {scheduler}"
            try:
                self.client.run(_preload)
            except Exception:  # noqa: BLE001 -- workers without ur5_hd fail at their tasks
                pass
        self.done = as_completed()
        self.keys: dict = {}

    @property
    def workers(self) -> int:
        return max(1, sum(w.get("nthreads", 1) for w in
                          self.client.scheduler_info()["workers"].values()))

    def submit(self, key, fn: Callable, *args) -> None:
        fut = self.client.submit(fn, *args, pure=False)
        self.keys[fut.key] = key
        self.done.add(fut)

    def pending(self) -> int:
        return self.done.count()

    def next(self) -> Outcome:
        fut = next(self.done)
        key = self.keys.pop(fut.key)
        try:
            return Outcome(key, fut.result(), None)
        except Exception as exc:  # noqa: BLE001 -- KilledWorker and anything the task raised
            return Outcome(key, None, f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:300])
        finally:
            fut.release()

    def close(self) -> None:
        try:
            for fut in list(self.done.futures):
                fut.cancel()
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


def make_backend(workers: int | None, scheduler: str | None, local: int | None):
    """The backend the CLI options ask for (``--scheduler`` and ``--dask-local`` exclude
    each other and ``--workers``)."""
    if scheduler is not None or local is not None:
        if scheduler is not None and local is not None:
            raise ConfigError("--scheduler", scheduler, "either --scheduler or --dask-local")
        if workers is not None:
            raise ConfigError("--workers", workers, "only with the process pool (the Dask "
                              "cluster's workers run the tasks)")
        return DaskBackend(scheduler, local)
    if workers is not None and workers < 1:
        raise ConfigError("--workers", workers, "an integer >= 1")
    return ProcessPool(workers)
