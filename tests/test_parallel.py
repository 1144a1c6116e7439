"""The commands' forked workers run closures (never pickled) and give their results in
order, like a plain call."""

from __future__ import annotations

import os

import numpy as np
import pytest

from ur5_hd.commands.parallel import can_fork, forked_map, forked_start

pytestmark = pytest.mark.skipif(not can_fork(), reason="no fork here")


def test_forked_map_yields_what_map_does_in_order():
    big = np.arange(10_000.0)                    # a closure over an array, not pickled
    fn = lambda k: (float(big[k] ** 2), os.getpid())  # noqa: E731
    got = list(forked_map(2)(fn, range(7)))
    assert [g[0] for g in got] == [float(k * k) for k in range(7)]
    assert os.getpid() not in {g[1] for g in got}


def test_one_worker_is_the_builtin_map():
    assert forked_map(1) is map


def test_forked_start_returns_the_workers_result():
    wait = forked_start(lambda: (sum(range(100)), os.getpid()))
    total, pid = wait()
    assert total == 4950 and pid != os.getpid()
