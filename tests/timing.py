"""Wall-clock bounds that hold on a slower or busier machine.

A test that checks a time the product promises (exit within 1 s of SIGTERM, estimating
within 2 s of a restart) scales that bound by :func:`slowdown`: how much longer than on the
reference machine a fixed piece of pure-Python work takes here and now (the CPU share this
process gets: a slower CPU, or other processes on the same cores). On the reference machine
the factor is 1 and the promise itself is checked; three times slower, three times the
bound. Waiting for something to happen (``wait_for``) is not a bound: it only limits how
long a failing test hangs, and is generous everywhere.
"""

from __future__ import annotations

import functools
import statistics
import time

REFERENCE_S = 0.0125
"""The work's time on the reference machine (the project's 2-core test VM, quiet), s."""


def _work() -> float:
    t0 = time.perf_counter()
    s = 0
    for i in range(300_000):
        s += i * i
    return time.perf_counter() - t0


@functools.cache
def slowdown() -> float:
    """How many times slower than the reference machine this one is now (≥ 1)."""
    return max(1.0, statistics.median(_work() for _ in range(9)) / REFERENCE_S)


def bound(seconds: float) -> float:
    """A promised duration (s), scaled for this machine."""
    return seconds * slowdown()
