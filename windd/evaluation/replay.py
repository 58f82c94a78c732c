"""``windd replay`` as a function: a log through the daemon's estimator, scored on truth.

:func:`replay` reads (or takes) a log, aligns it at the vehicle's tick rate, runs
``WindEstimator.run_batch`` (the daemon's ``step()`` gives the same numbers) and any extra
:mod:`~windd.evaluation.variants`, and with a truth computes :mod:`~windd.evaluation.metrics`
over the ticks where windd is valid and the truth covers. :func:`write_outputs` writes
``estimates.csv`` (and one CSV per variant), ``metrics.json`` and the figures.

estimates.csv columns: ``time_s`` (s, autopilot time base), ``wind_n, wind_e, wind_d``
(NED m/s, "towards"), ``speed_h`` (m/s), ``dir_from_deg`` (deg, from, clockwise from
north), ``sigma_h`` (1-σ per horizontal axis, m/s), ``sigma_v`` (m/s), ``valid`` (0/1),
``flags`` (the estimator's EstimateFlag bits: 1 no model, 2 input invalid, 4 warming up,
8 extrapolated — σ grown —, 16 reset, 32 tilt limit). Invalid ticks carry NaN.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from windd.config import VehicleConfig
from windd.core.estimator import EstimateBatch, EstimatorParams, WindEstimator
from windd.core.frames import direction_from_deg_batch
from windd.core.telemetry import SampleBatch, TelemetryLog
from windd.core.wind_model import WindModel
from windd.evaluation.invalid import invalid_summary, invalid_warning, rejection_note
from windd.evaluation.metrics import metrics_by_level, wind_metrics
from windd.evaluation.progress import Progress
from windd.evaluation.trim_replay import TrimMark, estimate_with_trims
from windd.evaluation.variants import EstimatorVariant
from windd.pipeline.errors import TruthError
from windd.pipeline.run import align_log, log_estimator_params, read_vehicle_log_detailed
from windd.pipeline.truth import Truth

if TYPE_CHECKING:
    from windd.core.trim import TrimParams

CSV_COLUMNS = ("time_s", "wind_n", "wind_e", "wind_d", "speed_h", "dir_from_deg", "sigma_h",
               "sigma_v", "valid", "flags")
VARIANT_COLUMNS = ("time_s", "wind_n", "wind_e", "wind_d", "speed_h", "dir_from_deg", "valid")


@dataclass
class ReplayResult:
    """Everything a replay produced; ``timings`` in seconds per stage."""

    source: str
    samples: SampleBatch
    estimates: EstimateBatch
    variants: dict[str, np.ndarray] = field(default_factory=dict)
    truth: Truth | None = None
    truth_wind: np.ndarray | None = None
    scored: np.ndarray | None = None
    """(N,) ticks scored: windd valid and covered by the truth."""
    metrics: dict[str, Any] | None = None
    timings: dict[str, float] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    trims: list[dict[str, Any]] = field(default_factory=list)
    """One entry per ``--bias-trim`` mark (:meth:`AppliedTrim.as_dict`)."""
    invalid: dict[str, Any] = field(default_factory=dict)
    """Share of invalid ticks and why (:func:`windd.evaluation.invalid.invalid_summary`)."""
    skipped: list[str] = field(default_factory=list)
    """Damage in the log that was skipped (position: what), if the log was damaged."""
    offset: dict[str, Any] | None = None
    """The force offset at the log's end (:func:`offset_record`; None without a model)."""


def offset_record(est: EstimateBatch, params: EstimatorParams, mass_kg: float
                  ) -> dict[str, Any] | None:
    """What the offset filter holds at the log's end (offset.json): the daemon's status
    fields (``b_n``, ``sd_n`` N in the map frame, ``learning``, ``updates``, ``enabled``) and
    ``b_m_s2``, the offset over the mass (m/s², x and y): the accelerometer offset it
    stands for. Over several flights with turns, the RMS of ``b_m_s2`` is the IMU's
    flight-to-flight repeatability to state as ``uncertainty: accel_repeat_m_s2``
    (docs/trim.md). None without a model."""
    if est.offset is None:
        return None
    rec = est.offset.report()
    rec["enabled"] = params.learns_offset
    rec["b_m_s2"] = [round(x / mass_kg, 5) for x in est.offset.b]
    return rec


def replay(log: TelemetryLog | str | Path, vehicle: VehicleConfig, model: WindModel | None,
           truth: Truth | None = None, variants: Sequence[EstimatorVariant] = (),
           vertical_truth: bool = True, min_dir_speed_m_s: float = 0.5,
           progress: Progress | None = None, trims: Sequence[TrimMark] = (),
           trim_params: TrimParams | None = None) -> ReplayResult:
    """Replay one log; see the module doc. ``log`` may be a path (read with the vehicle's
    thrust source and rotor count). ``trims``: still-air hovers the operator marked, applied
    as the daemon's bias trim does (:mod:`windd.evaluation.trim_replay`; needs a model).
    Raises :class:`TruthError` when the truth overlaps no valid tick; partial overlap is
    scored on the overlap and noted in ``warnings``. A damaged log is replayed for what could
    be read (``skipped`` and ``warnings`` say what was not); more than
    :data:`~windd.evaluation.invalid.INVALID_WARN_SHARE` invalid ticks is a warning naming
    the reasons (``invalid``)."""
    prog = progress or Progress(enabled=False)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    notes: list[str] = []
    skipped: list[str] = []
    stats = None
    if not isinstance(log, TelemetryLog):
        with prog.stage(f"decoding {Path(log).name}", 0.0, 0.75):
            read = read_vehicle_log_detailed(log, vehicle)
        log, stats = read.log, read.extra.get("stats")
        if read.issues:
            from windd.logs.errors import LogDamageWarning

            skipped = [str(i) for i in read.issues]
            notes.append(str(LogDamageWarning(log.source, read.issues)))
    timings["read_s"] = time.perf_counter() - t0
    t1 = time.perf_counter()
    with prog.stage("aligning ticks", 0.75, 0.8):
        samples = align_log(log, vehicle.filter.rate_hz)
    timings["align_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    params = log_estimator_params(vehicle, log)
    applied = []
    with prog.stage("estimating", 0.8, 0.9):
        if trims:
            if model is None:
                raise ValueError("a bias trim needs a model")
            est, applied = estimate_with_trims(samples, params, model, trims, trim_params)
        else:
            est = WindEstimator(params, model).run_batch(samples)
    timings["estimate_s"] = time.perf_counter() - t2
    res = ReplayResult(log.source, samples, est, timings=timings,
                       trims=[a.as_dict() for a in applied], warnings=notes, skipped=skipped,
                       offset=offset_record(est, params, vehicle.mass_kg))
    if log.accel_derived:
        res.warnings.append(f"{log.source}: no accelerometer in the log; acceleration derived "
                            f"from velocity, a = Rᵀ(dv/dt − g e₃)")
    res.invalid = invalid_summary(samples.flags, est.flags, est.valid)
    why = invalid_warning(res.invalid, rejection_note(stats))
    if why:
        res.warnings.append(why)
    for a in applied:
        if not a.result.accepted or a.from_us is None:
            res.warnings.append(f"bias trim {a.mark.start_s:g}:{a.mark.end_s:g} s not applied: "
                                f"{a.result.reason}")
    with prog.stage("variants", 0.9, 0.95):
        for v in variants:
            tv = time.perf_counter()
            w = np.asarray(v.run(samples, est), float).reshape(len(samples), 3)
            res.variants[v.name] = w
            timings[f"variant_{v.name}_s"] = time.perf_counter() - tv
    if truth is not None:
        res.truth = truth
        res.truth_wind = truth.wind_at(samples.time_us)
        covered = truth.covered(samples.time_us)
        res.scored = est.valid & covered
        if est.valid.any() and not res.scored.any():
            a, b = truth.span_s()
            raise TruthError(f"{truth.source}: truth ({a:.2f}–{b:.2f} s) overlaps no valid tick "
                             f"of {log.source} ({samples.time_us[0] / 1e6:.2f}–"
                             f"{samples.time_us[-1] / 1e6:.2f} s); is time_s in the log's "
                             f"time base?")
        lost = int((est.valid & ~covered).sum())
        if lost:
            res.warnings.append(f"truth does not cover {lost} of {int(est.valid.sum())} valid "
                                f"ticks; scored on the overlap only")
        res.metrics = score(res, vertical_truth, min_dir_speed_m_s)
    timings["total_s"] = time.perf_counter() - t0
    return res


def score(res: ReplayResult, vertical_truth: bool = True, min_dir_speed_m_s: float = 0.5
          ) -> dict[str, Any]:
    """metrics.json content: windd overall and per speed level, and each variant on the
    same ticks."""
    assert res.truth_wind is not None and res.scored is not None
    est, tw, m = res.estimates, res.truth_wind, res.scored
    kw = {"min_dir_speed_m_s": min_dir_speed_m_s, "vertical": vertical_truth}
    out: dict[str, Any] = {
        "log": res.source,
        "truth": res.truth.source if res.truth else None,
        "ticks": len(est),
        "valid_ticks": int(est.valid.sum()),
        "scored_ticks": int(m.sum()),
        "windd": wind_metrics(est.wind_n, tw, est.sigma_h, est.sigma_v, m, **kw),
        "windd_by_speed_level": metrics_by_level(est.wind_n, tw, est.sigma_h, est.sigma_v, m,
                                                 **kw),
        "variants": {name: wind_metrics(w, tw, mask=m, **kw) for name, w in res.variants.items()},
        "variants_by_speed_level": {name: metrics_by_level(w, tw, mask=m, **kw)
                                    for name, w in res.variants.items()},
        "bias_trims": res.trims,
        "invalid": res.invalid,
        "skipped": res.skipped,
        "warnings": res.warnings,
    }
    return out


def _write_csv(path: Path, cols: Sequence[str], data: np.ndarray, fmts: Sequence[str]) -> None:
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(cols) + "\n")
        np.savetxt(fh, data, fmt=list(fmts), delimiter=",")


def estimates_table(time_us: np.ndarray, wind: np.ndarray) -> np.ndarray:
    """Columns time_s, wind_n, wind_e, wind_d, speed_h, dir_from_deg (N, 6); the direction
    needs only the horizontal wind (the baselines give no vertical)."""
    w = np.asarray(wind, float)
    ok = np.isfinite(w[:, :2]).all(axis=1)
    d = np.full(len(w), np.nan)
    d[ok] = direction_from_deg_batch(w[ok, 0], w[ok, 1])
    return np.column_stack([np.asarray(time_us) / 1e6, w, np.hypot(w[:, 0], w[:, 1]), d])


def write_estimates_csv(path: str | Path, est: EstimateBatch) -> Path:
    """Write estimates.csv (columns :data:`CSV_COLUMNS`)."""
    p = Path(path)
    data = np.column_stack([estimates_table(est.time_us, est.wind_n), est.sigma_h,
                            est.sigma_v, est.valid.astype(float), est.flags])
    _write_csv(p, CSV_COLUMNS, data,
               ["%.6f"] + ["%.5f"] * 4 + ["%.3f"] + ["%.5f"] * 2 + ["%d", "%d"])
    return p


def write_outputs(res: ReplayResult, out_dir: str | Path, plots: bool = True,
                  vertical_truth: bool = True, min_dir_speed_m_s: float = 0.5) -> list[Path]:
    """Write estimates.csv, estimates_<variant>.csv, and with truth metrics.json and PNGs."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [write_estimates_csv(out / "estimates.csv", res.estimates)]
    for name, w in res.variants.items():
        p = out / f"estimates_{name}.csv"
        valid = np.isfinite(w[:, :2]).all(axis=1).astype(int)
        _write_csv(p, VARIANT_COLUMNS, np.column_stack([estimates_table(
            res.estimates.time_us, w), valid]), ["%.6f"] + ["%.5f"] * 4 + ["%.3f", "%d"])
        paths.append(p)
    if res.trims:
        p = out / "trims.json"
        p.write_text(json.dumps(res.trims, indent=2) + "\n", encoding="utf-8")
        paths.append(p)
    if res.offset is not None:
        p = out / "offset.json"
        p.write_text(json.dumps(res.offset, indent=2) + "\n", encoding="utf-8")
        paths.append(p)
    if res.metrics is not None:
        p = out / "metrics.json"
        p.write_text(json.dumps(res.metrics, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        paths.append(p)
        if plots:
            from windd.evaluation.plots import plot_replay

            assert res.truth_wind is not None and res.scored is not None
            series = {"windd": res.estimates.wind_n, **res.variants}
            paths += plot_replay(out, res.estimates.time_us / 1e6, res.truth_wind, series,
                                 res.estimates.sigma_h, res.estimates.sigma_v, res.scored,
                                 vertical_truth, min_dir_speed_m_s)
    return paths
