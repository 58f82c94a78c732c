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

Logs whose targets come from an estimated wind (``--truth unknown-steady``) have no known
zero; their horizontal offsets are found from the map instead (:func:`align_by_map`): an
offset δ moves every point of its log by the same force, which to first order moves that
log's residuals (target − map) by the map's slope J(f) δ — a different change at every
airspeed and, as the yaw turns, in every direction of the body, while the log's wind is
fixed in NED. Each such log's δ is the least-squares solution of residual ≈ J δ, refitted a
few times, with the map of the *other* logs (the log's own points would let the map absorb
its offset); relative to the logs with a known target if there are any, else to their mean.
Measured on the simulator's steady-wind pattern flown four times (another flight's IMU
offsets each): the offsets found are within 0.03–0.06 N of the true ones (0.03–0.22 N
apart), against which the map had been blurred.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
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
    by_map: np.ndarray
    """(L,) whether the shift came from the map (:func:`align_by_map`), not from a zero."""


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
        return f, LogOffsets(shift, counts, shifted, np.zeros(n_logs, bool))
    zeros = {j: f[zero & (li == j)].mean(axis=0) for j in use}
    common = np.mean([zeros[j] for j in use], axis=0)
    for j in use:
        shift[j] = common - zeros[j]
        f[li == j] += shift[j]
    shifted[use] = True
    return f, LogOffsets(shift, counts, shifted, np.zeros(n_logs, bool))


MapFit = Callable[[np.ndarray, np.ndarray], Callable[[np.ndarray], np.ndarray]]
"""fit(f_c (P, 3) N, ar_c (P, 3) m/s) → predict(f_c (Q, 3)) → horizontal A_r (Q, 2) m/s."""
MIN_LOG_POINTS = 10
"""A log with fewer points is not aligned by the map (its δ would fit its noise)."""


def align_by_map(f_c: np.ndarray, ar_c: np.ndarray, log_index: np.ndarray,
                 free: Sequence[bool], fit: MapFit, iterations: int = 4,
                 step_n: float = 0.02, tol_n: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Forces (P, 3) N with the horizontal offset of each ``free`` log (L,) removed (module
    doc), and the shifts (L, 3) N added per log (z and the fixed logs' rows zero).

    ``fit`` builds the map from the other logs' current points; its slope J is taken by
    central differences of ``step_n`` N. The shifts of the free logs are relative to the fixed logs
    (those with ``free`` false that have points) when any, else to their own mean."""
    f = np.array(f_c, float)
    ar = np.asarray(ar_c, float)
    li = np.asarray(log_index, int)
    n_logs = len(free)
    counts = np.bincount(li, minlength=n_logs)
    move = [j for j in range(n_logs) if free[j] and counts[j] >= MIN_LOG_POINTS]
    anchored = any(not free[j] and counts[j] > 0 for j in range(n_logs))
    total = np.zeros((n_logs, 3))
    if len(move) < (1 if anchored else 2):
        return f, total
    n_with = int((counts > 0).sum())
    for _ in range(iterations):
        step = np.zeros((n_logs, 2))
        fh = np.hypot(f[:, 0], f[:, 1])
        for j in move:
            own = li == j
            predict = fit(f[~own], ar[~own])     # the map of the other logs: none absorbed
            lo, hi = fh[~own].min(), fh[~own].max()
            sel = own & (fh >= lo) & (fh <= hi)  # where that map interpolates
            if sel.sum() < MIN_LOG_POINTS:
                continue
            res = ar[sel, :2] - predict(f[sel])
            jac = np.empty((int(sel.sum()), 2, 2))
            for k in range(2):
                d = np.zeros(3)
                d[k] = step_n
                jac[:, :, k] = (predict(f[sel] + d) - predict(f[sel] - d)) / (2.0 * step_n)
            step[j] = np.linalg.lstsq(jac.reshape(-1, 2), res.reshape(-1), rcond=None)[0]
        if not anchored:
            # Each log went all the way to the others' mean; the common zero is the mean of
            # all of them, (L − 1)/L of that way.
            step[move] *= (n_with - 1) / n_with
            step[move] -= step[move].mean(axis=0)
        for j in move:
            f[li == j, :2] += step[j]
        total[:, :2] += step
        if np.abs(step).max() < tol_n:
            break
    return f, total
