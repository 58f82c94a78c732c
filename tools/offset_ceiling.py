"""The hindsight ceiling of the low-wind gain of tools/bench_accuracy.py.

The gain asked of offset learning (1 − learning / untrimmed RMSE at true wind ≤ 3 m/s,
:mod:`offset_figures`) can only come from the part of the low-wind error that a constant
force offset explains. This module measures that part: on each flight it fits, on the
truth, the one constant body-plane force offset b (N, map frame x and y) that minimises
the horizontal vector error over the very ticks the gain is scored on, and scores windd
corrected by it (:func:`low_wind_ceiling`). No estimator can know that offset (it is
fitted on the truth and on the scored ticks themselves), so its gain bounds from above
what any constant-offset learning or trim could give on those flights.

The fit (:func:`hindsight_offset`) is Gauss–Newton on the estimator itself: the wind's
response to b is taken by finite differences of :data:`STEP_N` per axis (each a whole run
of the core estimator with the offset set,
:meth:`~windd.core.estimator.WindEstimator.set_offset`), and :data:`ITERATIONS` steps are
taken from b = 0.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from accuracy_flights import Flight
from accuracy_rows import COMPARED_ROW, WINDD_ROWS, RowSpec, variant_vehicle
from accuracy_scoring import scored
from offset_figures import LOW_WIND_M_S, low_wind_metrics

from windd.config import load_vehicle
from windd.core.estimator import WindEstimator
from windd.model_file import load_model
from windd.pipeline.run import log_estimator_params

CEILING_ROW = "hindsight constant offset (fitted on the truth)"
"""The name of the ceiling's entry in the low-wind figures (not a method: an upper bound)."""
STEP_N = 0.05
"""Finite-difference step of the offset (N)."""
ITERATIONS = 2
"""Gauss–Newton steps from b = 0. On the benchmark's outdoor flights the second step moves
the RMSE by < 0.01 m/s and a third by < 0.001 m/s: the wind is close to linear in b over
the ±0.4 N the fits reach."""

RunWithOffset = Callable[[np.ndarray], np.ndarray]
"""b (2,) N → the estimator's wind (N, 3) NED m/s on the flight's ticks, NaN where invalid."""


def hindsight_offset(run: RunWithOffset, truth: np.ndarray, mask: np.ndarray,
                     step_n: float = STEP_N, iterations: int = ITERATIONS
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The constant offset b (2,) N that minimises Σ |ŵ_h(b) − w_h|² over the ticks of
    ``mask`` (N,), and the wind (N, 3) m/s with it applied. ``truth``: (N, ≥ 2) NED m/s.
    b = 0 and its wind when no tick of ``mask`` has a finite estimate."""
    truth = np.asarray(truth, float)[:, :2]
    mask = np.asarray(mask, bool)
    b = np.zeros(2)
    wind = run(b)
    for _ in range(iterations):
        sides = [run(b + step_n * np.eye(2)[k]) for k in range(2)]
        ok = mask & np.isfinite(wind[:, :2]).all(axis=1)
        for w in sides:
            ok &= np.isfinite(w[:, :2]).all(axis=1)
        if not ok.any():
            break
        jac = np.stack([((w[ok, :2] - wind[ok, :2]) / step_n).reshape(-1) for w in sides],
                       axis=1)
        resid = (wind[ok, :2] - truth[ok]).reshape(-1)
        db, *_ = np.linalg.lstsq(jac, -resid, rcond=None)
        b = b + db
        wind = run(b)
    return b, wind


def low_wind_ceiling(vehicle_path: Path, model_path: Path, f: Flight, scenario: str,
                     work: Path) -> dict:
    """:data:`accuracy_rows.COMPARED_ROW` (untrimmed, no learning) on the flight ``f`` of
    ``scenario`` corrected by the hindsight constant offset of its low-wind ticks
    (:func:`hindsight_offset`; its scored ticks, tools/accuracy_scoring.py): their low-wind
    metrics (:func:`offset_figures.low_wind_metrics`) and the offset ``b_n`` (N, map frame
    x, y). The row's vehicle file is written to ``work``."""
    spec = RowSpec(COMPARED_ROW, "tunnel", WINDD_ROWS[COMPARED_ROW][0])
    vehicle = load_vehicle(variant_vehicle(vehicle_path, spec.form, spec.lag,
                                           work / "vehicle-ceiling.yaml"))
    model = load_model(model_path, vehicle.name)
    if f.log is None:
        raise ValueError("low_wind_ceiling needs the flight's log (load_flight reads it)")
    params = log_estimator_params(vehicle, f.log)

    def run(b: np.ndarray) -> np.ndarray:
        est = WindEstimator(params, model)
        est.set_offset((float(b[0]), float(b[1]), 0.0), (0.0, 0.0))
        r = est.run_batch(f.batch)
        return np.where(r.valid[:, None], r.wind_n, np.nan)

    wind0 = run(np.zeros(2))
    sel = scored(scenario, f, wind0, np.isfinite(wind0[:, 0]))
    low = sel & (np.hypot(f.wind_true[:, 0], f.wind_true[:, 1]) <= LOW_WIND_M_S)
    b, wind = hindsight_offset(run, f.wind_true, low)
    return {**low_wind_metrics(wind, f.wind_true, sel), "b_n": b.tolist()}
