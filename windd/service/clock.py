"""The autopilot's time base seen from the companion's monotonic clock, by consensus.

Every input carries the autopilot's time since boot; it arrives after some link delay. With
``offset = local_arrival − autopilot_time`` the smallest offset over a recent window is the
one with the least delay, so ``autopilot_time ≈ local − min offset`` (a tick's autopilot-time
stamp). A plain minimum follows one outlier, though: a single frame stamped 0.9 s in the
future would move every tick 0.9 s ahead (all inputs stale) for the whole window. So the
minimum is taken per stream (attitude, IMU, velocity, thrust) in one-second buckets; a
bucket's value is the second smallest of its streams' minima (one stream's outlier cannot
move it; a bucket with a single stream uses that one), and the offset is the second
smallest bucket value over the window (one outlier bucket cannot move it either; with
fewer than three buckets, the smallest). Per-second buckets follow slow drift between the
two crystals; :meth:`reset` (autopilot reboot) forgets everything.
"""

from __future__ import annotations

from collections import deque

STREAMS = 4
"""Streams told apart: 0 attitude, 1 IMU, 2 velocity, 3 thrust."""
_INF = float("inf")


def _second_smallest(values: list[float]) -> float:
    """The second smallest finite value, or the only one (inf if none)."""
    lo = lo2 = _INF
    for v in values:
        if v < lo:
            lo, lo2 = v, lo
        elif v < lo2:
            lo2 = v
    return lo2 if lo2 < _INF else lo


class AutopilotClock:
    """Map local monotonic µs → autopilot µs since boot (``None`` until an input arrived)."""

    def __init__(self, window_s: float = 10.0) -> None:
        self._buckets: deque[tuple[int, list[float]]] = deque()
        """(local second, per-stream minimum offset in that second), oldest first."""
        self.window_s = int(max(1, round(window_s)))
        self._offset: int | None = None

    def reset(self) -> None:
        self._buckets.clear()
        self._offset = None

    def observe(self, local_us: int, autopilot_us: int, stream: int = 0) -> None:
        """One input of ``stream`` (0..3) that arrived at ``local_us`` stamped
        ``autopilot_us`` by the autopilot."""
        off = local_us - autopilot_us
        sec = local_us // 1_000_000
        b = self._buckets
        if b and b[-1][0] == sec:
            mins = b[-1][1]
            if off >= mins[stream]:
                return
            mins[stream] = off
        else:
            mins = [_INF] * STREAMS
            mins[stream] = off
            b.append((sec, mins))
            while b and b[0][0] <= sec - self.window_s:
                b.popleft()
        values = [_second_smallest(m) for _, m in b]
        best = _second_smallest(values) if len(values) >= 3 else min(values)
        self._offset = int(best)

    @property
    def settled(self) -> bool:
        """True once the window holds at least three one-second buckets (the consensus over
        buckets is in force)."""
        return len(self._buckets) >= 3

    @property
    def offset_us(self) -> int | None:
        """Current local − autopilot offset (µs), or None."""
        return self._offset

    def to_autopilot(self, local_us: int) -> int | None:
        """Autopilot time (µs since boot) at local time ``local_us``, or None if unknown."""
        return None if self._offset is None else local_us - self._offset
