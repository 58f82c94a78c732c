"""Steady-segment selection: where the airflow and the heading held still long enough.

A tick is *steady* when, over a centred window of ``window_s``, the standard deviation of
every target component (A_r in C, m/s) is at most ``target_sd_max_m_s`` and that of the
(unwrapped) yaw at most ``yaw_sd_max_deg``, and every tick of the window is usable. A run
of steady ticks is cut where its 1-s block means drift more than ``drift_max_m_s`` from
the run's first block (a slow ramp is not steady). From the start of each piece
``settle_s`` are discarded (the observer's step response: several time constants m/k);
what remains must last ``min_duration_s``; pieces longer than ``max_duration_s`` (if set)
are split into equal parts, each one point.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SegmentParams:
    """Thresholds of steady-segment selection (units in the names)."""

    window_s: float = 2.0
    target_sd_max_m_s: float = 0.15
    yaw_sd_max_deg: float = 1.0
    drift_max_m_s: float = 0.2
    settle_time_constants: float = 5.0
    """Discarded after each change, in multiples of the observer's largest m/k."""
    min_duration_s: float = 3.0
    max_duration_s: float | None = None

    def __post_init__(self) -> None:
        for name in ("window_s", "target_sd_max_m_s", "yaw_sd_max_deg", "drift_max_m_s",
                     "min_duration_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"segment parameter {name} must be > 0, got "
                                 f"{getattr(self, name)!r}")
        if self.settle_time_constants < 0:
            raise ValueError(f"settle_time_constants must be >= 0, got "
                             f"{self.settle_time_constants!r}")
        if self.max_duration_s is not None and self.max_duration_s < self.min_duration_s:
            raise ValueError(f"max_duration_s {self.max_duration_s:g} must be >= "
                             f"min_duration_s ({self.min_duration_s:g})")


@dataclass(frozen=True)
class Segment:
    """Ticks ``start`` ≤ i < ``stop`` of one steady stretch (after settling)."""

    start: int
    stop: int

    def __len__(self) -> int:
        return self.stop - self.start


def _rolling_sd(x: np.ndarray, ok: np.ndarray, half: int) -> tuple[np.ndarray, np.ndarray]:
    """Centred rolling SD (N,) of x (N,) over 2·half+1 ticks and whether the window is whole
    and all-usable."""
    n = len(x)
    xz = np.where(ok, x, 0.0)
    c1 = np.concatenate([[0.0], np.cumsum(xz)])
    c2 = np.concatenate([[0.0], np.cumsum(xz * xz)])
    cb = np.concatenate([[0], np.cumsum(~ok)])
    i = np.arange(n)
    lo, hi = i - half, i + half + 1
    whole = (lo >= 0) & (hi <= n)
    lo, hi = np.clip(lo, 0, n), np.clip(hi, 0, n)
    cnt = hi - lo
    mean = (c1[hi] - c1[lo]) / cnt
    var = np.maximum((c2[hi] - c2[lo]) / cnt - mean * mean, 0.0)
    good = whole & (cb[hi] - cb[lo] == 0)
    return np.sqrt(var), good


def steady_mask(target: np.ndarray, yaw: np.ndarray, usable: np.ndarray, rate_hz: float,
                p: SegmentParams) -> np.ndarray:
    """(N,) bool: steady ticks. ``target`` (N, D) m/s, ``yaw`` (N,) rad, ``usable`` (N,)."""
    target = np.asarray(target, float).reshape(len(target), -1)
    usable = np.asarray(usable, bool) & np.isfinite(target).all(axis=1) & np.isfinite(yaw)
    half = max(1, round(p.window_s * rate_hz / 2))
    steady = usable.copy()
    for k in range(target.shape[1]):
        sd, good = _rolling_sd(target[:, k], usable, half)
        steady &= good & (sd <= p.target_sd_max_m_s)
    y = np.asarray(yaw, float).copy()
    if usable.any():
        y[~usable] = np.interp(np.flatnonzero(~usable), np.flatnonzero(usable), y[usable])
    yd = np.degrees(np.unwrap(y))
    sd, good = _rolling_sd(yd, usable, half)
    return steady & good & (sd <= p.yaw_sd_max_deg)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(),
                    strict=True))


def _split_drift(target: np.ndarray, a: int, b: int, block: int, drift: float
                 ) -> list[tuple[int, int]]:
    pieces, start = [], a
    ref = target[a : a + block].mean(axis=0)
    for s in range(a + block, b, block):
        m = target[s : min(s + block, b)].mean(axis=0)
        if np.abs(m - ref).max() > drift:
            pieces.append((start, s))
            start, ref = s, m
    pieces.append((start, b))
    return pieces


def find_segments(target: np.ndarray, yaw: np.ndarray, usable: np.ndarray, rate_hz: float,
                  settle_s: float, p: SegmentParams | None = None) -> list[Segment]:
    """Steady segments of one log's ticks (see the module doc); ``settle_s`` in s."""
    p = p or SegmentParams()
    target = np.asarray(target, float).reshape(len(target), -1)
    mask = steady_mask(target, yaw, usable, rate_hz, p)
    block = max(1, round(rate_hz))
    settle = round(settle_s * rate_hz)
    min_len = max(1, round(p.min_duration_s * rate_hz))
    max_len = None if p.max_duration_s is None else round(p.max_duration_s * rate_hz)
    out: list[Segment] = []
    for a, b in _runs(mask):
        for s0, s1 in _split_drift(target, a, b, block, p.drift_max_m_s):
            s0 += settle
            if s1 - s0 < min_len:
                continue
            parts = 1 if max_len is None else max(1, (s1 - s0) // max_len)
            edges = np.linspace(s0, s1, parts + 1).round().astype(int)
            out.extend(Segment(int(x), int(y)) for x, y in itertools.pairwise(edges))
    return out
