"""Estimator variants replayed side by side with windd over the same ticks.

Protocol (what the baselines implement)::

    class EstimatorVariant(Protocol):
        name: str
        def run(self, samples: SampleBatch, est_out: EstimateBatch) -> np.ndarray: ...

``run`` gets the tick-aligned samples and windd's own output for them (so a variant can
reuse the observer force ``est_out.force_c`` and validity) and returns the wind (N, 3), NED
m/s "towards", NaN where it has no estimate. A variant is made by a factory from a
:class:`VariantContext` (vehicle, estimator parameters, the calibrated model — whose
``model.table`` holds the calibration points a baseline can fit to).

Built-in: ``windd-vector`` / ``windd-scalar`` (either horizontal form of the same model) and
``windd-nolag`` (the paper's triangle without lag matching). Modules listed in
:data:`VARIANT_MODULES` may add theirs by defining ``VARIANTS: dict[str, factory]``.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from windd.config import VehicleConfig
from windd.core.estimator import EstimateBatch, EstimatorParams, WindEstimator
from windd.core.telemetry import SampleBatch
from windd.core.wind_model import WindModel

VARIANT_MODULES: tuple[str, ...] = ("windd.baselines",)
"""Modules that may define ``VARIANTS``; a module that is not there is skipped."""


@runtime_checkable
class EstimatorVariant(Protocol):
    """Anything with a ``name`` and ``run(samples, est_out) -> wind (N, 3)``."""

    name: str

    def run(self, samples: SampleBatch, est_out: EstimateBatch) -> np.ndarray: ...


@dataclass(frozen=True)
class VariantContext:
    """What a variant factory may use."""

    vehicle: VehicleConfig
    params: EstimatorParams
    model: WindModel | None


VariantFactory = Callable[[VariantContext], EstimatorVariant]


@dataclass
class WinddVariant:
    """windd itself with other estimator parameters (another form, no lag matching, …)."""

    name: str
    params: EstimatorParams
    model: WindModel | None

    def run(self, samples: SampleBatch, est_out: EstimateBatch) -> np.ndarray:
        return WindEstimator(self.params, self.model).run_batch(samples).wind_n


def _builtin() -> dict[str, VariantFactory]:
    def form(f: str) -> VariantFactory:
        def make(c: VariantContext) -> EstimatorVariant:
            return WinddVariant(f"windd-{f}", dataclasses.replace(c.params, form=f), c.model)

        make.__doc__ = f"windd with the {f} horizontal form of the same model"
        return make

    def nolag(c: VariantContext) -> EstimatorVariant:
        """windd without lag matching (the paper's triangle: filtered A_r + present v)"""
        return WinddVariant("windd-nolag", dataclasses.replace(c.params, lag_matching=False),
                            c.model)

    return {"windd-vector": form("vector"), "windd-scalar": form("scalar"),
            "windd-hybrid": form("hybrid"), "windd-nolag": nolag}


def describe_variants() -> dict[str, str]:
    """Every known variant with one line on what it is (its factory's docstring)."""
    out = {}
    for name, f in available_variants().items():
        doc = (getattr(f, "__doc__", None) or "").strip().splitlines()
        out[name] = doc[0] if doc else ""
    return out


def available_variants() -> dict[str, VariantFactory]:
    """Every known variant factory by name."""
    out = _builtin()
    for mod_name in VARIANT_MODULES:
        try:
            mod = importlib.import_module(mod_name)
        except ModuleNotFoundError as exc:
            if exc.name != mod_name:
                raise
            continue
        out.update(getattr(mod, "VARIANTS", {}))
    return out


def make_variants(names: list[str], ctx: VariantContext) -> list[EstimatorVariant]:
    """Instantiate variants by name; ``KeyError`` naming the known ones for an unknown name."""
    known = available_variants()
    out = []
    for n in names:
        if n not in known:
            raise KeyError(f"unknown estimator variant {n!r}; known: {', '.join(sorted(known))}")
        out.append(known[n](ctx))
    return out
