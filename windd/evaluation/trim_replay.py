"""Replay with the operator's trims, as the daemon applies them.

``windd replay --bias-trim START:END`` marks a hover of the log from START to END seconds
(the log's time base) as ``windd trim start`` / ``windd trim finish`` (or MAV_CMD_USER_1)
would have marked it on the running daemon: the estimator collects the mark
(:meth:`~windd.core.estimator.WindEstimator.trim_start`), and at the first tick after END
it measures the offset — a rotation trim when the heading turned ≥ 360°, else a still-air
one (:mod:`windd.core.trim`) — and, if accepted, subtracts it from then on. Trims never
accumulate (each is measured against the calibrated model), as in :mod:`windd.service.trim`.

The run is tick by tick through ``step()`` (the daemon's path; equal to ``run_batch`` to
1e-9 before the first trim).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from windd.core.estimator import EstimateBatch, EstimatorParams, WindEstimator
from windd.core.telemetry import SampleBatch
from windd.core.trim import TrimParams, TrimResult
from windd.core.wind_model import WindModel


@dataclass(frozen=True)
class TrimMark:
    """A still-air hover the operator marked: ``start_s`` to ``end_s`` (s, log time base)."""

    start_s: float
    end_s: float

    @staticmethod
    def parse(text: str) -> TrimMark:
        """``"START:END"`` in seconds; ValueError naming what is wrong."""
        parts = text.split(":")
        try:
            if len(parts) != 2:
                raise ValueError
            a, b = float(parts[0]), float(parts[1])
        except ValueError:
            raise ValueError(f"--bias-trim {text!r}: expected START:END in seconds of the "
                             f"log's time base, e.g. 5:25") from None
        if not (math.isfinite(a) and math.isfinite(b)) or b <= a:
            raise ValueError(f"--bias-trim {text!r}: END must be a number after START")
        return TrimMark(a, b)


@dataclass(frozen=True)
class AppliedTrim:
    """One mark's outcome: the mark, the :class:`TrimResult`, and the first tick (µs) that
    used the trimmed model (None when refused)."""

    mark: TrimMark
    result: TrimResult
    from_us: int | None

    def as_dict(self) -> dict:
        return {"start_s": self.mark.start_s, "end_s": self.mark.end_s,
                "from_s": None if self.from_us is None else self.from_us / 1e6,
                **self.result.as_dict()}


def estimate_with_trims(samples: SampleBatch, params: EstimatorParams, model: WindModel,
                        marks: Sequence[TrimMark], trim_params: TrimParams | None = None,
                        ) -> tuple[EstimateBatch, list[AppliedTrim]]:
    """Every tick's estimate with the marks applied (module doc); marks in time order, not
    overlapping (ValueError otherwise)."""
    marks = sorted(marks, key=lambda m: m.start_s)
    for a, b in itertools.pairwise(marks):
        if b.start_s < a.end_s:
            raise ValueError(f"bias-trim marks {a.start_s:g}:{a.end_s:g} and "
                             f"{b.start_s:g}:{b.end_s:g} overlap")
    tp = trim_params or TrimParams()
    est = WindEstimator(params, model)
    n = len(samples)
    t_us = np.asarray(samples.time_us, np.int64)
    wind, air, force = (np.empty((n, 3)) for _ in range(3))
    sig_h, sig_v = np.empty(n), np.empty(n)
    flags = np.empty(n, np.int64)
    valid = np.empty(n, bool)
    applied: list[AppliedTrim] = []
    k = 0  # next mark
    for i in range(n):
        t = int(t_us[i])
        if k < len(marks):
            m = marks[k]
            if est.trim_active and t > m.end_s * 1e6:
                res = est.trim_finish(t)
                applied.append(AppliedTrim(m, res, t if res.accepted else None))
                k += 1
            elif not est.trim_active and t >= m.start_s * 1e6:
                est.trim_start(t, tp)
        e = est.step(samples.row(i))
        wind[i], air[i], force[i] = e.wind_n, e.air_rel_n, e.force_c
        sig_h[i], sig_v[i], flags[i], valid[i] = e.sigma_h, e.sigma_v, int(e.flags), e.valid
    zero3 = (0.0, 0.0, 0.0)
    if est.trim_active:  # the log ended inside the mark: nothing left to apply it to
        est.trim_finish(int(t_us[-1]))
        applied.append(AppliedTrim(marks[k], TrimResult(
            False, zero3, zero3, "the log ends before the mark's end", 0, zero3), None))
    for m in marks[len(applied):]:
        applied.append(AppliedTrim(m, TrimResult(False, zero3, zero3,
                                                 "the mark lies outside the log", 0, zero3),
                                   None))
    return EstimateBatch(t_us.copy(), wind, air, force, sig_h, sig_v, flags, valid,
                         offset=est.offset_state()), applied
