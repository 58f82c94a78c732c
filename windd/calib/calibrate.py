"""``windd calibrate`` as a function: logs with known wind → a fitted, saved-ready model.

1. Each log: :func:`windd.calib.dataset.prepare_log` (observer forces, load factors,
   lag-matched targets in the map frame, steady segments).
2. Points per log (:mod:`windd.calib.points`): steady-segment averages where holds make up
   most of the log (the paper reduced its sweep to 289 such points), otherwise every usable
   tick, decimated; each point weighs the seconds it stands for.
3. Fit with :func:`windd.core.model_fit.fit_wind_model` (scalar and vector TPS, load input,
   vertical polynomial; λ, the load scaling, K and J cross-validated over contiguous blocks
   of flight; ``form="auto"``: the scalar form where its CV error is lower, else the
   hybrid).
4. σ pass (:mod:`windd.calib.held_out_sigma`): for every cross-validation fold the maps
   refitted without it and the estimator run over the ticks it held out; the RMS of those
   estimates' errors against the truth, by airspeed, is σ (the estimator adds the
   flight-to-flight force offset's share at run time).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from windd.baselines import fit_baselines_on_logs
from windd.calib.coverage import Coverage, coverage_of
from windd.calib.dataset import LogData, Points, prepare_log, with_wind
from windd.calib.held_out_sigma import held_out_sigma
from windd.calib.log_offsets import LogOffsets, align_by_map, align_log_offsets
from windd.calib.points import (
    LogPoints,
    PointParams,
    choose_mode,
    concat,
    force_flown,
    log_points,
)
from windd.calib.segments import SegmentParams
from windd.calib.unknown_wind import (
    SteadyWindFit,
    fit_steady_wind,
    merge_unidentified,
    parse_unknown_steady,
    turbulence_warning,
)
from windd.config import VehicleConfig
from windd.core.model_fit import fit_wind_model
from windd.core.modes import check_vertical_axis
from windd.core.tps import DEFAULT_LAMBDAS, MAX_CENTRES, TpsMap, choose_smoothing
from windd.core.wind_model import (
    CalibrationTable,
    WindModel,
    drag_crossover_force,
    warp_force,
)
from windd.pipeline.errors import NoSteadySegmentsError
from windd.pipeline.truth import Truth

MIN_POINTS = 10
"""Fewest points a fit accepts (the model needs at least 10)."""


@dataclass(frozen=True)
class CalibrationOptions:
    """Choices of one calibration run."""

    segments: SegmentParams = field(default_factory=SegmentParams)
    points: PointParams = field(default_factory=PointParams)
    form: str = "auto"
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS
    folds: int = 5
    seed: int = 0
    noise_pass: bool = True
    """The σ pass (held-out estimates); off: σ from the maps' held-out residuals."""
    cv: str = "blocks"
    """Folds of every cross-validated choice: "blocks" (contiguous stretches of flight,
    ``points.block_s``), "random" or "levels" (leave one speed level out); see
    :func:`windd.core.model_fit.cv_tests`."""
    frame: str = "body"
    """Map frame: "body" (the body's x-y plane) or "heading" (the paper's C)."""
    vertical_axis: str | None = None
    """The vertical model's axis: "ned" (the NED vertical force and airflow, the paper's) or
    "body" (along the body's z axis, the rotor's; body frame only); None: body in the body
    frame, ned in the heading frame (:func:`vertical_axis_for`)."""
    load: str | float = "auto"
    """Whether the TPS reads the load factor: "auto" (when the logs span it and the CV
    prefers it), "off", or a scaling (N per unit load)."""
    max_centres: int = MAX_CENTRES
    """Cap on each TPS's centres (weighted cell means above it)."""
    baselines: bool = True
    """Also fit the baselines on the same logs and store them (replay ``--variant``)."""
    align_logs: bool = True
    """Move each log's zero-airspeed force to the logs' common zero before fitting
    (:mod:`windd.calib.log_offsets`)."""


def vertical_axis_for(frame: str, asked: str | None) -> str:
    """The vertical axis a calibration in ``frame`` fits: ``asked``, or by default the
    body's z axis in the body frame (a rotor's thrust answers the airflow along its axis;
    in the heading frame only the NED vertical is known). ValueError for ``body`` in the
    heading frame."""
    if asked is None:
        return "body" if frame == "body" else "ned"
    check_vertical_axis(frame, asked)
    return asked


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
    log_points: list[LogPoints] = field(default_factory=list)
    """Per log: the mode, the points it gave and what was dropped."""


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


MOCAP_HEADING_DEG = 0.1
"""A heading that repeats to better than this (deg) is a motion-capture one (a compass
repeats to about 1°, a dual-antenna GNSS to 0.1–0.2°)."""


def auto_vector_form(vehicle: VehicleConfig) -> str:
    """The form ``--form auto`` gives where the vector family beats the scalar: the hybrid,
    unless the vehicle file says its calibration flights carry neither a heading error nor
    an accelerometer offset — a motion-capture lab's (heading to better than
    :data:`MOCAP_HEADING_DEG`, ``accel_repeat_m_s2: 0``: acceleration from the markers).
    There the flow angle's first harmonics the hybrid leaves out are the airframe's own,
    and the vector TPS keeps them (figure-eight protocol, docs/calibrate.md)."""
    u = vehicle.uncertainty
    mocap = u.heading_repeat_deg < MOCAP_HEADING_DEG and u.accel_repeat_m_s2 == 0.0
    return "vector" if mocap else "hybrid"


def calibrate(vehicle: VehicleConfig, sources: Sequence[tuple[str | Path, str | Path | Truth]],
              options: CalibrationOptions | None = None,
              progress: Callable[[str], None] | None = None) -> CalibrationResult:
    """Calibrate ``vehicle`` from ``(log, truth)`` pairs (truth: CSV path, "still" or a
    :class:`Truth`). Raises :class:`NoSteadySegmentsError` when fewer than
    :data:`MIN_POINTS` points are found (the message says what each log gave and why).
    ``progress`` receives a line per step (reading a log, fitting)."""
    o = options or CalibrationOptions()
    say = progress or (lambda _msg: None)
    axis = vertical_axis_for(o.frame, o.vertical_axis)
    logs, unknown = [], {}
    for k, (log, truth) in enumerate(sources):
        mode = parse_unknown_steady(truth) if isinstance(truth, str | Path) else False
        if mode is not False:
            unknown[k] = mode
            truth = Truth(str(truth).strip().lower())  # segments from −v: the wind is steady
        say(f"reading log {k + 1}/{len(sources)}: {log}")
        logs.append(prepare_log(log, truth, vehicle, o.segments, o.frame, axis))
    wind_fit, windows = None, []
    if unknown:
        logs, wind_fit, windows = _solve_unknown_wind(logs, unknown)
    rate = vehicle.filter.rate_hz
    modes = [choose_mode(d, o.points, k in unknown) for k, d in enumerate(logs)]
    parts = [log_points(d, k, m, o.points, rate) for k, (d, m) in enumerate(zip(logs, modes,
                                                                             strict=True))]
    summaries = [s for _, s in parts]
    points = concat([p for p, _ in parts])
    if len(points) < MIN_POINTS:
        per = "; ".join(f"{d.log_path}: {s.describe()}" for d, s in zip(logs, summaries,
                                                                        strict=True))
        seg = o.segments
        raise NoSteadySegmentsError(
            f"found {len(points)} calibration point(s) ({per}); need at least {MIN_POINTS}. "
            f"A time-resolved log needs usable ticks with a truth past the "
            f"{vehicle.filter.warmup_s:g} s warm-up; a steady segment needs the true airflow "
            f"steady to {seg.target_sd_max_m_s} m/s SD and the yaw to {seg.yaw_sd_max_deg}° "
            f"SD over {seg.window_s} s windows, then {seg.min_duration_s} s after settling")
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

    def fit(noise_h: np.ndarray | None = None, noise_v: np.ndarray | None = None
            ) -> WindModel:
        table = CalibrationTable(points.f_c, points.ar_c, noise_h, noise_v,
                                 points.speed_level, points.load, points.weight, points.block)
        say(f"fitting {len(points)} points (λ, load and vertical degrees by {o.cv} CV)")
        return fit_wind_model(table, vehicle.name, o.form, o.lambdas, o.folds, o.seed,
                              force_bias_sd_n=vehicle.horizontal_bias_sd_n(o.frame),
                              horizontal_input=vehicle.observer.horizontal_input, cv=o.cv,
                              frame=o.frame, vertical_axis=axis, load=o.load,
                              max_centres=o.max_centres,
                              sigma_bias="live", auto_vector=auto_vector_form(vehicle))

    model = fit()
    flown = [s.load_flown for s in summaries if s.load_flown is not None]
    if flown:
        model = replace(model, load_flown=(min(a for a, _ in flown), max(b for _, b in flown)))
    rng = model.range
    for k, (d, s) in enumerate(zip(logs, summaries, strict=True)):
        if s.mode == "time" and d.usable.any():
            rng = rng.widened(force_flown(d, None if offsets is None else offsets.shift_n[k]))
    model = replace(model, range=rng)
    noise_h = noise_v = None
    if o.noise_pass:
        say("σ pass: the estimator with each fold's maps over the ticks that fold held out")
        tables, summary = held_out_sigma(
            model, logs, points, replace(vehicle.estimator_params(), frame=o.frame),
            o.points.block_s, None if offsets is None else offsets.shift_n, o.folds, o.seed)
        if tables:
            model = replace(model, sigma_h_vector=tables["vector"],
                            sigma_h_scalar=tables["scalar"],
                            sigma_h_hybrid=tables.get("hybrid", model.sigma_h_hybrid),
                            sigma_v=tables["vertical"],
                            meta={**model.meta, "sigma_source": "held-out estimates",
                                  "sigma_v_by": "airspeed", "sigma_lag": True,
                                  "held_out": summary})
    if wind_fit is not None:
        msg = turbulence_warning(float(model.meta["cv_rms_h_vector"]),
                                 np.hypot(points.ar_c[:, 0], points.ar_c[:, 1]))
        if msg:
            wind_fit.warnings.append(msg)
    meta = dict(model.meta)
    meta["calibration_logs"] = [
        {"log": d.log_path, "truth": d.truth.source, "segments": len(d.segments),
         "mode": s.mode, "points": s.points, "used_s": s.used_s,
         "steady_share": s.steady_share, "dropped_s": s.dropped_s}
        for d, s in zip(logs, summaries, strict=True)]
    meta["segment_params"] = {k: getattr(o.segments, k) for k in o.segments.__dataclass_fields__}
    if o.baselines:
        say("fitting the baselines (tilt, polynomial, drag) on the same logs")
        maps = fit_baselines_on_logs(vehicle.estimator_params(), [
            (d.samples, d.truth_wind - np.asarray(d.samples.vel_n, float)) for d in logs])
        meta["baselines"] = [m.to_dict() for m in maps]
    meta["point_params"] = {k: getattr(o.points, k) for k in o.points.__dataclass_fields__}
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
    model = replace(model, meta=meta)
    cover = coverage_of(points.ar_c, air_z_ned=points.air_z_ned)
    return CalibrationResult(model, points, logs, cover, noise_h, noise_v,
                             wind_fit, windows, offsets, summaries)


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
        out[j] = with_wind(d, wind)
    windows = [{"log": logs[j].log_path, "t0_s": a, "t1_s": b,
                "wind_n": [float(x) for x in fit.wind_n[k]], "se_m_s": float(fit.wind_se[k])}
               for k, (j, a, b) in enumerate(spans)]
    return out, fit, windows
