"""Reconnect pacing shared by the links: exponential back-off and a stoppable wait."""

from __future__ import annotations

import asyncio
import contextlib


class Backoff:
    """Delays ``lo``, 2·lo, 4·lo, ... up to ``hi`` (s); :meth:`reset` starts again at ``lo``."""

    def __init__(self, lo: float, hi: float) -> None:
        self.lo, self.hi = lo, hi
        self.delay = lo

    def next(self) -> float:
        d = self.delay
        self.delay = min(self.delay * 2.0, self.hi)
        return d

    def reset(self) -> None:
        self.delay = self.lo


async def wait_or_stop(stop: asyncio.Event, seconds: float) -> None:
    """Sleep ``seconds`` or until ``stop`` is set, whichever comes first."""
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(stop.wait(), seconds)
