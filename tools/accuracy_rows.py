"""windd's rows of tools/bench_accuracy.py: which rows it runs, and one row on a flight.

* The rows: their names (:data:`WINDD_ROWS`, :data:`OFFSET_LEARNING_ROW`,
  :data:`ROTATION_TRIM_ROW`, :data:`LEVELS_CV_ROW`, the pattern rows :data:`PATTERN_ROWS`,
  the still-air-trimmed ones ending in :data:`TRIM`), the rows compared
  (:data:`COMPARED_ROW`, :data:`REFERENCE_ROW`, :data:`SIGMA_ROW`), and each one's
  :class:`RowSpec` on a flight (:func:`windd_rows`).
* One row on one flight (:func:`windd_estimates`): ``windd replay``'s function with the
  row's vehicle file (:func:`variant_vehicle`) and model, its output on the flight's ticks
  (:class:`Estimates`: NED m/s).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import yaml
from accuracy_flights import TRIM_WINDOWS_S, Flight

from windd.config import load_vehicle
from windd.evaluation.replay import replay
from windd.evaluation.trim_replay import TrimMark
from windd.model_file import load_model

TRIM = ", still-air trim"
"""Suffix of a still-air-trimmed row's name."""
WINDD_ROWS = {           # row name → (form, lag matching)
    "windd scalar TPS": ("scalar", True),
    "windd vector TPS": ("vector", True),
    "windd vector TPS, no lag matching": ("vector", False),
    "windd hybrid TPS": ("hybrid", True),
}
OFFSET_LEARNING_ROW = "windd hybrid TPS, offset learning"
"""The compared row with the vehicle file's ``offset_learning: {enabled: true}``: the
in-flight offset filter learns the flight's force offset as the heading turns; no trim."""
ROTATION_TRIM_ROW = "windd hybrid TPS, rotation trim"
"""The compared row trimmed over the opening turn
(:data:`accuracy_flights.ROTATION_TRIM_S`)."""
OFFSET_ROWS = (OFFSET_LEARNING_ROW, ROTATION_TRIM_ROW)
"""The rows that deal with the force offset in flight, without a still-air trim."""
SIGMA_ROW = OFFSET_LEARNING_ROW
"""The row whose σ coverage is ``sigma_cover_*``: windd as shipped (the vehicle file's
defaults: hybrid form, offset learning on), whose σ carries the filter's covariance."""
LEVELS_CV_ROW = "windd hybrid TPS, λ by leave-one-level-out CV"
"""The compared row calibrated with ``windd calibrate --cv levels`` (same logs): λ of the
TPS chosen leaving one speed level out, which sees each level's share of the calibration
flight's force drift as error instead of structure."""
TRIMMED_WINDD_ROWS = {   # row → (form, which model: "tunnel" or a pattern scenario)
    "windd hybrid TPS" + TRIM: ("hybrid", "tunnel"),
    "windd vector TPS" + TRIM: ("vector", "tunnel"),
}
REFERENCE_ROW = "windd vector TPS"
"""The tunnel-calibrated row the pattern rows (also vector TPS) are measured against."""
COMPARED_ROW = "windd hybrid TPS"
"""The row held against the baselines (``windd_beats_baselines``, ``windd_losses``): the
hybrid form (speed of the vector TPS, direction from the force with the zero-airspeed offset
removed and the airframe's k ≥ 2 angular correction; windd.core.direction), which does not
carry the calibration flight's own heading error and force-offset drift into other flights.
``windd_losses_by_row`` gives every windd row's losses."""
PATTERN_ROWS = {   # row name → (calibration scenarios, truth, allowed ratio to REFERENCE_ROW)
    "windd vector TPS, still-air pattern": (("pattern-still-air",), "still", 1.10),
    "windd vector TPS, steady-wind pattern (wind unknown)":
        (("pattern-steady-wind",), "unknown-steady", 1.20),
    "windd vector TPS, steady-wind pattern + fast pass (wind unknown)":
        (("pattern-steady-wind", "pattern-steady-wind-fast"), "unknown-steady", 1.20),
}
"""Calibrations without a wind tunnel: the plan of ``windd plan-calibration`` flown
in still air (truth ``still``) and in a 4 m/s turbulent wind the calibrator is not told
(``--truth unknown-steady``); each must score within its ratio of the tunnel-calibrated
reference row on every RMSE figure (direction in still air excepted), or beyond it by less
than one standard error over the seeds (:func:`accuracy_comparisons.pattern_ratios`). The
third row adds a second flight of the fast legs only (``pattern-steady-wind-fast``, flown
with another seed: another flight's wind, turbulence and sensor offsets), the remedy
``windd calibrate``'s turbulence warning suggests."""


def pattern_key(row: str) -> str:
    """The name of a pattern row's model (``model-KEY.npz``, trim work ``trim-KEY``)."""
    return "+".join(PATTERN_ROWS[row][0])


@dataclasses.dataclass(frozen=True)
class RowSpec:
    """One windd row: which model (``"tunnel"``, ``"levels-cv"`` or a pattern key), the
    form, lag matching, the offset filter on or off, and its trim (None, ``"still-air"``:
    :data:`accuracy_flights.TRIM_WINDOWS_S`, or ``"rotation"``:
    :data:`accuracy_flights.ROTATION_TRIM_S`)."""

    name: str
    model: str
    form: str
    lag: bool = True
    learning: bool = False
    trim: str | None = None


def windd_rows(scenario: str, extra_models: dict[str, Path] | None, levels_cv: bool
               ) -> list[RowSpec]:
    """Every windd row run on a flight of ``scenario``."""
    rows = [RowSpec(n, "tunnel", form, lag) for n, (form, lag) in WINDD_ROWS.items()]
    rows += [RowSpec(OFFSET_LEARNING_ROW, "tunnel", "hybrid", learning=True),
             RowSpec(ROTATION_TRIM_ROW, "tunnel", "hybrid", trim="rotation")]
    if levels_cv:
        rows.append(RowSpec(LEVELS_CV_ROW, "levels-cv", "hybrid"))
    rows += [RowSpec(row, pattern_key(row), "vector") for row in extra_models or {}]
    if scenario in TRIM_WINDOWS_S:
        rows += [RowSpec(row, which, form, trim="still-air")
                 for row, (form, which) in trimmed_windd_rows(extra_models, levels_cv).items()]
    return rows


def trimmed_windd_rows(extra_models: dict[str, Path] | None, levels_cv: bool = False
                       ) -> dict[str, tuple[str, str]]:
    """The still-air-trimmed windd rows: :data:`TRIMMED_WINDD_ROWS`, the levels-CV row when
    its model exists and each pattern row given."""
    rows = dict(TRIMMED_WINDD_ROWS)
    if levels_cv:
        rows[LEVELS_CV_ROW + TRIM] = ("hybrid", "levels-cv")
    for row in extra_models or {}:
        rows[row + TRIM] = ("vector", pattern_key(row))
    return rows


def variant_vehicle(base: Path, form: str, lag: bool, out: Path, learning: bool = False
                    ) -> Path:
    """``base`` with ``filter.form``, ``filter.lag_matching`` and ``offset_learning.enabled``
    (``learning``) set, written to ``out``."""
    data = yaml.safe_load(base.read_text()) or {}
    data.setdefault("filter", {}).update(form=form, lag_matching=lag)
    data.setdefault("offset_learning", {})["enabled"] = learning
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


@dataclasses.dataclass
class Estimates:
    """windd's output on a flight's ticks: wind (N, 3) NED m/s, valid (N,), σ_h and σ_v
    (N,) m/s, and what each trim mark gave (trims.json's records)."""

    wind: np.ndarray
    valid: np.ndarray
    sigma_h: np.ndarray
    sigma_v: np.ndarray
    trims: list[dict]


def windd_estimates(vehicle_path: Path, model_path: Path, f: Flight, spec: RowSpec,
                    work: Path, mark: tuple[float, float] | None = None) -> Estimates:
    """One windd row on the flight: ``windd replay``'s function with the row's vehicle
    variant (written to ``work``) and ``model_path``; ``mark`` (s, log time base) a trim
    mark as ``--bias-trim START:END``."""
    vpath = variant_vehicle(vehicle_path, spec.form, spec.lag,
                            work / f"vehicle-{spec.form}-{int(spec.lag)}"
                                   f"{'-learning' if spec.learning else ''}.yaml",
                            spec.learning)
    vehicle = load_vehicle(vpath)
    model = load_model(model_path, vehicle.name)
    if f.log is None:
        raise ValueError("windd_estimates needs the flight's log (load_flight reads it)")
    res = replay(f.log, vehicle, model, trims=[TrimMark(*mark)] if mark else ())
    e = res.estimates
    t = np.asarray(e.time_us) / 1e6
    i = np.clip(np.searchsorted(t, f.t_s - 1e-4), 0, len(t) - 1)
    same = np.abs(t[i] - f.t_s) < 1e-3
    return Estimates(np.where(same[:, None], e.wind_n[i], np.nan), e.valid[i] & same,
                     np.where(same, e.sigma_h[i], np.nan), np.where(same, e.sigma_v[i], np.nan),
                     list(res.trims))
