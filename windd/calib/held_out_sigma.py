"""σ from held-out estimates: what the estimator's output really misses on flight it did not
learn from.

The map's held-out residual at a calibration point is not the error of the estimate: a
time-resolved point is one tick's force (noisier than the dynamic filter's output), a
steady point a long average (quieter than any tick), and neither includes what the
triangle and the filter add. So for every fold of the calibration's own cross-validation
the maps are refitted without that fold's points (at the λ, load scaling, K and J the fit
chose), the estimator runs over the logs with that fold model, and its output is compared
with the truth at the ticks the fold held out: whole blocks of a time-resolved log, the
settled ticks of a held-out steady segment. The per-axis RMS of those errors, binned by
the estimate's airspeed, is the σ table (horizontal per form; vertical by the 3-D airspeed:
edgewise inflow moves the vertical force too, so the vertical error grows with the
horizontal airspeed as much as with the vertical), scaled by the one factor κ that makes
it cover those errors most like a Gaussian σ does at ±1σ and ±2σ
(:func:`~windd.core.uncertainty.gaussian_scale`: heavy-tailed errors are over-covered by
their RMS at ±1σ; κ is in the summary). The
flight-to-flight force offset, which no calibration sees in its own flights, is added by
the estimator at run time (``sigma_bias = "live"``), and so is the estimate's lag in
changing air (:mod:`windd.core.lag_sigma`, ``sigma_lag``): the fold estimators carry that
term, each bin's mean lag variance is taken off the table's, and κ scales the table alone
(:func:`~windd.core.uncertainty.coverage_ratios`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from windd.calib.dataset import LogData, Points
from windd.core.estimator import EstimatorParams, WindEstimator
from windd.core.model_fit import cv_tests
from windd.core.tps import TpsMap
from windd.core.uncertainty import coverage_ratios, gaussian_scale, scaled, sigma_table
from windd.core.vertical import fit_vertical
from windd.core.wind_model import FORMS, WindModel

SIGMA_FOLDS = 20
"""Folds of the σ pass (at least)."""
SETTLE_TAU = 3.0
"""Steady segments are scored from this many dynamic-filter time constants into them."""
TRANSIENT_M_S = 0.3
"""Ticks where the true wind differs from itself lagged by the estimator's response (the
observer's and the dynamic filter's time constants) by more than this are not scored: a
tunnel's speed ramp, not the estimator's accuracy. σ is the error where the air changes
more slowly than the estimate can follow; in a faster change the estimate lags."""


def fold_model(model: WindModel, train: np.ndarray) -> WindModel:
    """``model`` with its maps refitted on the training points ``train`` (indices into its
    table) at the model's own λ, load scaling, K and J."""
    t = model.table
    x = model.tps_inputs(t.f_c[:, :2], t.load)
    w = None if t.weight is None else np.asarray(t.weight, float)[train]
    cap = model.meta.get("max_centres")
    ar = t.ar_c
    speed = np.hypot(ar[:, 0], ar[:, 1])
    vector = TpsMap(x[train], ar[train, :2], model.vector.smoothing, w, cap)
    scalar = TpsMap(x[train], speed[train], model.scalar.smoothing, w, cap)
    fh = np.hypot(t.f_c[:, 0], t.f_c[:, 1])
    vertical = fit_vertical(t.f_c[train, 2], fh[train], ar[train, 2], model.vertical.degree,
                            len(model.vertical.fh_coeffs), w)
    return dataclasses.replace(model, vector=vector, scalar=scalar, vertical=vertical)


def _held_out_ticks(d: LogData, pts: Points, sel: np.ndarray, block_s: float,
                    params: EstimatorParams) -> np.ndarray:
    """(N,) ticks of log ``d`` that the held-out points ``sel`` (mask over ``pts``, this
    log's) stand for."""
    t = d.t_s
    out = np.zeros(len(t), bool)
    if not sel.any():
        return out
    steady_air = ~_transient(d, params)
    kind = pts.kind[sel]
    if (kind == "time").any():
        t_first = float(t[np.flatnonzero(d.usable)[0]])
        blocks = set((pts.block[sel][kind == "time"] % 1_000_000).tolist())
        tick_block = np.floor((t - t_first) / block_s).astype(np.int64)
        out |= d.usable & np.isin(tick_block, list(blocks)) & steady_air
    for t0, t1, ar in zip(pts.t0_s[sel][kind == "steady"], pts.t1_s[sel][kind == "steady"],
                          pts.ar_c[sel][kind == "steady"], strict=True):
        sp = float(np.hypot(ar[0], ar[1]))
        tau = float(np.interp(sp, params.schedule.speeds_m_s, params.schedule.taus_s))
        out |= (t >= t0 + SETTLE_TAU * tau) & (t <= t1) & steady_air
    return out


def _transient(d: LogData, params: EstimatorParams) -> np.ndarray:
    """(N,) ticks where the true wind is changing faster than the estimate can follow
    (:data:`TRANSIENT_M_S`)."""
    from scipy.signal import lfilter

    w = np.asarray(d.truth_wind, float)
    ok = np.isfinite(w).all(axis=1)
    out = ~ok
    if not ok.any():
        return out
    sched = params.schedule
    tau = params.mass_kg / min(params.gains_kg_s) + float(max(sched.taus_s))
    a = -np.expm1(-params.dt_s / tau)
    idx = np.flatnonzero(ok)
    lag = np.column_stack([lfilter([a], [1.0, -(1.0 - a)], w[idx, j],
                                   zi=[(1.0 - a) * w[idx[0], j]])[0] for j in range(2)])
    out[idx] = np.hypot(*(w[idx, :2] - lag).T) > TRANSIENT_M_S
    return out


def held_out_sigma(model: WindModel, logs: Sequence[LogData], points: Points,
                   params: EstimatorParams, block_s: float, shifts: np.ndarray | None = None,
                   folds: int = 5, seed: int = 0
                   ) -> tuple[dict[str, object], dict[str, float]]:
    """σ tables from held-out estimates (module doc): {"scalar", "vector", "hybrid": σ_h
    table, "vertical": σ_v table} and a summary (ticks scored, per-axis RMS). ``shifts``
    (L, 3): the force shift each log's points were given (calibrate's log alignment), which
    the estimator applies to that log as an offset."""
    # More folds than the fit's: each fold model then lacks less of the data (with five
    # folds one may hold out most of one speed's flights, a gap the final model has not).
    tests, _ = cv_tests(model.table, str(model.meta.get("cv", "random")),
                        max(folds, SIGMA_FOLDS), seed)
    n = len(model.table.f_c)
    forms = [f for f in FORMS if f != "hybrid" or model.direction is not None]
    sp_h: dict[str, list[np.ndarray]] = {f: [] for f in forms}
    e_h: dict[str, list[np.ndarray]] = {f: [] for f in forms}
    sp_v, e_v = [], []
    lag_h: dict[str, list[np.ndarray]] = {f: [] for f in forms}
    lag_v: list[np.ndarray] = []
    base = dataclasses.replace(params, offset=None, frame=model.frame)
    for test in tests:
        held = np.zeros(n, bool)
        held[test] = True
        fm = fold_model(model, np.flatnonzero(~held))
        fm = dataclasses.replace(fm, meta={**fm.meta, "sigma_lag": True})
        for k, d in enumerate(logs):
            mine = points.log_index == k
            ticks = _held_out_ticks(d, _subset(points, mine), held[mine], block_s, params)
            if not ticks.any():
                continue
            for form in forms:
                est = WindEstimator(dataclasses.replace(base, form=form), fm)
                if shifts is not None:
                    est.set_offset(tuple(-np.asarray(shifts[k], float)), (0.0, 0.0))
                e = est.run_batch(d.samples)
                ok = ticks & e.valid & np.isfinite(d.truth_wind).all(axis=1)
                err = e.wind_n[ok] - d.truth_wind[ok]
                sp_h[form].append(np.hypot(e.air_rel_n[ok, 0], e.air_rel_n[ok, 1]))
                e_h[form].append(err[:, :2])
                lag_h[form].append(e.lag_var[ok, 0])
                if form == forms[0]:
                    sp_v.append(np.linalg.norm(e.air_rel_n[ok], axis=1))
                    e_v.append(err[:, 2])
                    lag_v.append(e.lag_var[ok, 1])
    tables: dict[str, object] = {}
    summary: dict[str, float] = {}
    for form in forms:
        if not e_h[form]:
            return {}, {"ticks": 0}
        sp = np.concatenate(sp_h[form])
        err = np.concatenate(e_h[form])
        lag = np.concatenate(lag_h[form])
        rms = sigma_table(np.r_[sp, sp], np.r_[err[:, 0], err[:, 1]], min_points=200,
                          less=np.r_[lag, lag])
        kappa = gaussian_scale(*coverage_ratios(np.hypot(err[:, 0], err[:, 1]) / np.sqrt(2.0),
                                                rms(sp), lag))
        tables[form] = scaled(rms, kappa)
        summary[f"rms_h_{form}_m_s"] = float(np.sqrt(np.mean(err**2)))
        summary[f"kappa_h_{form}"] = kappa
        summary[f"lag_rms_h_{form}_m_s"] = float(np.sqrt(np.mean(lag)))
    spv, ev, lv = np.concatenate(sp_v), np.concatenate(e_v), np.concatenate(lag_v)
    rms_v = sigma_table(spv, ev, min_points=200, less=lv)
    kappa_v = gaussian_scale(*coverage_ratios(ev, rms_v(spv), lv))
    tables["vertical"] = scaled(rms_v, kappa_v)
    summary["rms_v_m_s"] = float(np.sqrt(np.mean(ev**2)))
    summary["lag_rms_v_m_s"] = float(np.sqrt(np.mean(lv)))
    summary["kappa_v"] = kappa_v
    summary["ticks"] = float(len(ev))
    return tables, summary


def _subset(p: Points, mask: np.ndarray) -> Points:
    return Points(*(getattr(p, f)[mask] for f in Points.__dataclass_fields__))
