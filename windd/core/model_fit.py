"""Fitting the force-to-wind map (:class:`~windd.core.wind_model.WindModel`) to a calibration
table: λ of both TPS forms, whether (and how strongly) the TPS reads the load factor, the
hybrid form's direction model, K and J of the vertical model, and the σ tables — every
choice by cross-validation over one set of folds.

Folds (``cv``): ``random`` K-fold over the points (the paper's, for tables of steady-segment
averages), ``levels`` (leave one speed level out) or ``blocks`` (contiguous blocks of flight
shuffled into K folds, whole blocks only — or, with fewer blocks than folds, K contiguous
runs of points: time-resolved points a fraction of a second apart share their turbulence
and their force drift, and random folds of them would pick the λ that interpolates that
noise).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

import numpy as np

from windd.core.direction import DirectionModel, fit_direction
from windd.core.modes import (
    DEFAULT_FORM,
    DEFAULT_FRAME,
    DEFAULT_HORIZONTAL_INPUT,
    DEFAULT_VERTICAL_AXIS,
    Form,
    Frame,
    HorizontalInput,
    VerticalAxis,
)
from windd.core.tps import (
    DEFAULT_LAMBDAS,
    MAX_CENTRES,
    MIN_CV_GROUPS,
    TpsMap,
    choose_smoothing,
    cv_folds,
    kfold_indices,
    tps_cv_predictions,
)
from windd.core.uncertainty import SigmaTable, calibrated_range, sigma_table
from windd.core.vertical import choose_vertical, fit_vertical, vertical_cv_residuals
from windd.core.wind_model import (
    CV_MODES,
    CalibrationTable,
    WindModel,
    _form,
    _frame,
    drag_crossover_force,
    tps_inputs,
    vertical_axis_of,
)

LOAD_SPREAD_MIN = 0.02
"""Smallest SD of the load factor (beyond what the force magnitude explains) at which the
TPS is offered the load as an input."""
LOAD_BALANCE = (0.5, 1.0, 2.0)
"""Candidate load scalings: the load coordinate's SD as these multiples of the warped
force's SD; the cross-validation picks one, or none."""


def cv_tests(table: CalibrationTable, cv: str, folds: int = 5, seed: int = 0
             ) -> tuple[list[np.ndarray], str]:
    """The test sets of ``cv`` (:data:`~windd.core.wind_model.CV_MODES`) over the table, and
    the mode actually used (``random`` when the labels are missing or too few)."""
    if cv not in CV_MODES:
        raise ValueError(f"cv must be one of {', '.join(CV_MODES)}, got {cv!r}")
    n = len(table.f_c)
    labels = {"levels": table.group, "blocks": table.block}.get(cv)
    if cv == "levels" and labels is None:
        raise ValueError("cv='levels' needs the calibration table's speed-level group labels")
    n_labels = 0 if labels is None else len(np.unique(labels))
    if cv == "blocks" and labels is not None and n_labels < folds:
        # Fewer blocks than folds (one short flight): contiguous folds in point order,
        # which is time order within each log.
        return [np.asarray(a) for a in np.array_split(np.arange(n), folds) if len(a)], cv
    if labels is None or n_labels < MIN_CV_GROUPS:
        return kfold_indices(n, folds, seed), "random"
    return cv_folds(n, folds, seed, np.asarray(labels), grouped_kfold=cv == "blocks"), cv


def _load_scales(table: CalibrationTable, w: np.ndarray, load: str | float) -> list[float]:
    """The load scalings to try (0 = the TPS ignores the load)."""
    if load == "off" or table.load is None:
        return [0.0]
    if not isinstance(load, str):
        return [float(load)]
    n = table.loads()
    fh = np.hypot(w[:, 0], w[:, 1])
    design = np.c_[np.ones(len(fh)), fh, fh * fh]
    resid = n - design @ np.linalg.lstsq(design, n, rcond=None)[0]
    if float(resid.std()) < LOAD_SPREAD_MIN:
        return [0.0]
    f_sd = float(np.sqrt(w.var(axis=0).sum()))
    return [0.0] + [b * f_sd / float(n.std()) for b in LOAD_BALANCE]


def _weights(table: CalibrationTable) -> np.ndarray | None:
    if table.weight is None:
        return None
    w = np.asarray(table.weight, float)
    return w / w.mean()


def _rms(err: np.ndarray, w: np.ndarray | None) -> float:
    """(Weighted) RMS of the finite entries of ``err`` (N,)."""
    ok = np.isfinite(err)
    if not ok.any():
        return math.nan
    ww = np.ones(len(err)) if w is None else w
    return math.sqrt(float((ww[ok] * err[ok] ** 2).sum() / ww[ok].sum()))


def fit_wind_model(
    table: CalibrationTable,
    vehicle: str,
    form: Form | Literal["auto"] = DEFAULT_FORM,
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS,
    folds: int = 5,
    seed: int = 0,
    force_bias_sd_n: tuple[float, float, float] = (0.0, 0.0, 0.0),
    warp: str | float = "auto",
    horizontal_input: HorizontalInput = DEFAULT_HORIZONTAL_INPUT,
    cv: str = "random",
    frame: Frame = DEFAULT_FRAME,
    vertical_axis: VerticalAxis = DEFAULT_VERTICAL_AXIS,
    load: str | float = "auto",
    max_centres: int | None = MAX_CENTRES,
    sigma_bias: str = "table",
    auto_vector: Form = "hybrid",
) -> WindModel:
    """Fit both horizontal forms and the vertical model with cross-validated λ, K and J.

    ``form`` ("vector", "scalar", "hybrid" or "auto": scalar where its CV error is lower,
    else ``auto_vector``, the hybrid unless the caller knows the calibration flight carries
    no heading error and no force offset drift) is the one the estimator uses. σ tables come
    from each form's held-out residuals, the table's noise SDs, and the flight-to-flight
    repeatability of the observer's force offset ``force_bias_sd_n`` (N per axis:
    accelerometer offset, thrust-curve drift) carried through the map's local slope — a
    calibration flight learns its own offset, the next flight has another. ``warp``: the TPS
    input warp f0 (N), "auto" (from the data's drag curve,
    :func:`~windd.core.wind_model.drag_crossover_force`) or "off" (the paper's raw (m, n)).
    ``horizontal_input``, ``frame`` and ``vertical_axis`` record how the table's forces
    were measured
    (estimator parameters of the same names). ``cv``: the folds (:func:`cv_tests`); the
    held-out residuals behind σ come from the same folds. ``load``: "auto" (the TPS reads
    the load factor when the table spans it and the CV prefers it), "off", or a scaling (N
    per unit load). ``max_centres``: cap on each TPS's centres (weighted cell means above
    it, :func:`~windd.core.tps.reduce_points`). ``sigma_bias``: "table" puts the offset's σ
    (``force_bias_sd_n`` through the slope at the training points) into the σ tables; "live"
    leaves it out — the estimator adds it at the map's slope where it runs, from its offset
    filter's covariance (learnt or the prior).
    """
    if sigma_bias not in ("table", "live"):
        raise ValueError(f"sigma_bias must be table or live, got {sigma_bias!r}")
    tests, cv_used = cv_tests(table, cv, folds, seed)
    f, ar = np.asarray(table.f_c, float), np.asarray(table.ar_c, float)
    wts = _weights(table)
    if warp == "auto":
        f0 = drag_crossover_force(f, ar)
    elif warp == "off":
        f0 = 0.0
    else:
        f0 = float(warp)
    loads = table.loads()
    load_range = (float(loads.min()), float(loads.max()))
    speed = np.hypot(ar[:, 0], ar[:, 1])
    base = tps_inputs(f[:, :2], None, f0, 0.0, load_range)

    def choose(values: np.ndarray, x: np.ndarray) -> tuple[float, dict[float, float]]:
        return choose_smoothing(x, values, lambdas, tests=tests, weights=wts,
                                max_centres=max_centres)

    load_scores: dict[float, float] = {}
    best: tuple[float, float, dict, np.ndarray] | None = None
    for scale in _load_scales(table, base, load):
        x = tps_inputs(f[:, :2], loads, f0, scale, load_range)
        lam, scores = choose(ar[:, :2], x)
        load_scores[scale] = scores[lam]
        if best is None or scores[lam] < load_scores[best[0]] - 1e-12:
            best = (scale, lam, scores, x)
    assert best is not None
    load_scale, lam_v, scores_v, x = best
    lam_s, scores_s = choose(speed, x)

    # Held-out horizontal vector errors of each form → σ_h per axis, binned by airspeed.
    cv_speed = np.maximum(tps_cv_predictions(x, speed, lam_s, tests=tests, weights=wts,
                                             max_centres=max_centres)[:, 0], 0.0)
    th = np.arctan2(f[:, 1], f[:, 0])
    err_s = np.hypot(cv_speed * np.cos(th) - ar[:, 0], cv_speed * np.sin(th) - ar[:, 1])
    cv_vec = tps_cv_predictions(x, ar[:, :2], lam_v, tests=tests, weights=wts,
                                max_centres=max_centres)
    err_v = np.linalg.norm(cv_vec - ar[:, :2], axis=1)
    vector = TpsMap(x, ar[:, :2], lam_v, wts, max_centres)
    direction, dir_info = fit_direction_model(table, vector, x, folds, seed,
                                              tests if cv_used == "blocks" else None)
    cv_sp = np.hypot(cv_vec[:, 0], cv_vec[:, 1])
    th_h = dir_info["cv_direction"]
    err_h = np.hypot(cv_sp * np.cos(th_h) - ar[:, 0], cv_sp * np.sin(th_h) - ar[:, 1])
    rms_s, rms_v, rms_h = (_rms(e, wts) for e in (err_s, err_v, err_h))
    if form == "auto":
        # Between the scalar and the vector family, the lower CV error. Within the family
        # the hybrid (``auto_vector``): its CV error cannot be weighed against the vector's
        # on the same flights, whose held-out blocks share the calibration flight's heading
        # error and offset drift; the vector TPS fits those (the flow angle's k = 0, 1
        # harmonics) and its σ with them, and on another flight both are wrong
        # (docs/calibrate.md: the vector form's ±1σ covers 0.46–0.54 outdoors, the
        # hybrid's 0.64–0.67).
        form = _form(auto_vector) if rms_v <= rms_s else "scalar"
    form = _form(form)

    fh = np.hypot(f[:, 0], f[:, 1])
    (k, j), scores_z = choose_vertical(f[:, 2], fh, ar[:, 2], tests=tests, weights=wts)
    vertical = fit_vertical(f[:, 2], fh, ar[:, 2], k, j, wts)
    err_z = vertical_cv_residuals(f[:, 2], fh, ar[:, 2], k, j, tests, wts)

    noise_h = None if table.noise_h is None else np.asarray(table.noise_h, float)
    noise_v = None if table.noise_v is None else np.asarray(table.noise_v, float)
    scalar = TpsMap(x, speed, lam_s, wts, max_centres)
    meta = {
        "cv_rms_h_scalar": rms_s / math.sqrt(2),
        "cv_rms_h_vector": rms_v / math.sqrt(2),
        "cv_rms_h_hybrid": rms_h / math.sqrt(2),
        "cv_direction_scores": dir_info["cv_scores"],
        "cv_rms_v": _rms(err_z, wts),
        "vertical_degree": k,
        "vertical_h_degree": j,
        "cv_lambda_scores_scalar": [[lam, s] for lam, s in scores_s.items()],
        "cv_lambda_scores_vector": [[lam, s] for lam, s in scores_v.items()],
        "cv_vertical_scores": [[kk, jj, s] for (kk, jj), s in scores_z.items()],
        "cv_load_scores": [[sc, s] for sc, s in load_scores.items()],
        "n_points": len(f),
        "n_centres": len(vector.centers),
        "max_centres": max_centres,
        "cv_folds": len(tests),
        "force_bias_sd_n": [float(x) for x in force_bias_sd_n],
        "horizontal_input": horizontal_input,
        "cv": cv_used,
        "sigma_bias": sigma_bias,
    }
    flat = SigmaTable((0.0,), (0.0,))
    model = WindModel(
        vehicle=vehicle, form=form, scalar=scalar, vector=vector, vertical=vertical,
        sigma_h_scalar=flat, sigma_h_vector=flat, sigma_v=flat, range=calibrated_range(f),
        table=dataclasses.replace(table, f_c=f, ar_c=ar), meta=meta, warp_f0=f0,
        direction=direction, frame=_frame(frame),
        vertical_axis=vertical_axis_of({"frame": frame, "vertical_axis": vertical_axis}),
        load_scale=load_scale,
        load_range=load_range,
    )
    # The hybrid form's zero-airspeed force is the map's own zero, not the drag law's
    # intercept: the two estimates of a calibration's zero differ by its flight's force drift
    # (≈ 0.1 N), and an offset correction (trim, in-flight filter) moves both at once.
    from windd.core.trim import zero_airspeed_force

    if model.direction is not None:
        z = zero_airspeed_force(model)
        model = dataclasses.replace(model, direction=dataclasses.replace(
            model.direction, offset=(float(z[0]), float(z[1]))))
    sd = force_bias_sd_n if sigma_bias == "table" else (0.0, 0.0, force_bias_sd_n[2])
    bias_s, bias_v, bias_h, bias_z = _bias_sigmas(model, f, loads, sd)
    err_z = np.where(np.isfinite(err_z), err_z, np.nanmedian(np.abs(err_z)))
    return dataclasses.replace(
        model,
        sigma_h_scalar=sigma_table(speed, _finite(err_s) / math.sqrt(2), _rss(noise_h, bias_s)),
        sigma_h_vector=sigma_table(speed, _finite(err_v) / math.sqrt(2), _rss(noise_h, bias_v)),
        sigma_h_hybrid=sigma_table(speed, _finite(err_h) / math.sqrt(2), _rss(noise_h, bias_h)),
        sigma_v=sigma_table(np.abs(ar[:, 2]), err_z, _rss(noise_v, bias_z)),
    )


def _finite(err: np.ndarray) -> np.ndarray:
    """Residuals with those no fold could predict replaced by the median of the others."""
    ok = np.isfinite(err)
    return err if ok.all() else np.where(ok, err, np.median(err[ok]) if ok.any() else 0.0)


def _rss(a: np.ndarray | None, b: np.ndarray) -> np.ndarray:
    return b if a is None else np.sqrt(np.asarray(a) ** 2 + b**2)


_DF = 0.05  # N, finite-difference step for the maps' local slopes


def map_jacobian(model: WindModel, f: np.ndarray, load: np.ndarray | None = None,
                 form: str | None = None) -> np.ndarray:
    """∂A_r,xy / ∂f_xy (M, 2, 2) (m/s per N) of the horizontal map at forces (M, 3), by
    central differences of :data:`_DF` N."""
    out = np.empty((len(f), 2, 2))
    for j in range(2):
        d = np.zeros(3)
        d[j] = _DF
        out[:, :, j] = (model.predict(f + d, form, load)
                        - model.predict(f - d, form, load))[:, :2] / (2 * _DF)
    return out


def _bias_sigmas(model: WindModel, f: np.ndarray, load: np.ndarray,
                 sd: tuple[float, float, float]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-axis σ (m/s) at each training force of a force offset with SD ``sd`` (N):
    σ² = ½ Σ_j (∂A/∂f_j)² sd_j² horizontally (per axis), (∂V_v/∂f_z)² sd_z² vertically."""
    out = []
    for form in ("scalar", "vector", "hybrid"):
        jac = map_jacobian(model, f, load, form)
        var = (jac[:, :, 0] ** 2).sum(axis=1) * sd[0] ** 2 + \
            (jac[:, :, 1] ** 2).sum(axis=1) * sd[1] ** 2
        out.append(np.sqrt(var / 2.0))
    d = np.array([0.0, 0.0, _DF])
    dz = (model.predict(f + d, None, load)[:, 2] - model.predict(f - d, None, load)[:, 2]) \
        / (2 * _DF)
    return out[0], out[1], out[2], np.abs(dz) * sd[2]


def fit_direction_model(table: CalibrationTable, vector: TpsMap, x: np.ndarray,
                        folds: int = 5, seed: int = 0, tests: list[np.ndarray] | None = None
                        ) -> tuple[DirectionModel, dict]:
    """The hybrid form's direction model, fitted at the speeds the vector TPS gives at the
    training inputs ``x`` (those the estimator will feed it); folds ``tests``, else the
    table's speed levels (:func:`~windd.core.direction.fit_direction`)."""
    a = vector(x)
    return fit_direction(table.f_c[:, :2], table.ar_c[:, :2], np.hypot(a[:, 0], a[:, 1]),
                         folds, seed, table.group, tests=tests)
