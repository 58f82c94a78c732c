"""Uncertainty: 1-σ of the horizontal and vertical wind, and the calibrated range.

σ comes from calibration: the cross-validated residuals of the force-to-wind map (its bias
where the data leave it) plus the short-term noise of the streaming estimate in steady
conditions, both binned by airspeed (the σ pass scales a table to cover its held-out
errors as a Gaussian σ would, :func:`gaussian_scale`). Beyond the largest calibrated
airspeed σ grows in proportion to the airspeed. The calibrated range is kept per direction
sector of the horizontal force in C, and as an interval of f_z; leaving it sets the
extrapolation flag.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SigmaTable:
    """σ (m/s) at airspeed bin centres ``speeds`` (m/s), linear in between.

    Below the first centre σ is the first value; above the last it scales with speed.
    """

    speeds: tuple[float, ...]
    sigmas: tuple[float, ...]

    def eval1(self, speed: float) -> float:
        """σ (m/s) at airspeed ``speed`` (m/s)."""
        s, v = self.speeds, self.sigmas
        if speed <= s[0]:
            return v[0]
        if speed >= s[-1]:
            return v[-1] * (speed / s[-1]) if s[-1] > 0 else v[-1]
        lo, hi = 0, len(s) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if s[mid] <= speed:
                lo = mid
            else:
                hi = mid
        w = (speed - s[lo]) / (s[hi] - s[lo])
        return v[lo] + w * (v[hi] - v[lo])

    def __call__(self, speed: np.ndarray) -> np.ndarray:
        """σ (N,) at airspeeds (N,)."""
        speed = np.asarray(speed, float)
        out = np.interp(speed, self.speeds, self.sigmas)
        if self.speeds[-1] > 0:
            above = speed > self.speeds[-1]
            out[above] = self.sigmas[-1] * speed[above] / self.speeds[-1]
        return out


def sigma_table(speed: np.ndarray, residual: np.ndarray, noise: np.ndarray | None = None,
                bin_width: float = 1.0, min_points: int = 5, floor: float = 0.02,
                less: np.ndarray | None = None) -> SigmaTable:
    """Bin ``residual`` (and ``noise`` SDs) by ``speed`` (m/s) into RMS σ per bin; ``less``
    (variances, m²/s²) is what another term of σ already holds, taken off each bin's mean.

    Bins with fewer than ``min_points`` are merged into their neighbour; σ never falls
    below ``floor`` (m/s) — no calibration is perfect.
    """
    speed = np.asarray(speed, float)
    var = np.asarray(residual, float) ** 2
    if noise is not None:
        var = var + np.asarray(noise, float) ** 2
    if less is not None:
        var = var - np.asarray(less, float)
    edges = np.arange(0.0, max(float(speed.max()), 0.0) + bin_width, bin_width)
    which = np.clip(np.digitize(speed, edges) - 1, 0, max(len(edges) - 1, 0))
    centres, sigmas = [], []
    pend_s, pend_v = [], []
    for b in range(int(which.max()) + 1):
        sel = which == b
        pend_s.extend(speed[sel].tolist())
        pend_v.extend(var[sel].tolist())
        if len(pend_s) >= min_points:
            centres.append(float(np.mean(pend_s)))
            sigmas.append(max(math.sqrt(max(float(np.mean(pend_v)), 0.0)), floor))
            pend_s, pend_v = [], []
    if pend_s:
        if centres:
            n_last = min_points
            sigmas[-1] = max(math.sqrt(max((sigmas[-1] ** 2 * n_last + sum(pend_v))
                                           / (n_last + len(pend_v)), 0.0)), floor)
            centres[-1] = float(np.mean([centres[-1], *pend_s]))
        else:
            centres.append(float(np.mean(pend_s)))
            sigmas.append(max(math.sqrt(max(float(np.mean(pend_v)), 0.0)), floor))
    return SigmaTable(tuple(centres), tuple(sigmas))


GAUSSIAN_SHARES = (0.6827, 0.9545)
"""The shares of a Gaussian error within ±1σ and ±2σ."""


def gaussian_scale(ratio: np.ndarray, ratio2: np.ndarray | None = None,
                   grid: np.ndarray | None = None) -> float:
    """κ such that σ·κ covers held-out errors most like a Gaussian σ does: ``ratio`` (M,)
    each error over its table σ (|e_h| / √2σ_h horizontally, |e_z| / σ_v vertically);
    κ minimises (P(r ≤ κ) − 0.6827)² + (P(r₂ ≤ κ) − 0.9545)², where r₂ = r/2 (``ratio2``
    None) is the ratio at which an error is within ±2σ.

    When σ has a part κ does not scale (σ² = κ²t² + l: the lag term), an error e is within
    ±1σ when √(e² − l)/t ≤ κ and within ±2σ when √(e²/4 − l)/t ≤ κ: those are ``ratio``
    and ``ratio2`` (:func:`coverage_ratios`).

    The RMS is the right σ of a Gaussian error; errors with heavier tails (a wind estimate
    in manoeuvres, mostly small, sometimes lagging a gust) are covered by their RMS 75–80 %
    at ±1σ and ~96 % at ±2σ, and WIND_COV's reader takes σ as a Gaussian's. The shares are
    step functions of κ: a grid (0.5–2, step 0.005) finds the minimum exactly enough, where
    a gradient optimiser (scipy.optimize) would stall on the steps. 1.0 without errors."""
    ratio = np.asarray(ratio, float)
    ratio2 = ratio / 2 if ratio2 is None else np.asarray(ratio2, float)
    ok = np.isfinite(ratio) & np.isfinite(ratio2)
    r, r2 = np.sort(ratio[ok]), np.sort(ratio2[ok])
    if not len(r):
        return 1.0
    k = np.arange(0.5, 2.0 + 1e-9, 0.005) if grid is None else np.asarray(grid, float)
    p1 = np.searchsorted(r, k, side="right") / len(r)
    p2 = np.searchsorted(r2, k, side="right") / len(r)
    cost = (p1 - GAUSSIAN_SHARES[0]) ** 2 + (p2 - GAUSSIAN_SHARES[1]) ** 2
    return float(k[int(np.argmin(cost))])


def coverage_ratios(err: np.ndarray, table_sd: np.ndarray, extra_var: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray]:
    """The ratios (M,) of :func:`gaussian_scale` for errors ``err`` (M,) m/s, their table's
    σ ``table_sd`` (M,) and the variance ``extra_var`` (M,) m²/s² that σ holds besides:
    √(e² − l)/t and √(e²/4 − l)/t (0 where l alone covers the error)."""
    e2 = np.asarray(err, float) ** 2
    extra_var = np.asarray(extra_var, float)
    t = np.asarray(table_sd, float)
    return (np.sqrt(np.maximum(e2 - extra_var, 0.0)) / t,
            np.sqrt(np.maximum(e2 / 4 - extra_var, 0.0)) / t)


def scaled(table: SigmaTable, factor: float) -> SigmaTable:
    """``table`` with every σ times ``factor``."""
    return SigmaTable(table.speeds, tuple(v * factor for v in table.sigmas))


SECTORS = 24
"""Direction sectors (15° each) of the horizontal force over which the range is kept."""
MAX_SIGMA_GROWTH = 10.0
"""The most σ grows beyond the calibrated range (:meth:`CalibratedRange.growth_h1`): far
beyond it, or in a direction no calibration force had, the estimate is flagged and σ stays
finite for the readers of WIND_COV."""


@dataclass(frozen=True)
class CalibratedRange:
    """Where the model was trained: largest |f_h| (N) per sector of atan2(n, m), and f_z (N)."""

    fh_max: tuple[float, ...]
    fz_min: float
    fz_max: float
    margin: float = 0.05
    """Relative slack before a point counts as extrapolation."""

    def _limit(self, m: float, n: float) -> float:
        k = int((math.atan2(n, m) + math.pi) / (2 * math.pi) * SECTORS) % SECTORS
        # A sector's own limit, or its neighbours' if it saw less (sparse sectors).
        return max(self.fh_max[k - 1], self.fh_max[k], self.fh_max[(k + 1) % SECTORS])

    def widened(self, fh_max: tuple[float, ...]) -> CalibratedRange:
        """This range with each sector's limit at least ``fh_max`` (N, :data:`SECTORS`)."""
        return dataclasses.replace(self, fh_max=tuple(
            max(a, b) for a, b in zip(self.fh_max, fh_max, strict=True)))

    def _z_bounds(self) -> tuple[float, float, float]:
        """The calibrated f_z span and the flag's bounds beyond it (N, :attr:`margin` added)."""
        span = self.fz_max - self.fz_min
        return span, self.fz_min - self.margin * span, self.fz_max + self.margin * span

    def growth_h1(self, m: float, n: float) -> float:
        """How much the horizontal force (m, n) makes σ grow: 1 within its sector's limit
        (and :attr:`margin`), beyond it |f_h| over that limit — 1 + the distance beyond in
        units of the calibrated span from no force to the limit: σ doubles at twice the
        calibrated force — at most :data:`MAX_SIGMA_GROWTH`."""
        mag = math.hypot(m, n)
        if math.isnan(mag):
            return 1.0
        limit = self._limit(m, n) * (1 + self.margin)
        if not mag > limit:
            return 1.0
        return min(mag / limit, MAX_SIGMA_GROWTH) if limit > 0 else MAX_SIGMA_GROWTH

    def growth_z1(self, fz: float) -> float:
        """How much the vertical force f_z makes σ grow: 1 within the calibrated f_z (and
        :attr:`margin`), beyond it 1 + the distance beyond in units of the calibrated span,
        at most :data:`MAX_SIGMA_GROWTH`."""
        span, lo, hi = self._z_bounds()
        if fz < lo:
            d = lo - fz
        elif fz > hi:
            d = fz - hi
        else:
            return 1.0
        return min(1.0 + d / span, MAX_SIGMA_GROWTH) if span > 0 else MAX_SIGMA_GROWTH

    def growth_h(self, f_c: np.ndarray) -> np.ndarray:
        """:meth:`growth_h1` for forces (N, ≥2)."""
        m, n = f_c[:, 0], f_c[:, 1]
        k = _sectors(m, n)
        lim = np.asarray(self.fh_max)
        limit = np.maximum(np.maximum(lim[k - 1], lim[k]), lim[(k + 1) % SECTORS])
        limit = limit * (1 + self.margin)
        mag = np.hypot(m, n)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(limit > 0, mag / limit, MAX_SIGMA_GROWTH)
        return np.where(mag > limit, np.minimum(ratio, MAX_SIGMA_GROWTH), 1.0)

    def growth_z(self, f_c: np.ndarray) -> np.ndarray:
        """:meth:`growth_z1` for forces (N, 3)."""
        span, lo, hi = self._z_bounds()
        fz = f_c[:, 2]
        d = np.where(fz < lo, lo - fz, np.where(fz > hi, fz - hi, 0.0))
        beyond = (fz < lo) | (fz > hi)
        g = np.minimum(1.0 + d / span, MAX_SIGMA_GROWTH) if span > 0 else MAX_SIGMA_GROWTH
        return np.where(beyond, g, 1.0)

    def outside_h(self, f_c: np.ndarray) -> np.ndarray:
        """True (N,) where the horizontal force (N, ≥2) lies beyond its sector's limit."""
        return self.growth_h(f_c) > 1.0

    def outside_z(self, f_c: np.ndarray) -> np.ndarray:
        """True (N,) where the vertical force (N, 3) lies beyond the calibrated f_z."""
        return self.growth_z(f_c) > 1.0


def _sectors(m: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Sector index (N,) of atan2(n, m), 0 … :data:`SECTORS` − 1."""
    ang = np.nan_to_num(np.arctan2(n, m))   # NaN forces: any sector (never beyond)
    return (((ang + math.pi) / (2 * math.pi) * SECTORS).astype(int)) % SECTORS


def sector_fh_max(f_c: np.ndarray, quantile: float = 1.0) -> tuple[float, ...]:
    """Per sector of atan2(n, m) (:data:`SECTORS`), the ``quantile`` of |f_h| (N) of the
    forces (N, ≥2) in it (1: the largest); 0 for an empty sector."""
    m, n = f_c[:, 0], f_c[:, 1]
    k = _sectors(m, n)
    mag = np.hypot(m, n)
    return tuple(float(np.quantile(mag[k == s], quantile)) if np.any(k == s) else 0.0
                 for s in range(SECTORS))


def calibrated_range(f_c: np.ndarray) -> CalibratedRange:
    """The range covered by training forces (N, 3) in C."""
    return CalibratedRange(sector_fh_max(f_c), float(f_c[:, 2].min()), float(f_c[:, 2].max()))
