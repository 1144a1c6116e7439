"""Forked worker processes, owned by the commands.

Library functions take plain callables (a ``map``, a ``start`` for background work) and
run the same in a pool worker, a Dask worker, a notebook and a test; the commands hand
them these, which fork. The task reaches the workers through the fork (it is inherited,
never pickled), so it may be a closure over large arrays.
"""

from __future__ import annotations

import multiprocessing as mp
import os

_TASK = None  # what the forked workers call (set in the parent just before the fork)


def _call(arg):
    return _TASK(arg)


def _call0(_):
    return _TASK()


def can_fork() -> bool:
    """True where worker processes can be forked here (a pool's daemon worker, e.g. a
    sweep's, has no children)."""
    return "fork" in mp.get_all_start_methods() and not mp.current_process().daemon


def forked_map(workers: int | None = None):
    """A ``map(fn, items)`` that calls ``fn`` in ``workers`` forked processes (default: one
    per CPU, at most 4) and yields the results in order; the builtin ``map`` with fewer
    than two workers or no fork."""
    workers = workers or min(4, os.cpu_count() or 1)
    if workers < 2 or not can_fork():
        return map

    def fmap(fn, items):
        global _TASK
        items = list(items)
        _TASK = fn
        try:
            with mp.get_context("fork").Pool(workers) as pool:
                yield from pool.imap(_call, items)
        finally:
            _TASK = None

    return fmap


def forked_start(fn):
    """Start ``fn()`` in one forked worker process; return a function that waits for its
    result, or None when no worker can be forked (the caller then runs ``fn`` itself)."""
    global _TASK
    if not can_fork():
        return None
    _TASK = fn
    try:
        pool = mp.get_context("fork").Pool(1)          # forks its worker here
    finally:
        _TASK = None
    pending = pool.apply_async(_call0, (None,))
    pool.close()

    def wait():
        try:
            return pending.get()
        finally:
            pool.join()

    return wait
