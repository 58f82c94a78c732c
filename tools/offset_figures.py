"""Figures of the in-flight force-offset rows of tools/bench_accuracy.py.

* :func:`learning_ratios`: per RMSE figure, the offset-learning row's mean over the seeds
  divided by the still-air-trimmed row's (the flights that start in still air); the
  criterion is ≤ :data:`ALLOWED_RATIO` on every figure.
* :func:`low_wind_metrics`: a row's error on the ticks where the true horizontal wind at
  the vehicle is ≤ :data:`LOW_WIND_M_S` (speed RMSE as the tables' "vehicle v RMSE", and
  the RMSE of the horizontal wind vector); :func:`pool` pools those ticks over the seeds
  (a seed's flight may have few or none); :func:`learning_gains`: 1 − learning /
  untrimmed per scenario (criterion ≥ :data:`WANTED_GAIN`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

ALLOWED_RATIO = 1.15
"""Offset learning must be within this of the still-air trim on every figure."""
WANTED_GAIN = 0.25
"""Offset learning must cut the low-wind RMSE of the outdoor hover and circle by this."""
LOW_WIND_M_S = 3.0
"""True horizontal wind speed (m/s) at or below which a tick counts as low wind."""
GAIN_SCENARIOS = ("outdoor-hover", "outdoor-circle")
"""The scenarios (wind never still) whose low-wind gain is reported."""


def low_wind_metrics(wind: np.ndarray, truth: np.ndarray, mask: np.ndarray,
                     limit_m_s: float = LOW_WIND_M_S) -> dict[str, float]:
    """Over the ticks of ``mask`` (N,) whose true horizontal wind is ≤ ``limit_m_s``:
    ``speed_rmse`` (|ŵ_h| − |w_h|), ``vector_rmse`` (|ŵ_h − w_h|), m/s, and ``n``
    ticks. ``wind``, ``truth``: (N, ≥2) NED m/s. NaN without such ticks."""
    wind, truth = np.asarray(wind, float), np.asarray(truth, float)
    ts = np.hypot(truth[:, 0], truth[:, 1])
    m = np.asarray(mask, bool) & (ts <= limit_m_s) & np.isfinite(wind[:, :2]).all(axis=1)
    if not m.any():
        return {"speed_rmse": math.nan, "vector_rmse": math.nan, "n": 0}
    e = wind[m, :2] - truth[m, :2]
    ds = np.hypot(wind[m, 0], wind[m, 1]) - ts[m]
    return {"speed_rmse": float(np.sqrt(np.mean(ds**2))),
            "vector_rmse": float(np.sqrt(np.mean((e**2).sum(axis=1)))), "n": int(m.sum())}


def pool(per_seed: list[dict]) -> dict:
    """{row: {scenario: {"speed_rmse", "vector_rmse": RMSE over every seed's low-wind
    ticks, "n": their number, "seeds": how many seeds had any}}} from the per-seed
    :func:`low_wind_metrics` ({row: {scenario: …}} per seed)."""
    acc: dict = {}
    for seed in per_seed:
        for row, by_sc in seed.items():
            for sc, m in by_sc.items():
                a = acc.setdefault(row, {}).setdefault(sc, {"speed": 0.0, "vector": 0.0,
                                                             "n": 0, "seeds": 0})
                n = int(m.get("n") or 0)
                if n:
                    a["speed"] += n * float(m["speed_rmse"]) ** 2
                    a["vector"] += n * float(m["vector_rmse"]) ** 2
                    a["n"] += n
                    a["seeds"] += 1
    return {row: {sc: {"speed_rmse": math.sqrt(a["speed"] / a["n"]) if a["n"] else math.nan,
                       "vector_rmse": math.sqrt(a["vector"] / a["n"]) if a["n"] else math.nan,
                       "n": a["n"], "seeds": a["seeds"]}
                  for sc, a in by_sc.items()} for row, by_sc in acc.items()}


def _mean(x: object) -> float:
    """The mean of a ``[mean, sd]`` figure; NaN when missing."""
    if isinstance(x, list) and x and isinstance(x[0], int | float):
        return float(x[0])
    return math.nan


def learning_ratios(learning: dict, trimmed: dict, scenarios: list[str],
                    leaves: Callable[[dict], dict[tuple, object]],
                    undefined: Callable[[str], bool]) -> dict[str, float]:
    """{"scenario/…/metric": learning mean / trimmed mean} over every RMSE figure both rows
    (``{scenario: …}`` aggregates) have in ``scenarios``, leaving out the figures
    ``undefined`` names (direction in still air)."""
    out: dict[str, float] = {}
    for (sc, *path), val in leaves(learning).items():
        if sc not in scenarios or not path or not str(path[-1]).endswith("rmse"):
            continue
        key = "/".join([sc, *path])
        node: object = trimmed.get(sc)
        for p in path:
            node = node.get(p) if isinstance(node, dict) else None
        a, b = _mean(val), _mean(node)
        if undefined(key) or not (math.isfinite(a) and math.isfinite(b)):
            continue
        out[key] = a / b if b > 0 else math.inf
    return out


def worst(ratios: dict[str, float], allowed: float = ALLOWED_RATIO) -> dict | None:
    """The worst figure of :func:`learning_ratios`: {"figure", "ratio", "within"}."""
    if not ratios:
        return None
    k = max(ratios, key=ratios.__getitem__)
    return {"figure": k, "ratio": ratios[k], "within": bool(ratios[k] <= allowed)}


def learning_gains(low: dict, learning_row: str, untrimmed_row: str, metric: str,
                   scenarios: tuple[str, ...] = GAIN_SCENARIOS) -> dict[str, float]:
    """{scenario: 1 − learning / untrimmed} of ``metric`` in ``low`` ({row: {scenario:
    {metric: RMSE}}}, :func:`pool`); NaN where either is missing."""
    out = {}
    for sc in scenarios:
        a = float(low.get(learning_row, {}).get(sc, {}).get(metric, math.nan))
        b = float(low.get(untrimmed_row, {}).get(sc, {}).get(metric, math.nan))
        if sc in low.get(learning_row, {}) or sc in low.get(untrimmed_row, {}):
            out[sc] = 1.0 - a / b if math.isfinite(a) and math.isfinite(b) and b > 0 \
                else math.nan
    return out
