"""The figures over the seeds in tools/bench_accuracy.py, and the comparisons made on them.

The per-seed results are nested dicts ({row: {scenario: … {metric: value}}}, one per seed,
every row scored on the same flights); :func:`aggregate` gives each figure's ``[mean, sd]``
over the seeds. On those:

* :func:`comparisons`: per RMSE figure, does a windd row beat each baseline (mean)?
  :func:`losses_beyond_noise`: which of its losses hold beyond the seeds' noise;
* :func:`pattern_ratios`: each pattern row's ratio to the tunnel-calibrated reference row,
  within its allowed ratio or at the noise floor; :func:`deployment_ratios`: the same as
  an operator flies it (trimmed where the flight starts in still air).

The noise rule, one for all (:func:`excess_within_se`): with d_s the paired per-seed excess
on the same validation flights, a figure is within when mean(d) ≤ SD(d)/√n. Direction is
not compared where the true wind is zero (:data:`STILL_AIR`, :func:`direction_undefined`).
"""

from __future__ import annotations

import math

import numpy as np
from accuracy_rows import COMPARED_ROW, PATTERN_ROWS, REFERENCE_ROW, TRIM
from accuracy_tables import get


def leaves(d: dict, prefix: tuple = ()) -> dict[tuple, float]:
    """The leaves of a nested dict: {key path (tuple, from ``prefix``): value}."""
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(leaves(v, (*prefix, k)))
        else:
            out[(*prefix, k)] = v
    return out


def aggregate(per_seed: list[dict]) -> dict:
    """{method: {scenario: ... {metric: [mean, sd]}}} over seeds (NaN-aware)."""
    keys: dict[tuple, list[float]] = {}
    for r in per_seed:
        for k, v in leaves(r).items():
            keys.setdefault(k, []).append(float(v) if v is not None else math.nan)
    out: dict = {}
    for k, vals in keys.items():
        arr = np.array(vals, float)
        fin = arr[np.isfinite(arr)]
        mean = float(fin.mean()) if len(fin) else math.nan
        sd = float(fin.std(ddof=1)) if len(fin) > 1 else (0.0 if len(fin) else math.nan)
        node = out
        for part in k[:-1]:
            node = node.setdefault(part, {})
        node[k[-1]] = [mean, sd]
    return out


STILL_AIR = ("indoor-figure8", "indoor-translation", "tunnel-validation/0")
"""Where the true wind is zero: a direction error has no meaning there (any estimate of a
calm has a random direction), so direction is left out of the comparison."""


def direction_undefined(key: str) -> bool:
    """Whether the figure ``key`` ("scenario/…/metric") is a direction in still air."""
    return key.endswith("dir_rmse") and any(key.startswith(p + "/") for p in STILL_AIR)


def pattern_ratios(agg: dict, scenarios: list[str], per_seed: list[dict] | None = None,
                   suffix: str = "") -> dict:
    """Per pattern row: RMSE figure → (row mean / reference mean), the worst ratio, the
    allowed ratio and whether every figure is within it.

    A figure is within when its ratio of means over the seeds is ≤ the allowed ratio, or —
    given ``per_seed`` (the per-seed results) — when its excess over the allowed ratio is
    smaller than one standard error of that excess: with d_s = row_s − allowed × ref_s per
    seed (both models scored on the *same* validation flight), mean(d) ≤ SD(d)/√n. Why:
    at the noise floor (tunnel 0–1 m/s, the still-air figures' vertical) the figure of
    either model is set by the flight-to-flight force offset of its calibration flight
    against the validation flight's (≈ 0.1 N per axis, 3–5 m/s per N near hover), which no
    calibration can learn; a ratio of two such means over 3 seeds swings by ±50 % with
    the draw. The test still fails wherever the row is worse consistently over the seeds
    (the excess larger than its own spread). ``noise_floor`` lists the figures that are
    within only by this clause, ``worst_ratio`` stays the plain worst ratio of means.
    ``suffix`` (:data:`accuracy_rows.TRIM`): the trimmed pattern rows against the trimmed
    reference."""
    out: dict = {}
    ref_row = REFERENCE_ROW + suffix
    ref = agg.get(ref_row, {})
    for base_row, (_, _, allowed) in PATTERN_ROWS.items():
        row = base_row + suffix
        ratios, floor = {}, []
        for (sc, *path), val in leaves(agg.get(row, {})).items():
            if sc not in scenarios or not path or not path[-1].endswith("rmse"):
                continue
            mine = get(ref, sc, *path)
            key = "/".join([sc, *path])
            if (mine is None or not isinstance(val, list) or direction_undefined(key)
                    or not math.isfinite(val[0]) or not math.isfinite(mine[0])):
                continue
            ratios[key] = val[0] / mine[0] if mine[0] > 0 else math.inf
            if ratios[key] > allowed and excess_within_se(per_seed, row, ref_row, sc, path,
                                                           allowed):
                floor.append(key)
        worst = max(ratios, key=ratios.get) if ratios else None
        if row not in agg:
            continue
        out[row] = {"allowed": allowed, "ratios": ratios, "worst": worst,
                    "worst_ratio": ratios[worst] if worst else None, "noise_floor": floor,
                    "within": bool(ratios) and all(r <= allowed or k in floor
                                                   for k, r in ratios.items())}
    return out


def excess_within_se(per_seed: list[dict] | None, row: str, ref_row: str, sc: str,
                      path: list[str], allowed: float) -> bool:
    """mean(d) ≤ SD(d)/√n for d_s = row_s − allowed × ref_s (see :func:`pattern_ratios`);
    False without per-seed results or with fewer than 2 seeds that have both."""
    if not per_seed:
        return False
    d = []
    for r in per_seed:
        a, b = get(r.get(row, {}), sc, *path), get(r.get(ref_row, {}), sc, *path)
        if isinstance(a, int | float) and isinstance(b, int | float) and math.isfinite(a) \
                and math.isfinite(b):
            d.append(a - allowed * b)
    if len(d) < 2:
        return False
    arr = np.asarray(d)
    return bool(arr.mean() <= arr.std(ddof=1) / math.sqrt(len(arr)))


def deployment_ratios(untrimmed: dict, trimmed: dict, trim_scenarios: list[str]) -> dict:
    """Per pattern row, the ratios as an operator flies it: on the flights that start in
    still air (``trim_scenarios``) the trimmed row against the trimmed reference, elsewhere
    the untrimmed ones; ``within`` as :func:`pattern_ratios` (noise floor included)."""
    out: dict = {}
    for row, r in untrimmed.items():
        t = trimmed.get(row + TRIM)
        if t is None:
            continue
        ratios = {k: v for k, v in r["ratios"].items()
                  if k.split("/")[0] not in trim_scenarios}
        ratios.update(t["ratios"])
        floor = [k for k in r["noise_floor"] if k.split("/")[0] not in trim_scenarios]
        floor += t["noise_floor"]
        worst = max(ratios, key=ratios.get) if ratios else None
        out[row] = {"allowed": r["allowed"], "ratios": ratios, "worst": worst,
                    "worst_ratio": ratios[worst] if worst else None, "noise_floor": floor,
                    "within": bool(ratios) and all(v <= r["allowed"] or k in floor
                                                   for k, v in ratios.items())}
    return out


def comparisons(agg: dict, baselines: list[str], scenarios: list[str],
                row: str = COMPARED_ROW) -> dict:
    """Per scenario and RMSE metric: does windd's ``row`` (default
    :data:`accuracy_rows.COMPARED_ROW`) beat each baseline (mean)? Direction in still air
    is not compared (see :data:`STILL_AIR`)."""
    out: dict = {}
    ref = agg.get(row, {})
    for b in baselines:
        for (sc, *path), val in leaves(agg.get(b, {})).items():
            if sc not in scenarios or not path or not path[-1].endswith("rmse"):
                continue
            if not isinstance(val, list):
                continue
            mine = get(ref, sc, *path)
            if mine is None or not math.isfinite(val[0]) or not math.isfinite(mine[0]):
                continue
            key = "/".join([sc, *path])
            if not direction_undefined(key):
                out.setdefault(key, {})[b] = bool(mine[0] < val[0])
    return out


def losses_beyond_noise(per_seed: list[dict], beats: dict, row: str) -> list[str]:
    """The losses in ``beats`` (:func:`comparisons` of ``row``) that are beyond the seeds'
    noise: with d_s = row_s − baseline_s on the same validation flights, mean(d) > SD(d)/√n
    (the rule of :func:`pattern_ratios` with an allowed ratio of 1). A loss within it is a
    tie at the noise floor — at the tunnel's 0–1 m/s every method's figure is the flight's
    force offset against its calibration's, ±0.15–0.3 m/s and ±13–21° over seeds."""
    out = []
    for key, v in beats.items():
        sc, *path = key.split("/")
        for b, ok in v.items():
            if not ok and not excess_within_se(per_seed, row, b, sc, path, 1.0):
                out.append(f"{key} vs {b}")
    return sorted(out)
