"""Minimal progress reporting on stderr (silenced by ``--quiet``)."""

from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress bar: ``Progress("simulate", total).update(n)``."""

    def __init__(self, label: str, total: int, quiet: bool = False, stream=None,
                 eta: bool = False, start: int = 0):
        """``eta``: also print the estimated time to the end [s], from the rate since the
        start (``start`` items were done before it, e.g. the rows of a resumed sweep)."""
        self.label, self.total, self.quiet = label, max(int(total), 1), quiet
        self.eta, self.start = eta, int(start)
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self._last = -1.0
        self._finished = False
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, done: int) -> None:
        if self.quiet:
            return
        frac = min(done / self.total, 1.0)
        now = time.perf_counter()
        if frac < 1.0 and now - self._last < (0.1 if self._tty else 2.0):
            return
        if frac >= 1.0 and self._finished:
            return
        self._finished = frac >= 1.0
        self._last = now
        bar = "#" * int(30 * frac)
        msg = f"{self.label}: [{bar:<30}] {100 * frac:5.1f}% {now - self.t0:6.1f} s"
        if self.eta and 0 < frac < 1 and done > self.start:
            left = (now - self.t0) / (done - self.start) * (self.total - done)
            msg += f"  {done}/{self.total}, ETA {left:6.1f} s"
        self.stream.write(("\r" if self._tty else "") + msg + ("" if self._tty else "\n"))
        self.stream.flush()

    def done(self) -> None:
        if self.quiet:
            return
        self.update(self.total)
        if self._tty:
            self.stream.write("\n")


def say(msg: str, quiet: bool = False) -> None:
    """Print a status line to stderr unless quiet."""
    if not quiet:
        print(msg, file=sys.stderr, flush=True)
