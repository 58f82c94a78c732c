"""``windd calibrate`` as a function: logs with known wind → a fitted, saved-ready model.

1. Each log: :func:`windd.calib.dataset.prepare_log` (observer forces, targets, segments).
2. Average the segments into points (the paper reduced its sweep to 289 such points).
3. Fit with :func:`windd.core.wind_model.fit_wind_model` (scalar and vector TPS, vertical
   polynomial, λ, K and J cross-validated; ``form="auto"`` picks the lower CV error).
4. Noise pass: run the estimator *with* that model over the same logs and take, per
   segment, the SD of the estimate's error against the truth per axis (past the dynamic
   filter's own settling) → ``CalibrationTable.noise_h`` / ``noise_v``; refit, so σ covers
   both the map's residuals and the streaming estimate's short-term noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from windd.calib.coverage import Coverage, coverage_of
from windd.calib.dataset import LogData, Points, average_points, prepare_log, target_in_c
from windd.calib.log_offsets import LogOffsets, align_by_map, align_log_offsets
from windd.calib.segments import SegmentParams
from windd.calib.unknown_wind import (
    SteadyWindFit,
    fit_steady_wind,
    merge_unidentified,
    parse_unknown_steady,
    turbulence_warning,
)
from windd.config import VehicleConfig
from windd.core.tps import DEFAULT_LAMBDAS, TpsMap, choose_smoothing
from windd.core.wind_model import (
    CalibrationTable,
    WindModel,
    drag_crossover_force,
    fit_wind_model,
    warp_force,
)
from windd.evaluation.errors import NoSteadySegmentsError
from windd.evaluation.run import estimate
from windd.evaluation.truth import Truth

MIN_POINTS = 10
"""Fewest steady points a fit accepts (the model needs at least 10)."""


@dataclass(frozen=True)
class CalibrationOptions:
    """Choices of one calibration run."""

    segments: SegmentParams = field(default_factory=SegmentParams)
    form: str = "auto"
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS
    folds: int = 5
    seed: int = 0
    noise_pass: bool = True
    filter_settle_time_constants: float = 3.0
    """Noise pass: skip this many dynamic-filter time constants τ(speed) into a segment."""
    cv: str = "random"
    """How the horizontal TPS's λ is cross-validated: "random" folds or "levels" (leave one
    speed level out; see :func:`windd.core.wind_model.fit_wind_model`)."""
    align_logs: bool = True
    """Move each log's zero-airspeed force to the logs' common zero before fitting
    (:mod:`windd.calib.log_offsets`)."""


@dataclass(frozen=True)
class CalibrationResult:
    """The model, its points, per-log data and the coverage analysis."""

    model: WindModel
    points: Points
    logs: list[LogData]
    coverage: Coverage
    noise_h: np.ndarray | None = None
    noise_v: np.ndarray | None = None
    wind_fit: SteadyWindFit | None = None
    """Unknown-steady logs: the winds found (see :mod:`windd.calib.unknown_wind`)."""
    wind_windows: list[dict] = field(default_factory=list)
    """Per window: log, span (s), wind (NED m/s), its standard error."""
    log_offsets: LogOffsets | None = None
    """The force shift given to each log (None when alignment was off); ``points.f_c`` is
    after it."""


def segment_noise(logs: Sequence[LogData], vehicle: VehicleConfig, model: WindModel,
                  settle_tau: float = 3.0) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (in :func:`average_points` order): SD (m/s) of the streaming estimate's
    error per horizontal axis (RMS of N and E) and vertically, from the estimator run with
    ``model``. Segments without enough valid ticks get the median of the others."""
    params = vehicle.estimator_params()
    rate = vehicle.filter.rate_hz
    nh, nv = [], []
    for d in logs:
        est = estimate(d.samples, params, model)
        err = est.wind_n - d.truth_wind
        for s in d.segments:
            sp = float(np.hypot(*d.target_c[s.start : s.stop, :2].mean(axis=0)))
            tau = float(np.interp(sp, params.schedule.speeds_m_s, params.schedule.taus_s))
            skip = round(settle_tau * tau * rate)
            a = s.start + skip if s.stop - (s.start + skip) >= rate else (s.start + s.stop) // 2
            e = err[a : s.stop]
            e = e[est.valid[a : s.stop]]
            if len(e) < 5:
                nh.append(math.nan)
                nv.append(math.nan)
                continue
            sd = e.std(axis=0)
            nh.append(math.sqrt((sd[0] ** 2 + sd[1] ** 2) / 2))
            nv.append(float(sd[2]))
    h, v = np.asarray(nh), np.asarray(nv)
    for x in (h, v):
        bad = ~np.isfinite(x)
        x[bad] = np.nanmedian(x) if (~bad).any() else 0.0
    return h, v


def _horizontal_map_fit(o: CalibrationOptions):
    """The horizontal vector TPS as :func:`align_by_map` refits it: the model's input warp,
    λ cross-validated on the first call and kept (the offsets move the points by ≪ the
    map's scale)."""
    lam: list[float] = []

    def fit(f: np.ndarray, ar: np.ndarray):
        f0 = drag_crossover_force(f, ar)
        mn = warp_force(f[:, :2], f0)
        if not lam:
            lam.append(choose_smoothing(mn, ar[:, :2], o.lambdas, o.folds, o.seed)[0])
        tps = TpsMap(mn, ar[:, :2], lam[0])
        return lambda q: tps(warp_force(np.asarray(q)[:, :2], f0))

    return fit


def calibrate(vehicle: VehicleConfig, sources: Sequence[tuple[str | Path, str | Path | Truth]],
              options: CalibrationOptions | None = None) -> CalibrationResult:
    """Calibrate ``vehicle`` from ``(log, truth)`` pairs (truth: CSV path, "still" or a
    :class:`Truth`). Raises :class:`NoSteadySegmentsError` when fewer than
    :data:`MIN_POINTS` steady segments are found (the message gives the count per log)."""
    o = options or CalibrationOptions()
    logs, unknown = [], {}
    for k, (log, truth) in enumerate(sources):
        mode = parse_unknown_steady(truth) if isinstance(truth, str | Path) else False
        if mode is not False:
            unknown[k] = mode
            truth = Truth(str(truth).strip().lower())  # segments from −v: the wind is steady
        logs.append(prepare_log(log, truth, vehicle, o.segments))
    wind_fit, windows = None, []
    if unknown:
        logs, wind_fit, windows = _solve_unknown_wind(logs, unknown)
    points = average_points(logs)
    if len(points) < MIN_POINTS:
        per = ", ".join(f"{Path(d.log_path).name}: {len(d.segments)}" for d in logs)
        s = o.segments
        raise NoSteadySegmentsError(
            f"found {len(points)} steady segment(s) ({per}); need at least {MIN_POINTS}. "
            f"A segment needs the true airflow steady to {s.target_sd_max_m_s} m/s SD and "
            f"the yaw to {s.yaw_sd_max_deg}° SD over {s.window_s} s windows, then "
            f"{s.min_duration_s} s after settling; fly longer holds or loosen the thresholds"
        )
    offsets = None
    if o.align_logs:
        f_aligned, offsets = align_log_offsets(points.f_c, points.ar_c, points.log_index,
                                               [k not in unknown for k in range(len(logs))])
        if unknown and len(logs) >= 2:
            f_aligned, by_map = align_by_map(f_aligned, points.ar_c, points.log_index,
                                             [k in unknown for k in range(len(logs))],
                                             _horizontal_map_fit(o))
            moved = np.abs(by_map).max(axis=1) > 0
            offsets = LogOffsets(offsets.shift_n + by_map, offsets.zero_points,
                                 offsets.shifted | moved, moved)
        points = replace(points, f_c=f_aligned)
    group = points.speed_level
    table = CalibrationTable(points.f_c, points.ar_c, group=group)
    model = fit_wind_model(table, vehicle.name, o.form, o.lambdas, o.folds, o.seed,
                           force_bias_sd_n=vehicle.force_bias_sd_n,
                           horizontal_input=vehicle.observer.horizontal_input, cv=o.cv)
    noise_h = noise_v = None
    if o.noise_pass:
        noise_h, noise_v = segment_noise(logs, vehicle, model, o.filter_settle_time_constants)
        table = CalibrationTable(points.f_c, points.ar_c, noise_h, noise_v, group)
        model = fit_wind_model(table, vehicle.name, o.form, o.lambdas, o.folds, o.seed,
                               force_bias_sd_n=vehicle.force_bias_sd_n,
                               horizontal_input=vehicle.observer.horizontal_input, cv=o.cv)
    if wind_fit is not None:
        msg = turbulence_warning(float(model.meta["cv_rms_h_vector"]),
                                 np.hypot(points.ar_c[:, 0], points.ar_c[:, 1]))
        if msg:
            wind_fit.warnings.append(msg)
    meta = dict(model.meta)
    meta["calibration_logs"] = [
        {"log": d.log_path, "truth": d.truth.source, "segments": len(d.segments)} for d in logs]
    meta["segment_params"] = {k: getattr(o.segments, k) for k in o.segments.__dataclass_fields__}
    if windows:
        meta["unknown_wind_windows"] = windows
    if offsets is not None and offsets.shifted.any():
        meta["log_force_offsets_n"] = [
            {"log": d.log_path, "shift_n": [float(x) for x in offsets.shift_n[k]],
             "zero_points": int(offsets.zero_points[k]), "shifted": bool(offsets.shifted[k]),
             "from": "map" if offsets.by_map[k] else "zero"}
            for k, d in enumerate(logs)]
    if wind_fit is not None and wind_fit.warnings:
        meta["unknown_wind_warnings"] = list(wind_fit.warnings)
    model = WindModel(**{**{f: getattr(model, f) for f in model.__dataclass_fields__},
                         "meta": meta})
    return CalibrationResult(model, points, logs, coverage_of(points.ar_c), noise_h, noise_v,
                             wind_fit, windows, offsets)


def _solve_unknown_wind(logs: list[LogData], unknown: dict[int, float | None]
                        ) -> tuple[list[LogData], SteadyWindFit, list[dict]]:
    """Estimate the wind of the unknown-steady logs (windows per log) and give those logs
    that wind as their truth (targets W − v)."""
    f, vel, yaw, win, names, spans = [], [], [], [], [], []
    local: dict[int, dict[int, int]] = {}
    for j, w_s in unknown.items():
        d = logs[j]
        t = d.t_s
        if not d.segments:
            continue
        t_ref = t[d.segments[0].start]
        local[j] = {}
        for s in d.segments:
            mid = 0.5 * (t[s.start] + t[s.stop - 1])
            kl = 0 if w_s is None else int((mid - t_ref) // w_s)
            if kl not in local[j]:
                local[j][kl] = len(names)
                a = t_ref if w_s is None else t_ref + kl * w_s
                b = t[-1] if w_s is None else a + w_s
                names.append(f"{Path(d.log_path).name} {a:.0f}–{b:.0f} s")
                spans.append((j, a, b))
            f.append(d.estimates.force_c[s.start : s.stop].mean(axis=0))
            vel.append(np.asarray(d.samples.vel_n, float)[s.start : s.stop].mean(axis=0))
            y = d.yaw[s.start : s.stop]
            yaw.append(math.atan2(np.sin(y).mean(), np.cos(y).mean()))
            win.append(local[j][kl])
    if len(f) < MIN_POINTS:
        raise NoSteadySegmentsError(f"unknown-steady logs: {len(f)} steady segment(s); need at "
                                    f"least {MIN_POINTS} legs and hovers to estimate the wind")
    vel_a, yaw_a = np.asarray(vel), np.asarray(yaw)
    group = np.array([j for j, _, _ in spans])
    win_a, merges = merge_unidentified(vel_a, yaw_a, np.asarray(win), group)
    kept = sorted({int(k) for k in np.unique(np.asarray(win))} - {m for m, _ in merges})
    new_of_old = {old: int(win_a[np.asarray(win) == old][0]) for old in kept}
    for old, into in merges:
        while into not in new_of_old:
            into = dict(merges)[into]
        new_of_old[old] = new_of_old[into]
    notes = [f"{names[a]}: too few legs to identify its own wind; merged into {names[b]}"
             for a, b in merges]
    spans = [(j, min(spans[o][1] for o in olds), max(spans[o][2] for o in olds))
             for k in range(int(win_a.max()) + 1)
             for olds in [[o for o, n in new_of_old.items() if n == k]]
             for j in [spans[olds[0]][0]]]
    names = [f"{Path(logs[j].log_path).name} {a:.0f}–{b:.0f} s" for j, a, b in spans]
    fit = fit_steady_wind(np.asarray(f), vel_a, yaw_a, win_a, names)
    fit.warnings[:0] = notes
    local = {j: {kl: new_of_old[o] for kl, o in m.items()} for j, m in local.items()}
    out = list(logs)
    for j, w_s in unknown.items():
        if j not in local:
            continue
        d = logs[j]
        t = d.t_s
        keys = np.array(sorted(local[j]))
        idx = np.array([local[j][k] for k in keys])
        t_ref = t[d.segments[0].start]
        kl = np.zeros(len(t), int) if w_s is None else np.floor((t - t_ref) / w_s).astype(int)
        near = idx[np.abs(kl[:, None] - keys[None, :]).argmin(axis=1)]
        wind = fit.wind_n[near]
        out[j] = replace(d, truth_wind=wind, target_c=target_in_c(wind, d.samples.vel_n, d.yaw))
    windows = [{"log": logs[j].log_path, "t0_s": a, "t1_s": b,
                "wind_n": [float(x) for x in fit.wind_n[k]], "se_m_s": float(fit.wind_se[k])}
               for k, (j, a, b) in enumerate(spans)]
    return out, fit, windows
