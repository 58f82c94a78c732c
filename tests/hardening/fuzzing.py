"""The fuzz driver of ``tools/fuzz_inputs.py`` (its :class:`Pipeline`, frame builders and
mutations), importable by the tests as ``tests.hardening.fuzzing``."""

from __future__ import annotations

import sys
from pathlib import Path

_TOOLS = str(Path(__file__).resolve().parents[2] / "tools")
if _TOOLS not in sys.path:
    sys.path.insert(0, _TOOLS)

from fuzz_inputs import (  # noqa: E402
    ABSURD_KINDS,
    COMPID,
    FLOAT_POOL,
    INT_POOL,
    MUTATIONS,
    SYSID,
    TICK_US,
    TIME_STEPS_US,
    Hover,
    Pipeline,
    _mav,
    absurd_message,
    heartbeat,
    make_daemon,
    mutate,
    recrc,
    run_bulk,
    summary,
)

__all__ = ["ABSURD_KINDS", "COMPID", "FLOAT_POOL", "INT_POOL", "MUTATIONS", "SYSID", "TICK_US",
           "TIME_STEPS_US", "Hover", "Pipeline", "_mav", "absurd_message", "heartbeat",
           "make_daemon", "mutate", "recrc", "run_bulk", "summary"]
