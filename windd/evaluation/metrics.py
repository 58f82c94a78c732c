"""Accuracy metrics of a wind estimate against the truth (the paper's section V metrics).

All inputs are per tick: estimated and true wind (N, 3) NED m/s "towards", σ_h (per
horizontal axis) and σ_v (N,) m/s, and a mask of ticks to score. Horizontal speed: RMSE,
bias, error SD, Pearson r. Direction (meteorological "from", deg): the error is wrapped into
[−180, 180) before squaring (RMSE, bias, SD); correlation both as the circular correlation
coefficient (Jammalamadaka & SenGupta) and as Pearson r of the unwrapped series (what a
paper's "r of direction" usually is). Direction is scored only where the true horizontal
speed is at least ``min_dir_speed_m_s`` (direction is undefined in still air). Vertical:
RMSE, bias, SD of wind_d. Calibration of σ: ``sigma_cover_1``/``_2``, the share of
horizontal errors within ±1σ and ±2σ (:func:`horizontal_coverage`: |e_h| ≤ k √2 σ_h; for a
σ that means what it says 68 % and 95 % when the errors lie along one axis, 63 % and 98 %
when they take every direction alike), the share of
per-axis errors inside ±1σ_h and ±2σ_h (``within_1``/``_2``), and the same vertically.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from windd.core.frames import angle_diff_deg, direction_from_deg_batch


def _f(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def pearson_r(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two (N,) series (NaN if either is constant or N < 3)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if len(a) < 3:
        return math.nan
    da, db = a - a.mean(), b - b.mean()
    den = math.sqrt(float((da * da).sum()) * float((db * db).sum()))
    return float((da * db).sum()) / den if den > 0 else math.nan


def wrap_deg(d: np.ndarray) -> np.ndarray:
    """Angles (deg) wrapped into [−180, 180)."""
    return np.asarray(angle_diff_deg(np.asarray(d, float), 0.0), float)


def circular_corr(a_deg: np.ndarray, b_deg: np.ndarray) -> float:
    """Circular correlation coefficient of two angle series (deg), in [−1, 1]."""
    a, b = np.radians(np.asarray(a_deg, float)), np.radians(np.asarray(b_deg, float))
    if len(a) < 3:
        return math.nan
    ma = math.atan2(float(np.sin(a).mean()), float(np.cos(a).mean()))
    mb = math.atan2(float(np.sin(b).mean()), float(np.cos(b).mean()))
    sa, sb = np.sin(a - ma), np.sin(b - mb)
    den = math.sqrt(float((sa * sa).sum()) * float((sb * sb).sum()))
    return float((sa * sb).sum()) / den if den > 0 else math.nan


def unwrap_deg(d: np.ndarray) -> np.ndarray:
    """Unwrapped angle series (deg)."""
    return np.degrees(np.unwrap(np.radians(np.asarray(d, float))))


def horizontal_coverage(err_h: np.ndarray, sigma_h: np.ndarray) -> tuple[float, float]:
    """Shares of horizontal errors (M, 2) m/s within ±1σ and ±2σ, σ_h (M,) per axis:
    |e_h| ≤ k √2 σ_h (σ_h² = E|e_h|²/2). Errors all along one axis are then covered as a 1-D
    Gaussian is (68 %, 95 %), isotropic ones 63 %, 98 % — a per-axis count would call every
    cross-wind error of a one-directional error "covered" (NaN without ticks)."""
    err_h, sigma_h = np.asarray(err_h, float), np.asarray(sigma_h, float)
    ok = np.isfinite(err_h).all(axis=1) & np.isfinite(sigma_h) & (sigma_h > 0)
    if not ok.any():
        return math.nan, math.nan
    r = np.hypot(err_h[ok, 0], err_h[ok, 1]) / (math.sqrt(2.0) * sigma_h[ok])
    return float((r <= 1.0).mean()), float((r <= 2.0).mean())


def _err_stats(e: np.ndarray) -> dict[str, float | None]:
    if len(e) == 0:
        return {"rmse": None, "bias": None, "sd": None}
    return {"rmse": _f(math.sqrt(float(np.mean(e * e)))), "bias": _f(float(e.mean())),
            "sd": _f(float(e.std()))}


def direction_metrics(est_deg: np.ndarray, true_deg: np.ndarray) -> dict[str, Any]:
    """Direction errors and correlations for (N,) angle series (deg)."""
    e = wrap_deg(np.asarray(est_deg, float) - np.asarray(true_deg, float))
    out: dict[str, Any] = {"n": len(e), **_err_stats(e)}
    out["circular_r"] = _f(circular_corr(est_deg, true_deg))
    ue, ut = unwrap_deg(est_deg), unwrap_deg(true_deg)
    # Put both unwrapped series on the same turn, so r compares shapes, not 360° offsets.
    if len(ue):
        ue = ue - 360.0 * np.round((ue[0] - ut[0]) / 360.0)
    out["r_unwrapped"] = _f(pearson_r(ue, ut))
    return out


def wind_metrics(est: np.ndarray, true: np.ndarray, sigma_h: np.ndarray | None = None,
                 sigma_v: np.ndarray | None = None, mask: np.ndarray | None = None,
                 min_dir_speed_m_s: float = 0.5, vertical: bool = True) -> dict[str, Any]:
    """Metrics dict (JSON-able; None where undefined) of ``est`` vs ``true`` (N, 3).

    ``mask`` (N,) selects the ticks (default: all where both are finite). ``vertical``
    False leaves the vertical metrics out (truth without a measured vertical component).
    """
    est, true = np.asarray(est, float).reshape(-1, 3), np.asarray(true, float).reshape(-1, 3)
    ok = np.isfinite(est).all(axis=1) & np.isfinite(true).all(axis=1)
    if mask is not None:
        ok &= np.asarray(mask, bool)
    e, t = est[ok], true[ok]
    sp_e, sp_t = np.hypot(e[:, 0], e[:, 1]), np.hypot(t[:, 0], t[:, 1])
    out: dict[str, Any] = {"n": int(ok.sum())}
    out["speed_h"] = {**_err_stats(sp_e - sp_t), "r": _f(pearson_r(sp_e, sp_t)),
                      "true_mean": _f(float(sp_t.mean())) if len(t) else None}
    eh = e[:, :2] - t[:, :2]
    out["vector_h"] = {"rmse": _f(math.sqrt(float(np.mean((eh * eh).sum(axis=1)))))
                       if len(eh) else None,
                       "sd_n": _f(float(eh[:, 0].std())) if len(eh) else None,
                       "sd_e": _f(float(eh[:, 1].std())) if len(eh) else None}
    d = sp_t >= min_dir_speed_m_s
    out["direction"] = {"min_speed_m_s": min_dir_speed_m_s, **direction_metrics(
        direction_from_deg_batch(e[d, 0], e[d, 1]), direction_from_deg_batch(t[d, 0], t[d, 1]))}
    if vertical:
        out["vertical"] = {**_err_stats(e[:, 2] - t[:, 2]), "r": _f(pearson_r(e[:, 2], t[:, 2]))}
    if sigma_h is not None:
        sh = np.asarray(sigma_h, float)[ok]
        good = np.isfinite(sh)
        a = np.abs(eh[good]) / sh[good, None]
        c1, c2 = horizontal_coverage(eh, sh)
        out["sigma_h"] = {"mean": _f(float(sh[good].mean())) if good.any() else None,
                          "sigma_cover_1": _f(c1), "sigma_cover_2": _f(c2),
                          "within_1": _f(float((a <= 1).mean())) if good.any() else None,
                          "within_2": _f(float((a <= 2).mean())) if good.any() else None}
    if vertical and sigma_v is not None:
        sv = np.asarray(sigma_v, float)[ok]
        good = np.isfinite(sv)
        a = np.abs(e[good, 2] - t[good, 2]) / sv[good]
        out["sigma_v"] = {"mean": _f(float(sv[good].mean())) if good.any() else None,
                          "sigma_cover_1": _f(float((a <= 1).mean())) if good.any() else None,
                          "sigma_cover_2": _f(float((a <= 2).mean())) if good.any() else None,
                          "within_1": _f(float((a <= 1).mean())) if good.any() else None,
                          "within_2": _f(float((a <= 2).mean())) if good.any() else None}
    return out


def metrics_by_level(est: np.ndarray, true: np.ndarray, sigma_h: np.ndarray | None = None,
                     sigma_v: np.ndarray | None = None, mask: np.ndarray | None = None,
                     step_m_s: float = 1.0, **kw: Any) -> dict[str, dict[str, Any]]:
    """:func:`wind_metrics` per true horizontal speed level (rounded to ``step_m_s``), keyed
    by the level as text ("0", "1", …): the paper's per-speed tunnel table."""
    true = np.asarray(true, float).reshape(-1, 3)
    lv = np.round(np.hypot(true[:, 0], true[:, 1]) / step_m_s) * step_m_s
    base = np.isfinite(lv) if mask is None else (np.asarray(mask, bool) & np.isfinite(lv))
    out = {}
    for v in np.unique(lv[base]):
        out[f"{v:g}"] = wind_metrics(est, true, sigma_h, sigma_v, base & (lv == v), **kw)
    return out
