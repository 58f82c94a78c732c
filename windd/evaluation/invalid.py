"""Why a replay's ticks were not valid: the share of invalid ticks and its reasons.

A tick is invalid for input reasons (a stream missing or older than its maximum age, an
autopilot reboot: :class:`~windd.core.telemetry.SampleFlag`) or estimator reasons (no model,
warming up after a (re)start, a wind beyond physical bounds:
:class:`~windd.core.estimator.EstimateFlag`). A tick may have several reasons, so the
reasons' shares can add up to more than the invalid share.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from windd.core.estimator import EstimateFlag
from windd.core.telemetry import SampleFlag

INVALID_WARN_SHARE = 0.2
"""A replay with more than this share of invalid ticks (dimensionless, 0..1) warns, naming
the reasons."""

_ESTIMATOR_REASONS = (EstimateFlag.NO_MODEL, EstimateFlag.WARMING_UP, EstimateFlag.IMPLAUSIBLE)
_WORDS = {
    "NO_ATTITUDE": "no attitude yet", "NO_IMU": "no IMU yet", "NO_VELOCITY": "no velocity yet",
    "NO_THRUST": "no thrust yet", "STALE_ATTITUDE": "attitude stale",
    "STALE_IMU": "IMU stale", "STALE_VELOCITY": "velocity stale",
    "STALE_THRUST": "thrust stale", "REBOOT": "autopilot reboot", "NO_MODEL": "no model",
    "WARMING_UP": "warming up", "IMPLAUSIBLE": "wind beyond physical bounds",
}


def invalid_summary(sample_flags: np.ndarray, estimate_flags: np.ndarray,
                    valid: np.ndarray) -> dict[str, Any]:
    """``{"ticks", "invalid_ticks", "invalid_share", "by_reason": {name: share of all
    ticks}}`` for per-tick SampleFlag bits (N,), EstimateFlag bits (N,) and validity (N,)."""
    sf = np.asarray(sample_flags, np.int64)
    ef = np.asarray(estimate_flags, np.int64)
    bad = ~np.asarray(valid, bool)
    n = len(bad)
    by: dict[str, float] = {}
    flags = [(f, sf) for f in SampleFlag if f] + [(f, ef) for f in _ESTIMATOR_REASONS]
    for f, col in flags:
        k = int(np.count_nonzero(bad & ((col & int(f)) != 0)))
        if k:
            by[str(f.name)] = k / n
    return {"ticks": n, "invalid_ticks": int(bad.sum()),
            "invalid_share": float(bad.sum()) / n if n else 0.0,
            "by_reason": dict(sorted(by.items(), key=lambda kv: -kv[1]))}


def invalid_warning(summary: dict[str, Any], extra: str = "",
                    threshold: float = INVALID_WARN_SHARE) -> str | None:
    """One sentence when more than ``threshold`` of the ticks are invalid, else None.
    ``extra``: more detail to append (e.g. the decoder's rejections)."""
    share = summary["invalid_share"]
    if share <= threshold:
        return None
    why = ", ".join(f"{_WORDS.get(k, k)} {v:.0%}" for k, v in summary["by_reason"].items())
    text = (f"{share:.0%} of {summary['ticks']} ticks invalid"
            + (f" ({why} of the ticks)" if why else ""))
    return text + (f"; {extra}" if extra else "")


def rejection_note(stats: Any, top: int = 3) -> str:
    """The decoder's largest rejections, e.g. ``"decoder rejected 4100 ATTITUDE
    (out_of_range)"``, ignoring types it does not use; "" when none."""
    rej = getattr(stats, "rejected_by_type", None)
    if not rej:
        return ""
    items = [(n, t, k) for (t, k), n in rej.items() if k not in ("ignored", "superseded")]
    items.sort(reverse=True)
    if not items:
        return ""
    return "decoder rejected " + ", ".join(f"{n} {t} ({k})" for n, t, k in items[:top])
