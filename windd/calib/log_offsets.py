"""Aligning the force offsets of the logs of one calibration.

The observer's force at zero airspeed moves from flight to flight (accelerometer
repeatability, thrust-curve drift; 0.03–0.3 N on the simulator's M300-like, whose drag at
1 m/s is ≈ 0.2–0.3 N). A map fitted to the points of two flights whose zeros differ must read
both zeros as zero airspeed: it gets a plateau as wide as the difference and under-reads every
airspeed whose force lies near it — measured on the accuracy benchmark's tunnel sweep plus
vertical sweep, whose zeros differ by up to 0.27 N: the trimmed 1 m/s figure 0.28 m/s
aligned to 0.15.

Each log whose truth reaches zero airspeed (hovers in still air, a tunnel's 0 m/s level) is
shifted so that the mean force of its zero-airspeed points equals the mean over those logs of
their zeros — the mean, so that the map's zero is the best guess for the next flight, whose
offset is unknown too. Logs without such points (an unknown wind, a truth that never reaches
zero) are left as they are. With fewer than two such logs nothing is shifted.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

ZERO_AIRSPEED_M_S = 0.3
"""A point whose true |A_r| is below this on both the horizontal and the vertical axis is a
zero-airspeed point."""


@dataclass(frozen=True)
class LogOffsets:
    """Per log (L): ``shift_n`` (L, 3) N added to its forces in C (zeros where not shifted),
    ``zero_points`` (L,) its zero-airspeed points, ``shifted`` (L,) whether it was aligned."""

    shift_n: np.ndarray
    zero_points: np.ndarray
    shifted: np.ndarray


def zero_airspeed_mask(ar_c: np.ndarray) -> np.ndarray:
    """(P,) points whose target A_r (P, 3) m/s is zero within :data:`ZERO_AIRSPEED_M_S`."""
    ar = np.asarray(ar_c, float)
    return (np.hypot(ar[:, 0], ar[:, 1]) < ZERO_AIRSPEED_M_S) & (np.abs(ar[:, 2])
                                                                  < ZERO_AIRSPEED_M_S)


def align_log_offsets(f_c: np.ndarray, ar_c: np.ndarray, log_index: np.ndarray,
                      eligible: Sequence[bool]) -> tuple[np.ndarray, LogOffsets]:
    """Forces (P, 3) N with each eligible log's zero moved to the common zero (module doc).

    ``f_c`` (P, 3) mean observer force per point in C, ``ar_c`` (P, 3) its target (m/s),
    ``log_index`` (P,) the log of each point (0..L−1), ``eligible`` (L,) whether that log's
    targets are known (not estimated from the same forces, as an unknown-steady wind is)."""
    f = np.array(f_c, float)
    li = np.asarray(log_index, int)
    n_logs = len(eligible)
    zero = zero_airspeed_mask(ar_c)
    counts = np.array([int((zero & (li == j)).sum()) for j in range(n_logs)])
    use = [j for j in range(n_logs) if eligible[j] and counts[j] > 0]
    shift = np.zeros((n_logs, 3))
    shifted = np.zeros(n_logs, bool)
    if len(use) < 2:
        return f, LogOffsets(shift, counts, shifted)
    zeros = {j: f[zero & (li == j)].mean(axis=0) for j in use}
    common = np.mean([zeros[j] for j in use], axis=0)
    for j in use:
        shift[j] = common - zeros[j]
        f[li == j] += shift[j]
    shifted[use] = True
    return f, LogOffsets(shift, counts, shifted)
