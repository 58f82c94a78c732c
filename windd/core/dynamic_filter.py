"""The gain-scheduled dynamic filter that smooths the wind estimate.

A first-order low-pass y ← y + α (x − y) whose time constant τ(s) is interpolated from a
schedule on the horizontal airspeed s (m/s): long at low airspeed, where the force signal is
small against the observer's noise, short at high airspeed, where lag costs most. α is the
exact discretisation 1 − exp(−δt/τ). The paper schedules on "the estimated wind speed"; for
the hovering vehicle of its experiments that *is* the airspeed, and in flight the SNR is set
by the airspeed, so that is what the schedule reads. The schedule input is the unfiltered
airspeed of the same tick, which makes the filter linear time-varying (batch = streaming).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

_SCAN_BLOCK = 64  # block length of the batch scan; Π(1 − α) over a block stays ≫ 1e-300


@dataclass(frozen=True)
class FilterSchedule:
    """τ (s) at airspeeds (m/s), linear in between and held beyond the ends."""

    speeds_m_s: tuple[float, ...] = (0.0, 2.0, 5.0, 10.0)
    taus_s: tuple[float, ...] = (2.0, 1.2, 0.6, 0.3)

    def tau1(self, speed: float) -> float:
        """τ (s) at airspeed ``speed`` (m/s)."""
        # Plain-float interpolation (np.interp costs ~3 µs a call); same as ``alpha``.
        xs, ys = self.speeds_m_s, self.taus_s
        if speed <= xs[0]:
            return ys[0]
        if speed >= xs[-1]:
            return ys[-1]
        i = 1
        while xs[i] < speed:
            i += 1
        w = (speed - xs[i - 1]) / (xs[i] - xs[i - 1])
        return ys[i - 1] + w * (ys[i] - ys[i - 1])

    def alpha1(self, speed: float, dt_s: float) -> float:
        """α for one tick of ``dt_s`` at airspeed ``speed``."""
        return -math.expm1(-dt_s / self.tau1(speed))

    def tau(self, speed: np.ndarray) -> np.ndarray:
        """τ (N,) s for airspeeds (N,)."""
        return np.interp(np.asarray(speed, float), self.speeds_m_s, self.taus_s)

    def alpha(self, speed: np.ndarray, dt_s: float) -> np.ndarray:
        """α (N,) for airspeeds (N,)."""
        return -np.expm1(-dt_s / self.tau(speed))


def scheduled_filter_batch(x: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """y(0) = x(0); y(k) = y(k−1) + α(k) (x(k) − y(k−1)) for x (N, C), α (N,).

    Solved in blocks: within a block y(k) = P(k) [y₀ + Σ_{j≤k} α(j) x(j) / P(j)] with
    P(k) = Π_{j≤k} (1 − α(j)); only the block boundaries are sequential.
    """
    x = np.asarray(x, float)
    n = len(x)
    out = np.empty_like(x)
    if n == 0:
        return out
    out[0] = x[0]  # α(0) = 1: the filter starts at the first input
    m = n - 1
    if m == 0:
        return out
    # Samples 1..n−1 in blocks of _SCAN_BLOCK (padded with α = 0, which changes nothing):
    # every block's products and sums at once; only the carry between blocks is sequential.
    nb = -(-m // _SCAN_BLOCK)
    d = x.shape[1]
    aa = np.zeros(nb * _SCAN_BLOCK)
    aa[:m] = np.asarray(alpha, float)[1:]
    xx = np.zeros((nb * _SCAN_BLOCK, d))
    xx[:m] = x[1:]
    aa = aa.reshape(nb, _SCAN_BLOCK)
    xx = xx.reshape(nb, _SCAN_BLOCK, d)
    p = np.cumprod(1.0 - aa, axis=1)
    acc = np.cumsum((aa / p)[:, :, None] * xx, axis=1)
    y0 = np.empty((nb, d))
    y = x[0].tolist()
    p_end, acc_end = p[:, -1].tolist(), acc[:, -1].tolist()
    for k in range(nb):  # y at each block's start; scalar Python, one step per block
        y0[k] = y
        pk, ak = p_end[k], acc_end[k]
        y = [pk * (y[j] + ak[j]) for j in range(d)]
    out[1:] = (p[:, :, None] * (y0[:, None, :] + acc)).reshape(-1, d)[:m]
    return out
