"""Benchmark worker processes that die with their parent.

A pool's workers outlive a parent killed by a signal or a test's timeout, orphaned and still
computing. On Linux each worker asks the kernel (prctl PR_SET_PDEATHSIG) for SIGKILL when
its parent thread exits; elsewhere this does nothing.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys

_PR_SET_PDEATHSIG = 1


def worker_dies_with_parent() -> None:
    """Pool initializer: this process is killed when its parent exits (Linux)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the parent died before the request took effect
        os._exit(1)
