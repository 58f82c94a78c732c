"""Comparison estimators, run through windd's own pipeline with the same inputs.

* :mod:`~windd.baselines.tilt` — the quasi-static tilt method (attitude only);
* :mod:`~windd.baselines.polynomial` — global ridge polynomial force → airspeed (Yu 2024);
* :mod:`~windd.baselines.drag` — PX4 EKF2 / ArduPilot EKF3 drag-coefficient model.

All are fitted from the same calibration flights as windd's model
(:func:`fit_baselines` on a :class:`~windd.baselines.training.TrainingSet`) and run by
:class:`~windd.baselines.pipeline.BaselineEstimator` (``name``, batch ``run(batch)``,
streaming ``step(sample)``). Pure: numpy/scipy and windd.core only.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from windd.baselines.drag import DragMap, fit_drag
from windd.baselines.pipeline import BaselineEstimator, HorizontalMap
from windd.baselines.polynomial import PolynomialMap, fit_polynomial
from windd.baselines.tilt import TiltMap, fit_tilt
from windd.baselines.training import Selection, TrainingSet, tick_features, training_set
from windd.core.estimator import EstimatorParams
from windd.core.telemetry import SampleBatch

__all__ = [
    "VARIANTS",
    "BaselineEstimator",
    "DragMap",
    "HorizontalMap",
    "PolynomialMap",
    "Selection",
    "TiltMap",
    "TrainingSet",
    "baselines",
    "fit_baselines",
    "fit_baselines_on_logs",
    "fit_drag",
    "fit_polynomial",
    "fit_tilt",
    "map_from_dict",
    "tick_features",
    "training_set",
]


def fit_baselines(ts: TrainingSet) -> list[HorizontalMap]:
    """Every baseline map fitted on ``ts``: tilt, polynomial, drag coefficients."""
    return [fit_tilt(ts.tilt_c, ts.ar_c), fit_polynomial(ts.force_c, ts.ar_c),
            fit_drag(ts.accel_b, ts.ar_b)]


def baselines(params: EstimatorParams, maps: list[HorizontalMap]) -> list[BaselineEstimator]:
    """An estimator per map, with windd's parameters (observer, filter, lag matching)."""
    return [BaselineEstimator(params, m) for m in maps]


def map_from_dict(d: dict) -> HorizontalMap:
    """Rebuild a map from its ``to_dict()``."""
    kind = d.get("kind")
    if kind == "tilt":
        return TiltMap(tuple(d["coeffs"]), tuple(d["offset_c"]), tuple(d["powers"]),
                       d.get("rmse_m_s", float("nan")))
    if kind == "polynomial":
        return PolynomialMap(int(d["degree"]), float(d["ridge_lambda"]), float(d["scale_n"]),
                             tuple(d["coeffs"]), d.get("cv_rmse_m_s", float("nan")))
    if kind == "drag":
        return DragMap(float(d["bcoef_x"]), float(d["bcoef_y"]), float(d["mcoef"]),
                       tuple(d["accel_offset"]), float(d["rho"]),
                       d.get("rmse_m_s2", float("nan")))
    raise ValueError(f"unknown baseline kind {kind!r}")


MIN_TRAINING_POINTS = 10
"""Fewest steady windows the baselines are fitted on."""


def fit_baselines_on_logs(params: EstimatorParams,
                          logs: list[tuple[SampleBatch, np.ndarray]]) -> list[HorizontalMap]:
    """Every baseline fitted on calibration logs: (aligned samples, true A_r (N, 3) NED per
    tick) pairs, steady windows of each (:class:`Selection`); [] when they give fewer than
    :data:`MIN_TRAINING_POINTS` windows. The baselines work in the heading frame."""
    p = dataclasses.replace(params, frame="heading")
    sets = [training_set(p, b, ar) for b, ar in logs]
    ts = TrainingSet.concat(sets) if sets else None
    if ts is None or len(ts) < MIN_TRAINING_POINTS:
        return []
    return fit_baselines(ts)


class _Variant:
    """A baseline map as a replay variant (windd.evaluation.variants protocol)."""

    def __init__(self, name: str, params: EstimatorParams, hmap: HorizontalMap):
        self.name = name
        self._est = BaselineEstimator(dataclasses.replace(params, frame="heading"), hmap)

    def run(self, samples: SampleBatch, est_out: object) -> np.ndarray:
        return self._est.run(samples).wind_n


def _variant(kind: str, what: str):
    def make(ctx):  # ctx: windd.evaluation.variants.VariantContext
        fitted = (ctx.model.meta.get("baselines", []) if ctx.model is not None else [])
        for d in fitted:
            if d.get("kind") == kind:
                return _Variant(kind, ctx.params, map_from_dict(d))
        raise KeyError(f"the model has no fitted {kind} baseline (windd calibrate fits the "
                       f"baselines on the model's own calibration logs and stores them; "
                       f"recalibrate to get them)")

    make.__doc__ = what
    return make


VARIANTS = {
    "tilt": _variant("tilt", "quasi-static tilt method (attitude only), fitted at calibration"),
    "polynomial": _variant("polynomial", "global ridge polynomial force → airspeed (Yu et al. "
                                         "2024), fitted at calibration"),
    "drag": _variant("drag", "PX4 EKF2 / ArduPilot EKF3 drag coefficients (BCOEF_X/Y, MCOEF), "
                             "fitted at calibration"),
}
"""Replay variants (``windd replay --variant NAME``) of the baselines stored in the model."""
