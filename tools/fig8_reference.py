"""The plain reference estimator of the figure-eight benchmark: a DOB and a vector TPS.

What a careful engineer writes in about 150 lines without windd: the paper's observer on the
external force f_e = R (m a + u_f e₃) (heading frame C, the measured yaw), a vector TPS
(m, n) → (A_r,x, A_r,y) fitted on every ``step_s`` sample of the calibration logs, whose
target is the true airflow passed through the observer's own first-order response, and the
wind A_r + F(v) with the velocity through the same response (lag matching). λ by
cross-validation over folds of whole flights. No input warp, no load input, no body frame, no
dynamic filter, no σ.

Everything here uses windd's public pieces only where they are plain numerics
(quaternion → DCM, first-order filter); the map is scipy's RBFInterpolator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import RBFInterpolator

from windd.core import frames
from windd.core.observer import first_order_batch, measured_force_batch, observer_alpha
from windd.core.telemetry import SampleBatch
from windd.core.thrust import ThrustModel

LAMBDAS = tuple(float(x) for x in np.logspace(-3, 2, 6))
STEP_S = 0.2
FOLDS = 4
"""λ by cross-validation over this many folds of whole flights."""


@dataclass(frozen=True)
class Vehicle:
    """What the reference needs of an airframe."""

    mass_kg: float
    gains_kg_s: tuple[float, float, float]
    thrust: ThrustModel
    dt_s: float = 0.02


@dataclass(frozen=True)
class Front:
    """Per-tick front end of one log: observer force in C (N, 2), yaw (N,), filtered
    velocity (N, 3), and which ticks are usable (N,)."""

    force_c: np.ndarray
    yaw: np.ndarray
    vel_f: np.ndarray
    ok: np.ndarray
    alpha: tuple[float, float, float]


def front(v: Vehicle, b: SampleBatch) -> Front:
    """Observer force and filtered velocity at every tick of ``b`` (NaN where unusable)."""
    n = len(b)
    q = np.asarray(b.q, float)
    ok = (np.asarray(b.flags) == 0) & np.isfinite(q).all(axis=1) \
        & np.isfinite(np.asarray(b.accel_b)).all(axis=1) & np.isfinite(b.vel_n).all(axis=1)
    idx = np.flatnonzero(ok)
    alpha = observer_alpha(v.mass_kg, v.gains_kg_s, v.dt_s)
    dcm = frames.quat_to_dcm_batch(q[idx])
    f = measured_force_batch(dcm, np.asarray(b.accel_b, float)[idx],
                             v.thrust.total_batch(np.asarray(b.thrust, float)[idx]), v.mass_kg)
    fc = np.full((n, 2), np.nan)
    yaw = np.full(n, np.nan)
    vf = np.full((n, 3), np.nan)
    if len(idx):
        fh = first_order_batch(f, alpha)
        yaw[idx] = frames.yaw_of_dcm_batch(dcm)
        fc[idx] = frames.ned_to_heading_batch(fh[:, :2], yaw[idx])
        vf[idx] = first_order_batch(np.asarray(b.vel_n, float)[idx], alpha)
    return Front(fc, yaw, vf, ok, alpha)


def targets(fr: Front, wind_n: np.ndarray, vel_n: np.ndarray) -> np.ndarray:
    """Lag-matched true airflow in C (N, 2): F(wind) − F(v), rotated by the yaw."""
    idx = np.flatnonzero(fr.ok)
    out = np.full((len(fr.ok), 2), np.nan)
    if len(idx):
        a = first_order_batch((np.asarray(wind_n, float) - np.asarray(vel_n, float))[idx],
                              fr.alpha)
        out[idx] = frames.ned_to_heading_batch(a[:, :2], fr.yaw[idx])
    return out


class Reference:
    """The fitted reference: ``fit`` on calibration logs, ``wind`` on any log."""

    def __init__(self, v: Vehicle):
        self.v = v
        self.tps: RBFInterpolator | None = None
        self.smoothing = math.nan

    def fit(self, logs: list[tuple[SampleBatch, np.ndarray]], skip_s: float = 3.0) -> None:
        """Fit on (samples, true wind (N, 3)) pairs; λ by CV over :data:`FOLDS` folds of
        whole flights."""
        xs, ys, gs = [], [], []
        step = max(1, round(STEP_S / self.v.dt_s))
        for k, (b, wind) in enumerate(logs):
            fr = front(self.v, b)
            tgt = targets(fr, wind, b.vel_n)
            t = b.time_us / 1e6
            use = fr.ok & np.isfinite(tgt).all(axis=1) & (t >= t[0] + skip_s)
            idx = np.flatnonzero(use)[::step]
            xs.append(fr.force_c[idx])
            ys.append(tgt[idx])
            gs.append(np.full(len(idx), k))
        x, y, g = np.concatenate(xs), np.concatenate(ys), np.concatenate(gs)
        best = (math.inf, LAMBDAS[0])
        for lam in LAMBDAS:
            sq = 0.0
            for k in range(FOLDS):
                tr, te = g % FOLDS != k, g % FOLDS == k
                m = RBFInterpolator(x[tr], y[tr], kernel="thin_plate_spline", smoothing=lam)
                sq += float(((m(x[te]) - y[te]) ** 2).sum())
            best = min(best, (sq, lam))
        self.smoothing = best[1]
        self.tps = RBFInterpolator(x, y, kernel="thin_plate_spline", smoothing=self.smoothing)

    def wind(self, b: SampleBatch) -> np.ndarray:
        """Horizontal wind (N, 2) NED m/s at every tick (NaN where unusable)."""
        assert self.tps is not None
        fr = front(self.v, b)
        out = np.full((len(b), 2), np.nan)
        idx = np.flatnonzero(fr.ok)
        if len(idx):
            a_c = self.tps(fr.force_c[idx])
            out[idx] = frames.heading_to_ned_batch(a_c, fr.yaw[idx]) + fr.vel_f[idx, :2]
        return out
