"""A benchmark stopped by a signal (a test's timeout, Ctrl-C) leaves no process behind, and a
test's timeout kills everything the command started."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests import subproc
from tests.service.harness import ROOT, wait_for


def _session(sid: int) -> list[int]:
    """Pids of the processes in session ``sid`` (Linux /proc)."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            out.append(int(d.name))
    return out


def _children(pid: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(d.name))
    return out


@pytest.mark.timeout(600)
def test_bench_accuracy_stopped_by_sigterm_leaves_no_worker(tmp_path):
    """Only the benchmark itself gets the signal (as when its parent is killed): its
    simulator subprocesses and pool workers must go with it."""
    p = subprocess.Popen([sys.executable, str(ROOT / "tools" / "bench_accuracy.py"), "--quick",
                          "--seeds", "1", "--jobs", "2", "--work", str(tmp_path / "w")],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, start_new_session=True)
    try:
        assert wait_for(lambda: len(_children(p.pid)) >= 1 or p.poll() is not None, 120)
        assert p.poll() is None, "the benchmark ended before it started its workers"
        p.send_signal(signal.SIGTERM)
        p.wait(120)
        left = [q for q in _session(p.pid) if q != p.pid]
        deadline = time.monotonic() + 10  # a worker may take a moment to see its signal
        while left and time.monotonic() < deadline:
            time.sleep(0.1)
            left = [q for q in _session(p.pid) if q != p.pid]
        assert not left, f"{len(left)} processes outlived the benchmark"
    finally:
        subproc.kill_group(p)


@pytest.mark.timeout(120)
def test_a_timed_out_command_is_killed_with_its_children(tmp_path):
    code = ("import subprocess, sys, time; "
            "subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(600)']); "
            "time.sleep(600)")
    t0 = time.monotonic()
    with pytest.raises(subprocess.TimeoutExpired):
        subproc.run([sys.executable, "-c", code], timeout=2.0)
    assert time.monotonic() - t0 < 60
    # the helper's process group is gone: no sleeping (grand)child left, once the killed
    # ones have finished dying
    assert wait_for(lambda: not _sleepers(), 10), _sleepers()


def _sleepers() -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            state = (d / "stat").read_text().rsplit(")", 1)[1].split()[0]
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ").decode().strip()
        except OSError:
            continue
        if state != "Z" and cmd.endswith("time.sleep(600)"):
            out.append(int(d.name))
    return out
