"""The scoring of one flight in tools/bench_accuracy.py: the paper's figures of one row.

Every row of a flight is scored on the same ticks (:func:`scored`: valid, finite, from
:func:`score_from_s`, after the last trim mark and :data:`TRIM_SETTLE_S`). :func:`score`
gives the paper's figures of the scenario (tools/accuracy_metrics.py): per tunnel level
(:func:`tunnel_levels`), indoors against still air, outdoors against the wind at the
vehicle and the mast anemometer. For windd's rows also the σ coverage
(:func:`sigma_figures`, tools/sigma_coverage.py) and the vertical error
(:func:`vertical_figures`), on :func:`vehicle_ticks`. Winds are NED m/s, (N, 3) on the
flight's N ticks.
"""

from __future__ import annotations

import math

import numpy as np
from accuracy_flights import TUNNEL_FROM_DEG, TUNNEL_LEVELS, Flight, marks_s
from accuracy_metrics import horizontal_metrics, steady_levels, vertical_rmse
from accuracy_rows import Estimates
from sigma_coverage import coverage

SKIP_S = 5.0
"""Estimates in a log's first seconds (s) are not scored (on a flight without marks)."""
TRIM_SETTLE_S = 5.0
"""Every row of a flight, trimmed or not, is scored from this long after the end of the
last mark on it (the same ticks for all; the filters have forgotten the switch)."""


def score_from_s(scenario: str) -> float:
    """Seconds after a flight's first tick from which every row is scored: after the last
    trim mark on it and :data:`TRIM_SETTLE_S` (or :data:`SKIP_S` without marks)."""
    ends = [w[1] for w in marks_s(scenario)]
    return max(ends) + TRIM_SETTLE_S if ends else SKIP_S


def scored(scenario: str, f: Flight, wind: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The ticks (N,) a row is scored on: valid, finite, from :func:`score_from_s`."""
    return (np.asarray(valid, bool) & np.isfinite(wind[:, :2]).all(axis=1)
            & (f.t_s >= f.t_s[0] + score_from_s(scenario)))


def tunnel_levels(f: Flight) -> dict[float, np.ndarray]:
    """Per tunnel level (m/s), the ticks where the true speed has held it for 8 s."""
    speed = np.hypot(f.wind_true[:, 0], f.wind_true[:, 1])
    return steady_levels(f.t_s, speed, TUNNEL_LEVELS, settle_s=8.0)


def score(scenario: str, f: Flight, wind: np.ndarray, valid: np.ndarray) -> dict:
    """The paper's figures for one scenario and method."""
    sel = scored(scenario, f, wind, valid)
    res: dict = {}
    if scenario == "tunnel-validation":
        for v, mask in tunnel_levels(f).items():
            m = mask & sel
            h = horizontal_metrics(wind[m], f.wind_true[m], TUNNEL_FROM_DEG)
            res[f"{v:g}"] = {"speed_rmse": h["speed_rmse"], "dir_rmse": h["dir_rmse"]}
        return res
    if scenario.startswith("indoor"):
        zero = np.zeros((int(sel.sum()), 3))
        h = horizontal_metrics(wind[sel], zero, 0.0)
        return {"speed_rmse": h["speed_rmse"], "dir_rmse": h["dir_rmse"],
                "vert_rmse": vertical_rmse(wind[sel, 2], f.wind_true[sel, 2])}
    res["vehicle"] = horizontal_metrics(wind[sel], f.wind_true[sel])
    if f.anemometer is not None:
        a = f.anemometer
        ok = (a[:, 0] >= f.t_s[sel][0]) & (a[:, 0] <= f.t_s[sel][-1]) if sel.any() else a[:, 0] < 0
        idx = np.clip(np.searchsorted(f.t_s, a[ok, 0]), 0, len(f.t_s) - 1)
        good = sel[idx]
        res["anemometer"] = horizontal_metrics(wind[idx[good]], a[ok][good, 1:3])
    return res


def vehicle_ticks(scenario: str, f: Flight, e: Estimates) -> np.ndarray:
    """The ticks (N,) a row's σ coverage and vertical error are taken on: the scored ones
    (:func:`scored`); in the tunnel only those of its steady levels."""
    sel = scored(scenario, f, e.wind, e.valid)
    if scenario == "tunnel-validation":
        sel &= np.logical_or.reduce(list(tunnel_levels(f).values()))
    return sel


def sigma_figures(scenario: str, f: Flight, e: Estimates) -> dict:
    """σ coverage of one windd row (tools/sigma_coverage.py) against the wind at the
    vehicle, on :func:`vehicle_ticks`."""
    return coverage(e.wind, f.wind_true, e.sigma_h, e.sigma_v, vehicle_ticks(scenario, f, e))


def vertical_figures(scenario: str, f: Flight, e: Estimates) -> dict:
    """RMSE and mean of one windd row's vertical error against the wind at the vehicle
    (m/s, NED: > 0 is the estimate too far downward), on :func:`vehicle_ticks`."""
    sel = vehicle_ticks(scenario, f, e)
    ez = e.wind[sel, 2] - f.wind_true[sel, 2]
    ez = ez[np.isfinite(ez)]
    if not len(ez):
        return {"vert_rmse": math.nan, "vert_bias": math.nan}
    return {"vert_rmse": float(np.sqrt(np.mean(ez**2))), "vert_bias": float(ez.mean())}
