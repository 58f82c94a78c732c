"""Shared output for the benchmarks in tools/: a readable table, then one JSON line last."""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import re
import signal
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path


def median_time(fn: Callable[[], object], repeats: int) -> tuple[float, list[float]]:
    """Median wall time (s) of ``fn`` over ``repeats`` runs, and every run's time."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def report(title: str, rows: list[tuple[str, str, str]], figures: dict[str, object]) -> None:
    """Print ``rows`` (name, value, target) as a table, then ``figures`` as the last line."""
    print(title)
    w = max(len(r[0]) for r in rows)
    v = max(len(r[1]) for r in rows)
    for name, value, target in rows:
        print(f"  {name:<{w}}  {value:>{v}}  {target}")
    print(json.dumps(figures, sort_keys=True))


def cpu_s(pid: int) -> float:
    """CPU time (user + system, s) a process has used so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def rss_mb(pid: int) -> float:
    """Resident set size (MB) of a process (Linux /proc)."""
    m = re.search(r"VmRSS:\s+(\d+) kB", Path(f"/proc/{pid}/status").read_text())
    return int(m.group(1)) / 1024 if m else float("nan")


def collect_lines(stream, sink: list[str]) -> None:
    """Append every line of ``stream`` to ``sink`` (run in a thread: drains a pipe)."""
    for line in stream:
        sink.append(line)


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """In a child process: have the kernel send it ``sig`` when its parent exits (Linux
    ``prctl(PR_SET_PDEATHSIG)``; a no-op elsewhere), so a benchmark's workers never outlive
    it. Use as a ``ProcessPoolExecutor`` initializer."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(1, int(sig), 0, 0, 0)
    if os.getppid() == 1:  # the parent died before the request took effect
        os._exit(1)


class Children:
    """A benchmark's child processes: on SIGTERM or SIGINT to the benchmark every one of them
    is killed before it exits (143/130), so a timed-out run leaves nothing behind."""

    def __init__(self) -> None:
        self.procs: set[subprocess.Popen] = set()
        self._lock = threading.Lock()

    def install(self) -> None:
        for s in (signal.SIGTERM, signal.SIGINT):
            signal.signal(s, self._stop)

    def _stop(self, signum: int, frame: object) -> None:
        with self._lock:
            for p in self.procs:
                with contextlib.suppress(OSError):
                    p.kill()
        os._exit(128 + signum)  # pool workers follow (die_with_parent)

    def run(self, args: list[str], **kw) -> subprocess.CompletedProcess:
        """``subprocess.run(args, capture_output=True, text=True, **kw)``, tracked."""
        p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             **kw)
        with self._lock:
            self.procs.add(p)
        try:
            out, err = p.communicate()
        finally:
            with self._lock:
                self.procs.discard(p)
        return subprocess.CompletedProcess(args, p.returncode, out, err)


def kill_group(p: subprocess.Popen) -> None:
    """SIGTERM the process group of ``p`` (its session), then SIGKILL what is left."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(p.pid, sig)
        try:
            p.wait(5)
            break
        except subprocess.TimeoutExpired:
            continue
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)  # grandchildren may outlive the leader
