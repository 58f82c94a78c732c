"""Run a command as a test's child without leaving anything behind: in its own session
(process group), and on a timeout or any error the whole group is killed — the command's
own children (a benchmark's workers, a daemon a tool started) included."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from typing import Any

from bench_common import kill_group


def run(args: list[str], timeout: float, **kw: Any) -> subprocess.CompletedProcess:
    """``subprocess.run(args, capture_output=True, text=True, timeout=...)`` in a new session;
    raises ``subprocess.TimeoutExpired`` after killing the group."""
    p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True, **kw)
    try:
        out, err = p.communicate(timeout=timeout)
    except BaseException:
        kill_group(p)
        raise
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(p.pid, signal.SIGKILL)  # anything it started and left running
    return subprocess.CompletedProcess(args, p.returncode, out, err)
