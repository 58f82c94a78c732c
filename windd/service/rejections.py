"""Rate-limited warnings when frames are being rejected: a kind of rejection that spikes is
logged at once, not only folded into the periodic counters.

Checked every :data:`CHECK_S`: for each decoder rejection kind (except the everyday
``ignored`` and ``superseded``), link parse errors, and signing rejections per sending
system, and frames from another address than the vehicle's (UDP), the count since the last
check. A kind at or above ``min_per_s`` (signing: any
frame) gets one warning, then at most one per ``interval_s`` (the next says how many frames
were rejected since the last one). Signing rejections read "N frames from system S
rejected: bad signature" (wrong key) or "... unsigned" (an unsigned sender).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from typing import Any

CHECK_S = 1.0
"""Seconds between two checks."""
QUIET_KINDS = frozenset({"ignored", "superseded"})
"""Decoder rejection kinds of normal traffic (types windd does not use): never warned."""
MEANING = {
    "nonfinite": "NaN or Inf in a field", "out_of_range": "physically absurd values",
    "quat_norm": "not a unit quaternion", "no_accel": "IMU without accelerometer fields",
    "time_not_monotonic": "repeated or late timestamps (duplicated or reordered frames)",
    "no_time": "ESC telemetry before any autopilot time", "other_system": "another system",
    "other_component": "another component of the vehicle",
    "bad_data": "bad CRC, length or framing", "time_jump": "timestamps far from the clock",
}


class RejectionMonitor:
    """Turns cumulative rejection counts into rate-limited warnings (module docstring)."""

    def __init__(self, log: Any, min_per_s: float, interval_s: float) -> None:
        self.log, self.min_per_s, self.interval_s = log, min_per_s, interval_s
        self._prev: dict[str, int] = {}
        self._prev_types: Counter[tuple[str, str]] = Counter()
        self._last_warn: dict[str, float] = {}
        self._since_warn: Counter[str] = Counter()
        self._last_check: float | None = None
        self.warnings = 0

    def _delta(self, key: str, total: int) -> int:
        d = total - self._prev.get(key, 0)
        self._prev[key] = total
        return max(d, 0)

    def _due(self, key: str, n: int, now: float, threshold: float) -> bool:
        self._since_warn[key] += n
        if n < threshold or n <= 0:
            return False
        last = self._last_warn.get(key)
        if last is not None and now - last < self.interval_s:
            return False
        self._last_warn[key] = now
        return True

    def check(self, now: float, decoder_rejected: Mapping[str, int],
              by_type: Mapping[tuple[str, str], int], link: Mapping[str, int],
              signing: Mapping[tuple[int, str], int]) -> None:
        """One check at monotonic time ``now`` (s) of the cumulative counts."""
        dt = CHECK_S if self._last_check is None else max(now - self._last_check, 1e-3)
        self._last_check = now
        threshold = self.min_per_s * dt
        types = Counter(by_type)
        fresh = types - self._prev_types
        self._prev_types = types
        for kind, total in decoder_rejected.items():
            n = self._delta(f"decoder:{kind}", total)
            if kind in QUIET_KINDS or not self._due(kind, n, now, threshold):
                continue
            top = [f"{t} {k}" for (t, k2), k in fresh.most_common() if k2 == kind][:3]
            self._warn("frames_rejected", kind, kind=kind,
                       meaning=MEANING.get(kind, kind), frames=n,
                       per_s=round(n / dt, 1), types=top)
        n = self._delta("link:parse_errors", link.get("parse_errors", 0)) + self._delta(
            "link:udp_partial_frames", link.get("udp_partial_frames", 0))
        if self._due("link", n, now, threshold):
            self._warn("frames_rejected", "link", kind="link", meaning="unparsable bytes",
                       frames=n, per_s=round(n / dt, 1), types=[])
        n = self._delta("link:foreign_frames", link.get("foreign_frames", 0))
        if self._due("foreign", n, now, threshold):
            self._warn("frames_rejected", "foreign", kind="foreign_address",
                       meaning="frames from another address than the vehicle's", frames=n,
                       per_s=round(n / dt, 1), types=[])
        for (system, why), total in signing.items():
            key = f"signing:{system}:{why}"
            n = self._delta(key, total)
            if self._due(key, n, now, 1):
                self._warn("signing_rejected", key, system_id=system, reason=why,
                           frames=n, text=f"{n} frames from system {system} rejected: {why}")

    def _warn(self, event: str, key: str, **fields: Any) -> None:
        total = self._since_warn.pop(key, 0)
        if total > fields.get("frames", 0):
            fields["since_last_warning"] = total
        self.warnings += 1
        self.log.warning(event, **fields)
