"""Calibration points from prepared logs: steady-segment averages or time-resolved ticks.

Two modes, chosen per log (``PointParams.mode``):

* ``steady`` — one point per steady segment (:mod:`windd.calib.segments`), its mean force,
  load and lag-matched target; the paper's mode (its sweep gave 289 points). A point weighs
  the seconds it averages.
* ``time`` — the whole log: every usable tick's force, load and lag-matched target
  (:meth:`WindEstimator.airflow_targets`: the true airflow passed through the observer's
  own response, in the map frame), each averaged over a centred ``smooth_s`` window and
  decimated to one every ``decimate_s`` (half the observer's time constant: neighbours
  closer than that are nearly the same sample). Dynamic flights — figure eights, legs,
  turns — have no steady holds; this mode uses them whole. A point weighs ``decimate_s``.
  The window matters because a single tick's force is noisy (≈ 0.1 N after the observer on
  a 6.5 kg vehicle) and the noise is in the map's *input*: where the force hardly varies
  (hover), regressing on single ticks flattens the map's slope near zero airspeed (errors
  in variables); the same linear average on force and target keeps their relation.
* ``auto`` — ``steady`` where the log is a sequence of holds (at least
  ``steady_min_segments`` steady segments covering at least ``steady_share_min`` of its
  usable time: tunnel sweeps, long climbs), ``time`` elsewhere; logs of one calibration
  may mix the two.

Every point carries a block label for a cross-validation that leaves whole stretches of
flight out (``cv="blocks"``): a time-resolved point its log's ``block_s`` stretch, a steady
point its own segment (already a contiguous stretch averaged into one point, with no
near-copy of itself among the others).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from windd.calib.dataset import LogData, Points
from windd.core.estimates import EstimateFlag
from windd.core.uncertainty import sector_fh_max

POINT_MODES = ("auto", "steady", "time")


@dataclass(frozen=True)
class PointParams:
    """How points are taken from the logs (units in the names)."""

    mode: str = "auto"
    decimate_s: float = 0.25
    smooth_s: float = 1.0
    block_s: float = 30.0
    steady_share_min: float = 0.3
    steady_min_segments: int = 5

    def __post_init__(self) -> None:
        if self.mode not in POINT_MODES:
            raise ValueError(f"points mode must be one of {', '.join(POINT_MODES)}, got "
                             f"{self.mode!r}")
        for name in ("decimate_s", "block_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not 0.0 <= self.steady_share_min <= 1.0:
            raise ValueError(f"steady_share_min must be in [0, 1], got "
                             f"{self.steady_share_min!r}")


FLOWN_QUANTILES = (0.001, 0.999)
"""A log's flown load range, and its flown force per sector (the upper one), leave out its
rarest ticks (a bump at touchdown)."""


@dataclass(frozen=True)
class LogPoints:
    """What one log gave: ``mode`` used, ``points``, usable seconds and seconds dropped by
    reason (``dropped_s``: input invalid, warming up, truth missing, not steady);
    ``load_flown``: the range of the load factors of the ticks it used, as the quantiles
    :data:`FLOWN_QUANTILES` (None without a load or a used tick)."""

    log_path: str
    mode: str
    points: int
    used_s: float
    steady_share: float
    dropped_s: dict[str, float]
    accel_derived: bool = False
    load_flown: tuple[float, float] | None = None

    def describe(self) -> str:
        """One line for the calibration's output."""
        drops = ", ".join(f"{why} {s:.1f} s" for why, s in self.dropped_s.items() if s > 0)
        return (f"{self.points} point(s) ({self.mode}, {self.used_s:.1f} s used; steady holds "
                f"{100 * self.steady_share:.0f} % of the usable time)"
                + (f"; dropped: {drops}" if drops else "")
                + ("; no accelerometer: acceleration derived from velocity"
                   if self.accel_derived else ""))


def force_flown(d: LogData, shift_n: np.ndarray | None = None) -> tuple[float, ...]:
    """Per force sector (:func:`~windd.core.uncertainty.sector_fh_max`), |f_h| (N) of a
    time-resolved log's usable ticks at the upper :data:`FLOWN_QUANTILES`, their map-frame
    forces shifted by the log's calibration shift ``shift_n`` (3,) N (None: none). Each of
    those ticks is a calibration sample, though its point averages the force's peaks away;
    a steady hold's ticks add only noise around its mean, so steady logs have none."""
    f = np.asarray(d.estimates.force_c, float)[d.usable]
    if shift_n is not None:
        f = f + np.asarray(shift_n, float)
    return sector_fh_max(f, FLOWN_QUANTILES[1])


def steady_share(d: LogData) -> float:
    """Share of the log's usable ticks that lie in steady segments."""
    n = int(d.usable.sum())
    return sum(len(s) for s in d.segments) / n if n else 0.0


def choose_mode(d: LogData, p: PointParams, unknown_wind: bool = False) -> str:
    """``steady`` or ``time`` for one log (module doc); unknown-wind logs are always
    ``steady`` (their wind is solved from the legs)."""
    if unknown_wind or p.mode == "steady":
        return "steady"
    if p.mode == "time":
        return "time"
    holds = len(d.segments) >= p.steady_min_segments and steady_share(d) >= p.steady_share_min
    return "steady" if holds else "time"


def _drops(d: LogData, used: np.ndarray, rate_hz: float) -> dict[str, float]:
    est = d.estimates
    have_force = np.isfinite(est.force_c).all(axis=1)
    warming = have_force & ((est.flags & int(EstimateFlag.WARMING_UP)) != 0)
    no_truth = have_force & ~warming & ~np.isfinite(d.target_c).all(axis=1)
    not_used = d.usable & ~used
    return {"input invalid": float((~have_force).sum()) / rate_hz,
            "warming up": float(warming.sum()) / rate_hz,
            "truth missing": float(no_truth.sum()) / rate_hz,
            "not in a steady segment": float(not_used.sum()) / rate_hz}


def log_points(d: LogData, k: int, mode: str, p: PointParams, rate_hz: float
               ) -> tuple[Points, LogPoints]:
    """Points of log number ``k`` in ``mode`` ("steady" | "time") and its summary."""
    t = d.t_s
    load = np.ones(len(t)) if d.load is None else np.asarray(d.load, float)
    t_first = float(t[np.flatnonzero(d.usable)[0]]) if d.usable.any() else 0.0
    used = np.zeros(len(t), bool)
    if mode == "steady":
        rows = []
        for s in d.segments:
            sl = slice(s.start, s.stop)
            used[sl] = True
            fc = d.estimates.force_c[sl]
            y = d.yaw[sl]
            rows.append((fc.mean(axis=0), d.target_c[sl].mean(axis=0), fc.std(axis=0),
                         t[s.start], t[s.stop - 1],
                         np.degrees(np.arctan2(np.sin(y).mean(), np.cos(y).mean())) % 360.0,
                         float(load[sl].mean()), len(s) / rate_hz,
                         float(d.air_z_ned[sl].mean())))
        n = len(rows)
        cols = list(zip(*rows, strict=True)) if rows else [[]] * 9
        f_c, ar_c, f_sd = (np.asarray(c, float).reshape(n, 3) for c in cols[:3])
        t0, t1, yaw, ld, wt, az = (np.asarray(c, float).reshape(n) for c in cols[3:])
    else:
        step = max(1, round(p.decimate_s * rate_hz))
        every = np.flatnonzero(d.usable)
        used[every] = True
        idx = every[::step]
        n = len(idx)
        half = round(p.smooth_s * rate_hz / 2)
        f_all, a_all, l_all, z_all = (_centred_mean(x, d.usable, half) for x in
                                      (d.estimates.force_c, d.target_c, load[:, None],
                                       d.air_z_ned[:, None]))
        f_c, ar_c, f_sd = f_all[idx], a_all[idx], np.zeros((n, 3))
        az = z_all[idx, 0]
        t0 = t1 = t[idx]
        yaw, ld, wt = np.degrees(d.yaw[idx]) % 360.0, l_all[idx, 0], np.full(n, step / rate_hz)
    if mode == "steady":
        block = k * 1_000_000 + np.arange(n, dtype=np.int64)
    else:
        block = k * 1_000_000 + np.floor((t0 - t_first) / p.block_s).astype(np.int64)
    pts = Points(f_c, ar_c, f_sd, np.full(n, k, int), t0, t1, yaw, ld, wt,
                 np.full(n, mode), block, az)
    flown = used & np.isfinite(load) if d.load is not None else np.zeros(len(t), bool)
    lf = (tuple(float(x) for x in np.quantile(load[flown], FLOWN_QUANTILES))
          if flown.any() else None)
    summary = LogPoints(d.log_path, mode, n, float(used.sum()) / rate_hz, steady_share(d),
                        _drops(d, used, rate_hz), d.accel_derived, lf)
    return pts, summary


def _centred_mean(x: np.ndarray, ok: np.ndarray, half: int) -> np.ndarray:
    """Mean of ``x`` (N, C) over ±``half`` ticks, within runs of ``ok`` (the window shrinks
    at a run's ends); NaN outside ``ok``."""
    x = np.asarray(x, float).reshape(len(x), -1)
    out = np.full_like(x, np.nan)
    if half <= 0:
        out[ok] = x[ok]
        return out
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        c = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x[a:b], axis=0)])
        i = np.arange(b - a)
        lo, hi = np.maximum(i - half, 0), np.minimum(i + half + 1, b - a)
        out[a:b] = (c[hi] - c[lo]) / (hi - lo)[:, None]
    return out


def concat(parts: list[Points]) -> Points:
    """All points of ``parts``, in order."""
    return Points(*(np.concatenate([getattr(p, f) for p in parts])
                    for f in Points.__dataclass_fields__))
