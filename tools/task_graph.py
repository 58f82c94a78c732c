"""Run a graph of jobs on a process pool: each job starts as soon as the jobs it needs are done.

A job is (function, arguments, the keys of the jobs it needs, priority). Ready jobs start in
priority order (lower first; ties in insertion order) whenever a worker is free, so a
benchmark's flights, calibrations and evaluations overlap instead of waiting for whole
stages. A job's function receives the results of the jobs it needs as the keyword argument
``needs`` ({key: result}) when it declares that parameter. Workers die with the parent
(:func:`bench_common.die_with_parent`).
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Callable, Hashable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field

from bench_common import die_with_parent


@dataclass
class Job:
    """One job: ``fn(*args[, needs={key: result}])`` after every job in ``needs``."""

    fn: Callable
    args: tuple = ()
    needs: tuple[Hashable, ...] = ()
    priority: float = 0.0


@dataclass
class Graph:
    """Jobs by key, in insertion order."""

    jobs: dict[Hashable, Job] = field(default_factory=dict)
    timings: dict[Hashable, tuple[float, float]] = field(default_factory=dict)
    """After :meth:`run`: each finished job's start and end (s since the run began, wall)."""

    def add(self, key: Hashable, fn: Callable, *args: object, needs: tuple = (),
            priority: float = 0.0) -> Hashable:
        if key in self.jobs:
            raise ValueError(f"job {key!r} added twice")
        self.jobs[key] = Job(fn, args, tuple(needs), priority)
        return key

    def run(self, workers: int) -> dict[Hashable, object]:
        """Every job's result by key, on ``workers`` processes (at least one); the first job
        that raises stops the run: its exception propagates once the jobs already running
        have ended, and the jobs not yet started never start."""
        missing = {n for j in self.jobs.values() for n in j.needs if n not in self.jobs}
        if missing:
            raise ValueError(f"jobs need unknown jobs {sorted(map(repr, missing))}")
        order = {k: i for i, k in enumerate(self.jobs)}
        done: dict[Hashable, object] = {}
        running: dict[Future, Hashable] = {}
        pending = dict(self.jobs)
        started: dict[Hashable, float] = {}
        t0 = time.perf_counter()
        workers = max(1, workers)
        with ProcessPoolExecutor(workers, initializer=die_with_parent) as pool:
            while pending or running:
                ready = sorted((k for k, j in pending.items() if all(n in done for n in j.needs)),
                               key=lambda k: (pending[k].priority, order[k]))
                for k in ready[:workers - len(running)]:
                    j = pending.pop(k)
                    kw = {"needs": {n: done[n] for n in j.needs}} if _wants_needs(j.fn) else {}
                    running[pool.submit(j.fn, *j.args, **kw)] = k
                    started[k] = time.perf_counter() - t0
                if not running:
                    raise ValueError(f"jobs wait on each other: {sorted(map(repr, pending))}")
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in finished:
                    k = running.pop(fut)
                    try:
                        done[k] = fut.result()
                        self.timings[k] = (started[k], time.perf_counter() - t0)
                    except BaseException:
                        pool.shutdown(wait=False, cancel_futures=True)
                        raise
        return done


def _wants_needs(fn: Callable) -> bool:
    try:
        return "needs" in inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
