"""The still-air bias trim for the baselines, so that a comparison with windd's trimmed
estimates (:mod:`windd.core.trim`) gives every method the same information.

A marked still-air hover gives each map's zero-airspeed input for this flight: the mean of
its filtered front-end quantity over the hover, in the frame where a body-fixed offset is
constant — the heading frame C for the NED front ends (force, tilt), the body for the
accelerometer. The trim is that mean minus the input at which the fitted map reads zero
airspeed (its root at level attitude and zero velocity, started from the hover's mean);
:class:`TrimmedMap` subtracts it from every later input. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from windd.baselines.pipeline import BaselineEstimator, HorizontalMap
from windd.core import frames
from windd.core.telemetry import SampleBatch

BODY_FRONT_ENDS = ("accel",)
"""Front ends measured in the body (FRD); the others are in NED."""


def to_trim_frame(front_end: str, x: np.ndarray, dcm: np.ndarray) -> np.ndarray:
    """Front-end quantities (M, 3) in the frame their body-fixed offset is constant in."""
    x = np.asarray(x, float)
    if front_end in BODY_FRONT_ENDS:
        return x
    h = frames.ned_to_heading_batch(x[:, :2], frames.yaw_of_dcm_batch(dcm))
    return np.column_stack([h, x[:, 2]])


def zero_input(hmap: HorizontalMap, start: np.ndarray) -> np.ndarray:
    """The input (3,) near ``start`` at which ``hmap`` reads zero horizontal airspeed, level
    and at rest (its vertical component kept at ``start``'s)."""
    eye, rest = np.eye(3)[None], np.zeros((1, 3))
    z = float(start[2])

    def resid(h: np.ndarray) -> np.ndarray:
        return hmap.air_rel_n(np.array([[h[0], h[1], z]]), eye, rest)[0]

    h = least_squares(resid, np.asarray(start[:2], float)).x
    return np.array([h[0], h[1], z])


def baseline_trim(est: BaselineEstimator, b: SampleBatch, start_us: int, end_us: int,
                  settle_s: float = 3.0) -> np.ndarray:
    """The trim (3,) of ``est``'s map from the still-air hover ``start_us``–``end_us`` of
    ``b`` (the first ``settle_s`` discarded, as the daemon's trim does)."""
    idx, x, dcm = est.front_end(b)
    t = np.asarray(b.time_us, np.int64)[idx]
    sel = (t >= start_us + settle_s * 1e6) & (t <= end_us)
    if sel.sum() < 2:
        raise ValueError("the trim window has no usable ticks")
    mean = to_trim_frame(est.map.front_end, x[sel], dcm[sel]).mean(axis=0)
    return mean - zero_input(est.map, mean)


@dataclass(frozen=True)
class TrimmedMap:
    """``inner`` reading its inputs minus ``trim`` (3,), given in :func:`to_trim_frame`'s
    frame."""

    inner: HorizontalMap
    trim: tuple[float, float, float]

    @property
    def name(self) -> str:
        return self.inner.name

    @property
    def front_end(self) -> str:
        return self.inner.front_end

    def air_rel_n(self, x: np.ndarray, dcm: np.ndarray, vel_f: np.ndarray) -> np.ndarray:
        s = np.broadcast_to(np.asarray(self.trim, float), np.shape(x))
        if self.front_end not in BODY_FRONT_ENDS:
            h = frames.heading_to_ned_batch(s[:, :2], frames.yaw_of_dcm_batch(dcm))
            s = np.column_stack([h, s[:, 2]])
        return self.inner.air_rel_n(np.asarray(x, float) - s, dcm, vel_f)

    def to_dict(self) -> dict:
        return {**self.inner.to_dict(), "trim": list(self.trim)}
