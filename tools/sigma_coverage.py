"""Coverage of windd's reported σ: the share of errors within ±1σ and ±2σ.

One definition for every benchmark in tools/. An honest σ covers about 0.68 of the errors
at ±1σ and 0.95 at ±2σ vertically; horizontally 0.68 and 0.95 where the errors lie along
one axis, 0.63 and 0.98 where they take every direction alike.

* Horizontal (:func:`windd.evaluation.metrics.horizontal_coverage`, the one `windd replay`
  reports): σ_h is windd's 1-σ *per axis* (WIND_COV's
  var_horiz), so E|e_h|² = 2σ_h² and an error is within ±kσ when |e_h| ≤ k √2 σ_h.
* Vertical (:func:`vertical_coverage`): |e_z| ≤ k σ_v.

Errors are estimate − truth (NED m/s); ticks whose σ is not finite and positive are left
out (they carry no claim).
"""

from __future__ import annotations

import math

import numpy as np

from windd.evaluation.metrics import horizontal_coverage  # the replay's own definition

__all__ = ["COVERAGE_KEYS", "coverage", "horizontal_coverage", "vertical_coverage"]

COVERAGE_KEYS = ("sigma_cover_1", "sigma_cover_2", "sigma_cover_v_1", "sigma_cover_v_2")
"""The keys :func:`coverage` returns: horizontal ±1σ, ±2σ; vertical ±1σ, ±2σ."""


def vertical_coverage(err_z: np.ndarray, sigma_v: np.ndarray) -> tuple[float, float]:
    """Shares of vertical errors (M,) within ±1σ_v and ±2σ_v; NaN for no errors."""
    err_z, sigma_v = np.asarray(err_z, float), np.asarray(sigma_v, float)
    if not len(err_z):
        return math.nan, math.nan
    r = np.abs(err_z) / sigma_v
    return float((r <= 1.0).mean()), float((r <= 2.0).mean())


def coverage(wind: np.ndarray, truth: np.ndarray, sigma_h: np.ndarray, sigma_v: np.ndarray,
             mask: np.ndarray) -> dict[str, float]:
    """Horizontal and vertical coverage over the ticks of ``mask`` (N,): ``wind`` and
    ``truth`` (N, 3) NED m/s, ``sigma_h`` / ``sigma_v`` (N,) m/s. Keys
    :data:`COVERAGE_KEYS`, plus ``n_h`` and ``n_v``, the ticks each share counts."""
    wind, truth = np.asarray(wind, float), np.asarray(truth, float)
    sigma_h, sigma_v = np.asarray(sigma_h, float), np.asarray(sigma_v, float)
    e = wind - truth
    base = np.asarray(mask, bool) & np.isfinite(e[:, :2]).all(axis=1) & np.isfinite(truth).all(
        axis=1)
    h = base & np.isfinite(sigma_h) & (sigma_h > 0)
    v = base & np.isfinite(e[:, 2]) & np.isfinite(sigma_v) & (sigma_v > 0)
    h1, h2 = horizontal_coverage(e[h, :2], sigma_h[h])
    v1, v2 = vertical_coverage(e[v, 2], sigma_v[v])
    return {"sigma_cover_1": h1, "sigma_cover_2": h2, "sigma_cover_v_1": v1,
            "sigma_cover_v_2": v2, "n_h": int(h.sum()), "n_v": int(v.sum())}
