"""The pipeline every baseline shares with windd: same inputs, same filters, same triangle.

A baseline differs from windd only in its *map*: what it reads from each tick (its front-end
quantity) and how it turns that into horizontal relative air velocity. Everything else is
windd's own, so a side-by-side comparison measures the map and nothing else:

1. validity, resets and warm-up: the core's :class:`~windd.core.estimator.WindEstimator`
   run without a model (its flags; its observer force in C for the force-based maps);
2. the front-end quantity x (3,) of each usable tick — the measured force (NED, N), the
   body z axis z_B = R e3 (NED), or the accelerometer's specific force (FRD, m/s²) —
   low-passed with the observer's own first-order dynamics (α = δt k/m per axis);
3. the map: filtered x, the DCM R (B→NED) and the lag-matched velocity → A_r (NED, m/s,
   horizontal);
4. the wind triangle with lag matching (A_r + v passed through the observer dynamics) or
   without (filtered A_r + present v), and the core's gain-scheduled dynamic filter.

Baselines estimate horizontal wind only: ``wind_n[:, 2]`` is NaN, and so are the σ.
``run`` (batch) and ``step`` (streaming) give the same numbers.
"""

from __future__ import annotations

import itertools
import math
from typing import Protocol

import numpy as np

from windd.core import frames
from windd.core.dynamic_filter import scheduled_filter_batch
from windd.core.estimator import (
    Estimate,
    EstimateBatch,
    EstimateFlag,
    EstimatorParams,
    WindEstimator,
)
from windd.core.observer import ForceObserver, first_order_batch, measured_force_batch
from windd.core.telemetry import Sample, SampleBatch

FRONT_ENDS = ("force", "tilt", "accel")
"""Front-end quantities: measured external force (NED, N), body z axis in NED (unit),
accelerometer specific force (FRD, m/s²)."""

_INVALID = int(EstimateFlag.INPUT_INVALID | EstimateFlag.WARMING_UP)
_NAN3 = (math.nan, math.nan, math.nan)


class HorizontalMap(Protocol):
    """A fitted front-end → horizontal A_r map (pure)."""

    name: str
    front_end: str

    def air_rel_n(self, x: np.ndarray, dcm: np.ndarray, vel_f: np.ndarray) -> np.ndarray:
        """Horizontal A_r in NED (M, 2), m/s, from the filtered front-end quantity ``x``
        (M, 3), DCMs B→NED (M, 3, 3) and lag-matched velocity (M, 3) NED m/s."""
        ...

    def to_dict(self) -> dict: ...


def front_end_batch(kind: str, dcm: np.ndarray, accel_b: np.ndarray, thrust_n: np.ndarray,
                    mass_kg: float) -> np.ndarray:
    """The raw front-end quantity (M, 3) of ``kind`` for usable ticks."""
    if kind == "force":
        return measured_force_batch(dcm, accel_b, thrust_n, mass_kg)
    if kind == "tilt":
        return np.ascontiguousarray(dcm[:, :, 2])
    if kind == "accel":
        return np.asarray(accel_b, float).copy()
    raise ValueError(f"front end must be one of {FRONT_ENDS}, got {kind!r}")


class BaselineEstimator:
    """A :class:`HorizontalMap` run through windd's pipeline (module doc)."""

    def __init__(self, params: EstimatorParams, hmap: HorizontalMap):
        self.params = params
        self.map = hmap
        self.name = hmap.name
        self._core = WindEstimator(params, None)
        self._fe = ForceObserver(params.mass_kg, params.gains_kg_s, params.dt_s)
        self._vobs = ForceObserver(params.mass_kg, params.gains_kg_s, params.dt_s)
        self._y: np.ndarray | None = None

    def reset(self) -> None:
        """Forget all state."""
        self._core.reset()
        self._fe.reset()
        self._vobs.reset()
        self._y = None

    # -- batch ---------------------------------------------------------------------------
    def run(self, b: SampleBatch) -> EstimateBatch:
        """Estimates over every tick of ``b`` from a fresh state (streaming state untouched)."""
        p = self.params
        core = self._core.run_batch(b)
        flags = core.flags.astype(np.int64) & ~int(EstimateFlag.NO_MODEL)
        idx = np.flatnonzero((flags & int(EstimateFlag.INPUT_INVALID)) == 0)
        n = len(b)
        wind = np.full((n, 3), np.nan)
        air = np.full((n, 3), np.nan)
        if len(idx):
            dcm, x, v_f, bounds = self._filtered(b, idx, flags)
            vel = np.asarray(b.vel_n, float)[idx]
            ar_h = self.map.air_rel_n(x, dcm, v_f)
            speed = np.hypot(ar_h[:, 0], ar_h[:, 1])
            xin = ar_h + v_f[:, :2] if p.lag_matching else ar_h
            a = p.schedule.alpha(speed, p.dt_s)
            y = np.empty_like(xin)
            for s0, s1 in itertools.pairwise(bounds):
                y[s0:s1] = scheduled_filter_batch(xin[s0:s1], a[s0:s1])
            w, rel = (y, y - v_f[:, :2]) if p.lag_matching else (y + vel[:, :2], y)
            good = (flags[idx] & _INVALID) == 0
            gi = idx[good]
            wind[gi, :2], air[gi, :2] = w[good], rel[good]
        valid = (flags & _INVALID) == 0
        nan = np.full(n, np.nan)
        return EstimateBatch(np.asarray(b.time_us, np.int64).copy(), wind, air, core.force_c,
                             nan, nan.copy(), flags, valid)

    def _filtered(self, b: SampleBatch, idx: np.ndarray, flags: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """DCMs (M, 3, 3), filtered front end (M, 3) and velocity (M, 3) at the usable ticks
        ``idx``, and the bounds of their reset segments."""
        p = self.params
        dcm = frames.quat_to_dcm_batch(np.asarray(b.q, float)[idx])
        thrust = p.thrust.total_batch(np.asarray(b.thrust, float)[idx])
        raw = front_end_batch(self.map.front_end, dcm, np.asarray(b.accel_b, float)[idx],
                              thrust, p.mass_kg)
        vel = np.asarray(b.vel_n, float)[idx]
        starts = (flags[idx] & int(EstimateFlag.RESET)) != 0
        bounds = np.append(np.flatnonzero(starts), len(idx))
        alpha = self._fe.alpha
        x = np.empty_like(raw)
        v_f = np.empty_like(vel)
        for s0, s1 in itertools.pairwise(bounds):
            x[s0:s1] = first_order_batch(raw[s0:s1], alpha)
            v_f[s0:s1] = first_order_batch(vel[s0:s1], alpha)
        return dcm, x, v_f, bounds

    def front_end(self, b: SampleBatch) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The map's inputs over ``b``: usable tick indices (M,), filtered front-end
        quantity (M, 3) and DCMs (M, 3, 3) — what :meth:`run` feeds the map."""
        core = self._core.run_batch(b)
        flags = core.flags.astype(np.int64)
        idx = np.flatnonzero((flags & int(EstimateFlag.INPUT_INVALID)) == 0)
        if not len(idx):
            return idx, np.zeros((0, 3)), np.zeros((0, 3, 3))
        dcm, x, _, _ = self._filtered(b, idx, flags)
        return idx, x, dcm

    # -- streaming -----------------------------------------------------------------------
    def step(self, s: Sample) -> Estimate:
        """One tick; the same numbers as :meth:`run` over the same ticks."""
        p = self.params
        core = self._core.step(s)
        flags = int(core.flags) & ~int(EstimateFlag.NO_MODEL)
        if flags & int(EstimateFlag.INPUT_INVALID):
            return Estimate(s.time_us, _NAN3, _NAN3, core.force_c, math.nan, math.nan,
                            EstimateFlag(flags))
        if flags & int(EstimateFlag.RESET):
            self._fe.reset()
            self._vobs.reset()
            self._y = None
        dcm = frames.quat_to_dcm_batch(np.asarray([s.q], float))
        thrust = p.thrust.total_batch(np.asarray([s.thrust], float))
        raw = front_end_batch(self.map.front_end, dcm, np.asarray([s.accel_b], float), thrust,
                              p.mass_kg)[0]
        x = np.asarray(self._fe.step(tuple(raw)))
        vf = np.asarray(self._vobs.step(s.vel_n))
        ar_h = self.map.air_rel_n(x[None, :], dcm, vf[None, :])[0]
        speed = math.hypot(ar_h[0], ar_h[1])
        xin = ar_h + vf[:2] if p.lag_matching else ar_h
        if self._y is None:
            self._y = xin.copy()
        else:
            self._y = self._y + p.schedule.alpha1(speed, p.dt_s) * (xin - self._y)
        y = self._y
        if p.lag_matching:
            w, rel = y, y - vf[:2]
        else:
            w, rel = y + np.asarray(s.vel_n[:2]), y
        if flags & _INVALID:
            return Estimate(s.time_us, _NAN3, _NAN3, core.force_c, math.nan, math.nan,
                            EstimateFlag(flags))
        return Estimate(s.time_us, (float(w[0]), float(w[1]), math.nan),
                        (float(rel[0]), float(rel[1]), math.nan), core.force_c, math.nan,
                        math.nan, EstimateFlag(flags))
