"""What a :class:`~windd.mavlink.decode.MavlinkDecoder` counts: messages received and
accepted per type, rejections per kind and per (type, kind), reboots, unknown message ids."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from typing import Any

REJECT_KINDS = (
    "nonfinite",  # NaN or ±Inf in a used field
    "out_of_range",  # finite but physically absurd (limits below)
    "quat_norm",  # |q| differs from 1 by more than QUAT_NORM_TOL
    "no_accel",  # HIGHRES_IMU whose fields_updated lacks bits 0-2 (x/y/zacc)
    "time_not_monotonic",  # repeated or (slightly) backwards timestamp within a stream
    "no_time",  # ESC_TELEMETRY before any autopilot time was seen on the link
    "ignored",  # a type (or thrust source / servo port) the decoder does not use
    "superseded",  # ATTITUDE after ATTITUDE_QUATERNION has been seen
    "other_system",  # from a system id other than the one asked for
    "other_component",  # from the vehicle's system but not its flight controller
    "bad_data",  # pymavlink's BAD_DATA (bad CRC, bad length, unknown framing)
    "time_jump",  # timestamp far ahead of the link's clock, or an unconfirmed big step back
)

UNKNOWN_IDS_KEPT = 16
"""Unknown message ids counted one by one (the most frequent, space-saving); the rest are
counted together: a flood of random ids cannot grow the counters."""


@dataclass
class DecodeStats:
    """Counters of one decoder: messages received from the vehicle per type, accepted per
    type, rejections per kind and per (type, kind), and autopilot reboots seen.

    Messages of unknown ids (pymavlink's ``UNKNOWN_<id>``) count under the type
    ``"UNKNOWN"``; ``unknown_ids`` keeps the :data:`UNKNOWN_IDS_KEPT` most frequent ids."""

    accepted: Counter[str] = field(default_factory=Counter)
    rejected: Counter[str] = field(default_factory=Counter)
    rejected_by_type: Counter[tuple[str, str]] = field(default_factory=Counter)
    reboots: int = 0
    received: Counter[str] = field(default_factory=Counter)
    """Input messages from the vehicle (accepted or not), per type: does a stream arrive."""
    unknown_ids: Counter[int] = field(default_factory=Counter)

    def count_unknown(self, msg_id: int) -> None:
        """One message of an unknown id (space-saving top-k: bounded memory)."""
        u = self.unknown_ids
        if msg_id in u or len(u) < UNKNOWN_IDS_KEPT:
            u[msg_id] += 1
            return
        low, n = min(u.items(), key=lambda kv: kv[1])
        del u[low]
        u[msg_id] = n + 1

    @property
    def total_accepted(self) -> int:
        return sum(self.accepted.values())

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly summary."""
        return {
            "accepted": dict(self.accepted),
            "rejected": dict(self.rejected),
            "rejected_by_type": {f"{t}:{k}": n for (t, k), n in self.rejected_by_type.items()},
            "reboots": self.reboots,
            "unknown_ids_top": {str(i): n for i, n in self.unknown_ids.most_common(5)},
        }
