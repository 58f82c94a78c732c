"""One airframe's report in tools/bench_accuracy.py: its comparisons, figures and tables.

From what :class:`AirframeRun` holds (per seed, every row's figures on every validation
flight): :func:`summarize` — windd against the baselines and the pattern rows against the
tunnel-calibrated one (tools/accuracy_comparisons.py), the JSON keys of the first
airframe's report and the lines that say them; :func:`offset_and_sigma` — the σ coverage
(tools/sigma_coverage.py) and the offset rows' figures (tools/offset_figures.py,
tools/offset_ceiling.py), the JSON keys given per airframe (:data:`OFFSET_KEYS`, and each
+ ``_poor_imu``); :func:`render_airframe` — its printed tables (tools/accuracy_tables.py)
beside the paper's published figures (:data:`PAPER`).
"""

from __future__ import annotations

import dataclasses
import math

import accuracy_tables
import offset_ceiling
import offset_figures
from accuracy_comparisons import (
    aggregate,
    comparisons,
    deployment_ratios,
    direction_undefined,
    excess_within_se,
    leaves,
    losses_beyond_noise,
    pattern_ratios,
)
from accuracy_flights import POOR_IMU_ACCEL_M_S2, TRIM_WINDOWS_S, TUNNEL_LEVELS
from accuracy_rows import (
    COMPARED_ROW,
    LEVELS_CV_ROW,
    OFFSET_LEARNING_ROW,
    OFFSET_ROWS,
    PATTERN_ROWS,
    REFERENCE_ROW,
    SIGMA_ROW,
    TRIM,
    WINDD_ROWS,
)
from sigma_coverage import COVERAGE_KEYS

from windd.baselines import map_from_dict
from windd.sim.airframes import G0

PAPER = {
    "tunnel-validation": {
        "Zimmerman 2022 (paper)": {"0": (0.62, 13.2), "1": (0.44, 12.6), "5": (0.17, 9.4),
                                   "9": (0.16, 8.9), "10": (0.17, 7.8)},
        "Yu 2024 (paper)": {"0": (0.48, 11.0), "1": (0.39, 8.4), "5": (0.15, 5.1),
                            "9": (0.15, 5.0), "10": (0.17, 5.1)},
        "proposed (paper)": {"0": (0.32, 9.8), "1": (0.17, 7.6), "5": (0.08, 5.0),
                             "9": (0.06, 3.7), "10": (0.06, 3.6)},
    },
    "outdoor-hover": {  # speed RMSE, r, direction RMSE, r
        "Zimmerman 2022 (paper)": (0.37, 0.75, 6.9, 0.87),
        "Yu 2024 (paper)": (0.30, 0.83, 3.8, 0.91),
        "proposed (paper)": (0.22, 0.94, 3.3, 0.93),
    },
    "indoor-figure8": {  # horizontal RMSE, direction RMSE, vertical RMSE
        "Zimmerman 2022 (paper)": (0.67, 12.2, None),
        "Yu 2024 (paper)": (0.41, 7.3, None),
        "proposed (paper)": (0.35, 7.1, 0.10),
    },
    "indoor-translation": {
        "Zimmerman 2022 (paper)": (0.58, 12.2, None),
        "Yu 2024 (paper)": (0.41, 7.8, None),
        "proposed (paper)": (0.38, 7.3, 0.17),
    },
    "outdoor-circle": {
        "Zimmerman 2022 (paper)": (0.55, 0.82, 14.7, 0.76),
        "Yu 2024 (paper)": (0.49, 0.85, 6.4, 0.83),
        "proposed (paper)": (0.29, 0.93, 6.0, 0.85),
    },
    "outdoor-free": {  # trials 1–5 (speed RMSE, direction RMSE); 1–2 hover, 3–5 dynamic
        "Zimmerman 2022 (paper)": [(0.58, 8.7), (0.40, 6.9), (0.70, 11.8), (0.54, 13.1),
                                   (0.70, 13.5)],
        "Yu 2024 (paper)": [(0.35, 7.0), (0.27, 5.5), (0.50, 10.1), (0.44, 11.4),
                            (0.48, 7.9)],
        "proposed (paper)": [(0.28, 6.9), (0.23, 5.4), (0.46, 8.9), (0.42, 10.5),
                             (0.37, 7.1)],
    },
}
"""The paper's published figures, {scenario: {its row: figures}}, printed under the
benchmark's rows (RMSE in m/s and deg, as each scenario's comment says; the tunnel: per
level in m/s, (speed RMSE, direction RMSE)). The mapping of its experiments to the
scenarios: tools/bench_accuracy.py's docstring."""


@dataclasses.dataclass
class AirframeRun:
    """Everything measured on one airframe: per seed the rows' figures, σ coverage,
    vertical and low-wind errors ({row: {scenario: …}}), the trims ({row: {scenario:
    [record per seed]}}) and each seed's calibration (baseline maps, training points)."""

    airframe: str
    per_seed: list[dict]
    coverage: list[dict]
    vertical: list[dict]
    low_wind: list[dict]
    trims: dict
    calibrations: list[dict]
    poor_imu: list[dict] = dataclasses.field(default_factory=list)
    """Per seed the :data:`accuracy_flights.POOR_IMU` flights' low-wind errors ({row:
    {scenario: …}})."""
    poor_imu_coverage: list[dict] = dataclasses.field(default_factory=list)
    """Per seed their σ coverage ({:data:`accuracy_rows.SIGMA_ROW`: {scenario: …}})."""
    poor_imu_rows: list[dict] = dataclasses.field(default_factory=list)
    """Per seed their rows' figures ({row: {scenario: …}}), as ``per_seed``."""


def summarize(run: AirframeRun, scenarios: list[str], patterns: bool) -> tuple[dict, list[str]]:
    """The comparisons of one airframe (the JSON keys of the first airframe's report) and
    the lines that say them."""
    agg = aggregate(run.per_seed)
    per_seed = run.per_seed
    baselines = [map_from_dict(m).name for m in run.calibrations[0]["maps"]]
    lines = []
    beats = comparisons(agg, baselines, scenarios)
    losses = sorted(f"{k} vs {b}" for k, v in beats.items() for b, ok in v.items() if not ok)
    n_won = sum(all(v.values()) for v in beats.values())
    beyond = losses_beyond_noise(per_seed, beats, COMPARED_ROW)
    lines.append(f"{COMPARED_ROW} beats every baseline on {n_won} of {len(beats)} RMSE figures"
                 + (f"; loses: {', '.join(losses)}" if losses else "")
                 + (f" (beyond one standard error of the paired per-seed difference: "
                    f"{', '.join(beyond) or 'none'})" if losses else ""))
    losses_by_row = {row: sorted(f"{k} vs {b}" for k, v in
                                 comparisons(agg, baselines, scenarios, row).items()
                                 for b, ok in v.items() if not ok)
                     for row in (*WINDD_ROWS, *OFFSET_ROWS, LEVELS_CV_ROW) if row in agg}
    for row, lo in losses_by_row.items():
        if row != COMPARED_ROW:
            lines.append(f"({row}: loses {len(lo)})")
    trim_sc = [sc for sc in scenarios if sc in TRIM_WINDOWS_S]
    beats_t = comparisons(agg, [b + TRIM for b in baselines], trim_sc, COMPARED_ROW + TRIM)
    losses_t = sorted(f"{k} vs {b}" for k, v in beats_t.items() for b, ok in v.items() if not ok)
    beyond_t = losses_beyond_noise(per_seed, beats_t, COMPARED_ROW + TRIM)
    if beats_t:
        lines.append(f"with the still-air trim ({', '.join(trim_sc)}; every method trimmed): "
                     f"{COMPARED_ROW + TRIM} beats every trimmed baseline on "
                     f"{sum(all(v.values()) for v in beats_t.values())} of {len(beats_t)} "
                     f"RMSE figures" + (f"; loses: {', '.join(losses_t)}" if losses_t else "")
                     + (f" (beyond one standard error: {', '.join(beyond_t) or 'none'})"
                        if losses_t else ""))
    ratios = pattern_ratios(agg, scenarios, per_seed) if patterns else {}
    ratios_t = pattern_ratios(agg, trim_sc, per_seed, TRIM) if patterns else {}
    for rs, ref_row in ((ratios, REFERENCE_ROW), (ratios_t, REFERENCE_ROW + TRIM)):
        for row, r in rs.items():
            floor = (f"; beyond it only within one standard error over the seeds: "
                     f"{', '.join(r['noise_floor'])}" if r["noise_floor"] else "")
            lines.append(f"{row}: worst ratio to {ref_row} {r['worst_ratio']:.2f} "
                         f"({r['worst']}), allowed {r['allowed']:.2f}{floor}: "
                         f"{'within' if r['within'] else 'NOT within'}")
    deploy = deployment_ratios(ratios, ratios_t, trim_sc)
    for row, r in deploy.items():
        lines.append(f"{row}, trimmed where the flight starts in still air: worst ratio "
                     f"{r['worst_ratio']:.2f} ({r['worst']}), allowed {r['allowed']:.2f}: "
                     f"{'within' if r['within'] else 'NOT within'}")
    return {
        "training_points": [c["points"] for c in run.calibrations],
        "baseline_fits": dict(enumerate(c["maps"] for c in run.calibrations)),
        "windd_beats_baselines": beats, "windd_losses": losses,
        "windd_losses_beyond_noise": beyond, "windd_losses_by_row": losses_by_row,
        "pattern_ratios": ratios,
        "windd_beats_baselines_trimmed": beats_t, "windd_losses_trimmed": losses_t,
        "windd_losses_trimmed_beyond_noise": beyond_t,
        "pattern_ratios_trimmed": ratios_t, "pattern_ratios_deployment": deploy,
    }, lines


def _learning_ratios(per_seed: list[dict], scenarios: list[str]
                     ) -> tuple[dict[str, float], list[str]]:
    """Offset learning / still-air trim per figure of the flights that start in still air
    (:func:`offset_figures.learning_ratios`) and the figures above the allowed ratio by
    less than one standard error of their paired per-seed excess."""
    agg = aggregate(per_seed)
    trim_sc = [sc for sc in scenarios if sc in TRIM_WINDOWS_S]
    ratios = offset_figures.learning_ratios(agg.get(OFFSET_LEARNING_ROW, {}),
                                            agg.get(COMPARED_ROW + TRIM, {}), trim_sc,
                                            leaves, direction_undefined)
    noise = [k for k, r in ratios.items() if r > offset_figures.ALLOWED_RATIO
             and excess_within_se(per_seed, OFFSET_LEARNING_ROW, COMPARED_ROW + TRIM,
                                  k.split("/")[0], k.split("/")[1:],
                                  offset_figures.ALLOWED_RATIO)]
    return ratios, noise


OFFSET_KEYS = ("offset_learning_ratio", "offset_learning_worst", "offset_learning_noise_floor",
               "offset_learning_gain", "offset_learning_gain_vector",
               "offset_learning_gain_ceiling", "offset_learning_gain_ceiling_vector")
"""The JSON keys of :func:`_offset_figures` (each + its suffix), {airframe: …} in the JSON."""


def _offset_figures(per_seed: list[dict], low_wind: list[dict], scenarios: list[str],
                    suffix: str = "") -> dict:
    """The offset rows' figures of one set of flights (``per_seed``: rows' figures,
    ``low_wind``: low-wind errors, per seed): :data:`OFFSET_KEYS` and ``low_wind``, each
    name + ``suffix``."""
    low = offset_figures.pool(low_wind)
    ratios, noise = _learning_ratios(per_seed, scenarios)
    figs = {"offset_learning_ratio": ratios,
            "offset_learning_worst": offset_figures.worst(ratios),
            "offset_learning_noise_floor": noise, "low_wind": low}
    for row, name in ((OFFSET_LEARNING_ROW, "offset_learning_gain"),
                      (offset_ceiling.CEILING_ROW, "offset_learning_gain_ceiling")):
        figs[name] = offset_figures.learning_gains(low, row, COMPARED_ROW, "speed_rmse")
        figs[name + "_vector"] = offset_figures.learning_gains(low, row, COMPARED_ROW,
                                                               "vector_rmse")
    return {k + suffix: v for k, v in figs.items()}


def offset_and_sigma(run: AirframeRun, scenarios: list[str]) -> dict:
    """The issue-15 figures of one airframe: σ coverage of :data:`accuracy_rows.SIGMA_ROW`
    and of every windd row, the offset-learning ratios and gains, the low-wind errors
    behind them."""
    cov = aggregate(run.coverage)
    out: dict = {k: {sc: _mean_of(accuracy_tables.get(cov, SIGMA_ROW, sc, k))
                     for sc in scenarios} for k in COVERAGE_KEYS}
    out.update(sigma_cover_by_row=cov, vertical_by_row=aggregate(run.vertical),
               trims=run.trims)
    out.update(_offset_figures(run.per_seed, run.low_wind, scenarios))
    out.update(_offset_figures(run.poor_imu_rows, run.poor_imu, scenarios, "_poor_imu"))
    pcov = aggregate(run.poor_imu_coverage)
    out.update({f"{k}_poor_imu": {sc: _mean_of(accuracy_tables.get(pcov, SIGMA_ROW, sc, k))
                                  for sc in pcov.get(SIGMA_ROW, {})} for k in COVERAGE_KEYS})
    return out


def render_airframe(run: AirframeRun, scenarios: list[str], lines: list[str], extra: dict
                    ) -> str:
    """Every table of one airframe, with the comparison lines."""
    agg = aggregate(run.per_seed)
    baselines = [map_from_dict(m).name for m in run.calibrations[0]["maps"]]
    trimmed = [r for r in agg if r.endswith(TRIM)]
    methods = [*WINDD_ROWS, *OFFSET_ROWS,
               *(r for r in (LEVELS_CV_ROW, *PATTERN_ROWS) if r in agg), *baselines,
               *(r for r in trimmed if r.startswith("windd")),
               *(r for r in trimmed if not r.startswith("windd"))]
    windd = [m for m in methods if m.startswith("windd")]
    parts = [accuracy_tables.render(agg, methods, scenarios, PAPER, TUNNEL_LEVELS),
             "\n".join(lines),
             accuracy_tables.render_coverage(extra["sigma_cover_by_row"], windd, scenarios),
             accuracy_tables.render_vertical(extra["vertical_by_row"], windd, scenarios),
             accuracy_tables.render_offset(
                 extra["offset_learning_ratio"], extra["offset_learning_worst"],
                 extra["offset_learning_gain"], extra["offset_learning_gain_vector"],
                 extra["low_wind"], (OFFSET_LEARNING_ROW, COMPARED_ROW),
                 offset_figures.ALLOWED_RATIO, offset_figures.WANTED_GAIN,
                 offset_figures.LOW_WIND_M_S, extra["offset_learning_noise_floor"]),
             accuracy_tables.render_ceiling(extra["low_wind"],
                                            (offset_ceiling.CEILING_ROW, COMPARED_ROW)),
             accuracy_tables.render_poor_imu(
                 extra["low_wind_poor_imu"], (COMPARED_ROW, OFFSET_LEARNING_ROW,
                                               offset_ceiling.CEILING_ROW),
                 POOR_IMU_ACCEL_M_S2 * 1e3 / G0, offset_figures.LOW_WIND_M_S,
                 {k: extra[f"{k}_poor_imu"] for k in ("sigma_cover_1", "sigma_cover_2")},
                 extra["offset_learning_ratio_poor_imu"],
                 extra["offset_learning_noise_floor_poor_imu"], offset_figures.ALLOWED_RATIO),
             accuracy_tables.render_trims(run.trims)]
    return "\n\n".join(parts)


def _mean_of(x: object) -> float:
    """The mean of a ``[mean, sd]`` figure; NaN when missing."""
    return float(x[0]) if isinstance(x, list) and x and x[0] is not None else math.nan

