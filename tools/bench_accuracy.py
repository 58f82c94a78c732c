"""Accuracy benchmark against the paper's section V tables, on the simulated airframes.

    python tools/bench_accuracy.py [--seeds 5] [--quick] [--jobs 2] [--work DIR]
                                   [--airframes m300,light] [--scenarios A,B]

Per airframe (:data:`accuracy_flights.AIRFRAMES`: the M300-like vehicle first, then the
light 2.6 kg one, each with its own vehicle file, :data:`accuracy_flights.VEHICLES`) and
seed: fly the simulator's calibration scenarios, calibrate windd (``windd calibrate``, its
defaults) and the baselines (windd.baselines, on the same logs and truth), fly every
validation scenario of the paper — each opens with a 360° yaw turn
(``windd.sim.scenarios.ROTATION_HOVER_S``, ``ROTATION_END_S``) — and run windd (the
function behind ``windd replay``, :func:`windd.evaluation.replay.replay`, on the log read
once: scalar, vector and hybrid TPS, lag matching on and off) and the baselines side by
side on the same aligned ticks. Every flight draws its own sensor errors (seed, scenario,
flight): no validation flight shares its calibration flights' draws.

Also calibrates windd without a tunnel from the ``pattern-still-air`` (``--truth still``)
and ``pattern-steady-wind`` (``--truth unknown-steady``: the wind is not given) flights and
runs those models as extra rows (:data:`accuracy_rows.PATTERN_ROWS`), with each one's ratio
to the tunnel-calibrated vector TPS per RMSE figure (``pattern_ratios``), and from the
tunnel logs with ``windd calibrate --cv levels`` (:data:`accuracy_rows.LEVELS_CV_ROW`).

The force offset:

* **still-air trim** — on the flights that begin in still air
  (:data:`accuracy_flights.TRIM_WINDOWS_S`: the tunnel before it starts, the indoor
  flights' takeoff hover) every method also runs *trimmed* over that hover (windd:
  ``replay --bias-trim``; each baseline: :mod:`windd.baselines.trim`), as rows ending in
  ", still-air trim";
* **offset learning** — :data:`accuracy_rows.OFFSET_LEARNING_ROW`: the vehicle file with
  ``offset_learning: {enabled: true}`` (the in-flight offset filter), untrimmed;
* **rotation trim** — :data:`accuracy_rows.ROTATION_TRIM_ROW`: a trim over the opening
  360° turn (:data:`accuracy_flights.ROTATION_TRIM_S`), on every flight, in whatever wind
  blows.

Every row of a flight is scored on the same ticks: from
:data:`accuracy_scoring.TRIM_SETTLE_S` after the last mark's end
(:func:`accuracy_scoring.score_from_s`). JSON: ``offset_learning_ratio`` {airframe:
{figure: learning / still-air trimmed}} with ``offset_learning_worst`` (criterion ≤ 1.15)
and ``offset_learning_noise_floor`` {airframe: [the figures above 1.15 by less than one
standard error of their paired per-seed excess, as the pattern ratios' noise floor]},
``offset_learning_gain`` {airframe: {scenario: 1 − learning / untrimmed}} of the speed
RMSE at true wind ≤ 3 m/s in the outdoor hover and circle (``offset_learning_gain_vector``
the same of the wind vector; criterion ≥ 0.25) — see tools/offset_figures.py —,
``offset_learning_gain_ceiling`` (and ``…_vector``): the same gain of the untrimmed row
corrected by the constant offset fitted on the truth to those very ticks, an upper bound
on what any offset learning could give (tools/offset_ceiling.py),
each of these keys + ``_poor_imu`` (``offset_learning_gain_poor_imu``,
``offset_learning_ratio_poor_imu``, …): the same on every validation flight flown again
with a poorer IMU (:data:`accuracy_flights.POOR_IMU`), with windd's σ coverage on them
(``sigma_cover_1_poor_imu``, … {airframe: {scenario: share}}), and
``trims`` (what every trimmed row's mark gave: kind, accepted, offset or why refused).

σ coverage (tools/sigma_coverage.py): for windd's rows the share of ticks whose error
against the wind at the vehicle (truth.csv; the tunnel: its steady levels) lies within ±1σ
and ±2σ, horizontal (|e_h| ≤ k√2σ_h) and vertical (|e_z| ≤ kσ_v): ``sigma_cover_1``,
``sigma_cover_2``, ``sigma_cover_v_1``, ``sigma_cover_v_2`` {airframe: {scenario: share}}
for :data:`accuracy_rows.SIGMA_ROW` (windd as shipped), ``sigma_cover_by_row`` for every
windd row.

Prints, per airframe, one table per experiment — rows: windd scalar TPS, windd vector TPS,
windd vector without lag matching, windd hybrid TPS, the offset rows, the levels-CV row,
the pattern rows, each baseline, the trimmed rows, the paper's published rows — with mean ±
SD over the seeds, the coverage, offset and trims tables, then (last line) one JSON object.
Its top-level keys of before (``results``, ``windd_beats_baselines`` — per scenario and
metric, windd hybrid TPS against each baseline's RMSE —, ``windd_losses``,
``windd_losses_by_row``, ``windd_losses_beyond_noise``, ``pattern_ratios``, the trimmed
ones, ``training_points``, ``baseline_fits``) are the first airframe's (the M300);
``results_by_airframe`` and ``by_airframe`` hold every airframe's.

Mapping to the paper: tunnel-validation = its Table (0/1/5/9/10 m/s; 9–10 lie outside the
0–8 m/s calibration); outdoor-hover = Sec. V outdoor hover, against the 0.3 Hz anemometer
6 m away (as the paper) and against the wind at the vehicle; indoor-figure8 / -translation
= still-air figure-eight and fast translation (direction against 0° as the paper did);
outdoor-circle = circular flight; outdoor-free = extended free flights, compared with the
paper's dynamic trials 3–5 (its hover trials 1–2 are the outdoor-hover setting).

This file holds the command line, the job graph (:func:`build_graph`: fly, calibrate,
evaluate), the evaluation of one flight (:func:`evaluate`, :func:`evaluate_poor_imu`) and
the JSON line; the rest lies in tools/: accuracy_flights.py (what is flown, a flight read
back), accuracy_calibration.py (windd's models, the baselines' maps), accuracy_rows.py
(windd's rows, one row on a flight), accuracy_scoring.py (the figures of one flight),
accuracy_comparisons.py (the figures over the seeds and what is compared on them),
accuracy_report.py (one airframe's keys, lines and tables), with accuracy_metrics.py,
sigma_coverage.py, offset_figures.py, offset_ceiling.py and accuracy_tables.py.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

import offset_ceiling
import offset_figures
from accuracy_calibration import (
    calibrate_pattern,
    calibrate_windd,
    fit_baseline_maps,
    levels_model_path,
)
from accuracy_comparisons import aggregate
from accuracy_flights import (
    AIRFRAMES,
    CALIBRATION,
    CALIBRATION_QUICK,
    POOR_IMU,
    POOR_IMU_ACCEL_M_S2,
    QUICK_DURATION_S,
    ROOT,
    ROTATION_TRIM_S,
    SIM_SEED_OFFSET,
    TRIM_WINDOWS_S,
    VALIDATION,
    VEHICLES,
    airframe_dir,
    load_flight,
    mark_s,
    simulate,
    stated_imu_vehicle,
)
from accuracy_report import (
    OFFSET_KEYS,
    PAPER,
    AirframeRun,
    offset_and_sigma,
    render_airframe,
    summarize,
)
from accuracy_rows import (
    COMPARED_ROW,
    OFFSET_LEARNING_ROW,
    PATTERN_ROWS,
    SIGMA_ROW,
    TRIM,
    WINDD_ROWS,
    RowSpec,
    pattern_key,
    windd_estimates,
    windd_rows,
)
from accuracy_scoring import score, scored, sigma_figures, vertical_figures
from sigma_coverage import COVERAGE_KEYS
from task_graph import Graph

from windd.baselines import BaselineEstimator, Selection, map_from_dict
from windd.baselines.trim import TrimmedMap, baseline_trim
from windd.config import load_vehicle


# -- one flight's evaluation ---------------------------------------------------------------
def _trim_record(trims: list[dict]) -> dict | None:
    """The first trim record of a row (trims.json's, what its mark gave), its main fields."""
    keep = ("start_s", "end_s", "from_s", "accepted", "kind", "trim_n", "sd_n", "wind_n",
            "heading_range_deg", "reason")
    return {k: trims[0].get(k) for k in keep} if trims else None


def evaluate(vehicle_path: Path, model_path: Path, maps: list[dict], scenario: str, d: Path,
             work: Path, extra_models: dict[str, Path] | None = None) -> dict:
    """Every method on one validation flight: ``{"rows": {row: figures}, "coverage": {row:
    σ coverage}, "vertical": {row: vertical error}, "low_wind": {row: low-wind errors},
    "trims": {row: trim record}}`` (all but the first for windd's rows only).
    ``extra_models``: pattern row → model file."""
    models = {"tunnel": model_path, **{pattern_key(r): p for r, p in (extra_models or {}).items()}}
    levels = levels_model_path(model_path)
    if levels.exists():
        models["levels-cv"] = levels
    vehicle = load_vehicle(vehicle_path)
    f = load_flight(vehicle, d)
    work.mkdir(parents=True, exist_ok=True)
    out: dict = {"rows": {}, "coverage": {}, "vertical": {}, "low_wind": {}, "trims": {}}
    for spec in windd_rows(scenario, extra_models, levels.exists()):
        window = {"still-air": TRIM_WINDOWS_S, "rotation": ROTATION_TRIM_S}.get(
            spec.trim or "", {}).get(scenario)
        e = windd_estimates(vehicle_path, models[spec.model], f, spec, work,
                            mark_s(f, window) if window else None)
        out["rows"][spec.name] = score(scenario, f, e.wind, e.valid)
        out["coverage"][spec.name] = sigma_figures(scenario, f, e)
        out["vertical"][spec.name] = vertical_figures(scenario, f, e)
        if scenario in offset_figures.GAIN_SCENARIOS:
            out["low_wind"][spec.name] = offset_figures.low_wind_metrics(
                e.wind, f.wind_true, scored(scenario, f, e.wind, e.valid))
        if spec.trim:
            out["trims"][spec.name] = _trim_record(e.trims)
    if scenario in offset_figures.GAIN_SCENARIOS:
        out["low_wind"][offset_ceiling.CEILING_ROW] = offset_ceiling.low_wind_ceiling(
            vehicle_path, model_path, f, scenario, work)
    params = vehicle.estimator_params()
    for md in maps:
        est = BaselineEstimator(params, map_from_dict(md)).run(f.batch)
        out["rows"][est_name(md)] = score(scenario, f, est.wind_n, est.valid)
    window = TRIM_WINDOWS_S.get(scenario)
    if window is not None:
        mark = mark_s(f, window)
        for md in maps:
            base = BaselineEstimator(params, map_from_dict(md))
            trim = baseline_trim(base, f.batch, int(mark[0] * 1e6), int(mark[1] * 1e6))
            est = BaselineEstimator(params, TrimmedMap(base.map, tuple(trim))).run(f.batch)
            out["rows"][est_name(md) + TRIM] = score(scenario, f, est.wind_n, est.valid)
    return out


def evaluate_poor_imu(vehicle_path: Path, model_path: Path, scenario: str, d: Path,
                      work: Path) -> dict:
    """One :data:`POOR_IMU` flight, with the vehicle file of :func:`stated_imu_vehicle` and
    the airframe's own model: ``{"rows": {row: figures}}`` for :data:`COMPARED_ROW`
    (untrimmed), :data:`OFFSET_LEARNING_ROW` and, on the flights that start in still air,
    the compared row still-air trimmed; ``"low_wind"`` (the outdoor hover and circle: the
    first two and the hindsight ceiling), and ``"coverage"``: the σ coverage of
    :data:`SIGMA_ROW` (windd as shipped)."""
    work.mkdir(parents=True, exist_ok=True)
    vpath = stated_imu_vehicle(vehicle_path, work / "vehicle-poor-imu.yaml")
    f = load_flight(load_vehicle(vpath), d)
    form = WINDD_ROWS[COMPARED_ROW][0]
    specs = [RowSpec(COMPARED_ROW, "tunnel", form),
             RowSpec(OFFSET_LEARNING_ROW, "tunnel", form, learning=True)]
    window = TRIM_WINDOWS_S.get(scenario)
    if window is not None:
        specs.append(RowSpec(COMPARED_ROW + TRIM, "tunnel", form, trim="still-air"))
    rows, low, cov = {}, {}, {}
    gain = scenario in offset_figures.GAIN_SCENARIOS
    for spec in specs:
        e = windd_estimates(vpath, model_path, f, spec, work,
                            mark_s(f, window) if spec.trim and window else None)
        rows[spec.name] = score(scenario, f, e.wind, e.valid)
        if gain and not spec.trim:
            low[spec.name] = offset_figures.low_wind_metrics(
                e.wind, f.wind_true, scored(scenario, f, e.wind, e.valid))
        if spec.name == SIGMA_ROW:
            cov = sigma_figures(scenario, f, e)
    if gain:
        low[offset_ceiling.CEILING_ROW] = offset_ceiling.low_wind_ceiling(
            vpath, model_path, f, scenario, work)
    return {"rows": rows, "low_wind": low, "coverage": cov}


def evaluate_poor_imu_job(vehicle_path: Path, scenario: str, d: Path, work: Path,
                          model_key: tuple, needs: dict | None = None) -> dict:
    """:func:`evaluate_poor_imu` once the flight and the model (``model_key``) are done."""
    return evaluate_poor_imu(vehicle_path, (needs or {})[model_key], scenario, d, work)


def est_name(md: dict) -> str:
    """A baseline's row name, from its fitted map (``map.to_dict()``)."""
    return map_from_dict(md).name


# -- the jobs ------------------------------------------------------------------------------
def evaluate_job(vehicle_path: Path, scenario: str, d: Path, work: Path,
                 keys: dict[str, object], extra_models: dict[str, Path],
                 needs: dict | None = None) -> dict:
    """:func:`evaluate` once the flight and the calibrations (``keys``: "model",
    "baselines" → the jobs' keys in ``needs``) are done."""
    needs = needs or {}
    return evaluate(vehicle_path, needs[keys["model"]], needs[keys["baselines"]]["maps"],
                    scenario, d, work, extra_models)


def build_graph(work: Path, airframes: list[str], seeds: list[int], cal: tuple[str, ...],
                patterns: list[str], scenarios: list[str], quick: bool, sel: Selection,
                reuse_models: bool = False) -> Graph:
    """Flights, then calibrations, then evaluations, per airframe and seed (longest first
    within each stage; a job starts as soon as what it needs is done). ``reuse_models``:
    windd's models already in ``work`` are kept, not calibrated again."""
    from windd.sim.scenarios import SCENARIOS

    g = Graph()

    def seed_dir(af: str, seed: int) -> Path:
        return airframe_dir(work, af) / f"seed{seed}"

    def length(sc: str) -> float:
        return (QUICK_DURATION_S.get(sc) if quick else None) or SCENARIOS[sc].duration_s

    pattern_rows = {row: spec for row, spec in PATTERN_ROWS.items()
                    if set(spec[0]) <= set(patterns)}
    for af in airframes:
        for seed in seeds:
            for sc in dict.fromkeys((*cal, *patterns, *scenarios)):
                stage = 0 if sc in cal or sc in patterns else 2
                g.add(("fly", af, seed, sc), simulate, sc, seed + SIM_SEED_OFFSET.get(sc, 0),
                      seed_dir(af, seed) / sc, QUICK_DURATION_S.get(sc) if quick else None, af,
                      priority=stage - length(sc) / 1e5)
    for af in airframes:
        vpath = VEHICLES[af]
        for seed in seeds:
            sd = seed_dir(af, seed)
            dirs = [sd / sc for sc in cal]
            fly_cal = tuple(("fly", af, seed, sc) for sc in cal)
            g.add(("baselines", af, seed), fit_baseline_maps, vpath, dirs, sel, needs=fly_cal,
                  priority=1)
            g.add(("model", af, seed), calibrate_windd, vpath, dirs, sd / "model.npz", (),
                  reuse_models, needs=fly_cal, priority=1)
            g.add(("levels", af, seed), calibrate_windd, vpath, dirs,
                  levels_model_path(sd / "model.npz"), ("--cv", "levels"), reuse_models,
                  needs=fly_cal, priority=1)
            extra = {}
            for row, (scs, truth, _) in pattern_rows.items():
                extra[row] = sd / f"model-{pattern_key(row)}.npz"
                g.add(("pattern", af, seed, row), calibrate_pattern, vpath,
                      [sd / sc for sc in scs], truth, extra[row], reuse_models,
                      needs=tuple(("fly", af, seed, sc) for sc in scs), priority=1)
            for sc in scenarios:
                keys = {"model": ("model", af, seed), "baselines": ("baselines", af, seed)}
                g.add(("eval", af, seed, sc), evaluate_job, vpath, sc, sd / sc,
                      sd / f"eval-{sc}", keys, extra,
                      needs=(("fly", af, seed, sc), *keys.values(), ("levels", af, seed),
                             *(("pattern", af, seed, row) for row in extra)),
                      priority=3 - length(sc) / 1e5)
            for sc in scenarios:
                g.add(("fly", af, seed, POOR_IMU, sc), simulate, sc, seed,
                      sd / POOR_IMU / sc, QUICK_DURATION_S.get(sc) if quick else None, af,
                      POOR_IMU_ACCEL_M_S2, priority=2 - length(sc) / 1e5)
                g.add(("eval", af, seed, POOR_IMU, sc), evaluate_poor_imu_job, vpath, sc,
                      sd / POOR_IMU / sc, sd / f"eval-{POOR_IMU}-{sc}", ("model", af, seed),
                      needs=(("fly", af, seed, POOR_IMU, sc), ("model", af, seed)),
                      priority=3 - length(sc) / 1e5)
    return g


def collect(results: dict, airframe: str, seeds: list[int], scenarios: list[str]
            ) -> AirframeRun:
    """One airframe's :class:`AirframeRun` from the graph's results."""
    per_seed: list[dict] = [{} for _ in seeds]
    cov: list[dict] = [{} for _ in seeds]
    vert: list[dict] = [{} for _ in seeds]
    low: list[dict] = [{} for _ in seeds]
    trims: dict = {}
    for i, seed in enumerate(seeds):
        for sc in scenarios:
            r = results[("eval", airframe, seed, sc)]
            for part, sink in (("rows", per_seed), ("coverage", cov), ("vertical", vert),
                               ("low_wind", low)):
                for row, v in r[part].items():
                    sink[i].setdefault(row, {})[sc] = v
            for row, t in r["trims"].items():
                trims.setdefault(row, {}).setdefault(sc, []).append(t)
    poor: list[dict] = [{} for _ in seeds]
    poor_cov: list[dict] = [{} for _ in seeds]
    poor_rows: list[dict] = [{} for _ in seeds]
    for i, seed in enumerate(seeds):
        for sc in scenarios:
            r = results.get(("eval", airframe, seed, POOR_IMU, sc))
            if r is None:
                continue
            for part, sink in (("low_wind", poor), ("rows", poor_rows)):
                for row, v in r[part].items():
                    sink[i].setdefault(row, {})[sc] = v
            poor_cov[i].setdefault(SIGMA_ROW, {})[sc] = r["coverage"]
    cals = [results[("baselines", airframe, seed)] for seed in seeds]
    return AirframeRun(airframe, per_seed, cov, vert, low, trims, cals, poor, poor_cov,
                       poor_rows)


# -- main ----------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="number of seeds (0..N-1)")
    ap.add_argument("--quick", action="store_true",
                    help="short calibration sweep and shorter outdoor flights (a test)")
    ap.add_argument("--jobs", type=int, default=2, help="parallel workers")
    ap.add_argument("--work", help="working directory (kept; default a temporary one)")
    ap.add_argument("--airframes", default=",".join(AIRFRAMES),
                    help=f"comma-separated subset of {','.join(AIRFRAMES)} (default all; "
                         "reported in that order)")
    ap.add_argument("--scenarios", help="comma-separated subset of the validation scenarios")
    ap.add_argument("--no-patterns", action="store_true",
                    help="skip the calibrations without a tunnel (pattern rows; --quick "
                         "skips them too)")
    ap.add_argument("--only", choices=("fig8",),
                    help="fig8: only the public dynamic protocol (tools/bench_fig8.py: fan "
                         "figure eights, three airframes, 3 seeds unless --seeds)")
    ap.add_argument("--no-fig8", action="store_true",
                    help="skip the figure-eight protocol (its keys: tools/bench_fig8.py)")
    ap.add_argument("--reuse-models", action="store_true",
                    help="keep windd's models already in --work instead of calibrating "
                         "again: for a change that leaves the calibration alone (σ at run "
                         "time, scoring); stale models otherwise")
    args = ap.parse_args(argv)
    if args.only == "fig8":
        import bench_fig8

        return bench_fig8.main(["--seeds", str(min(args.seeds, 3) if args.seeds else 3),
                                "--jobs", str(args.jobs)]
                               + (["--work", str(Path(args.work) / "fig8")] if args.work
                                  else []))
    scenarios = args.scenarios.split(",") if args.scenarios else list(VALIDATION)
    unknown = set(scenarios) - set(VALIDATION)
    if unknown:
        ap.error(f"unknown scenarios {sorted(unknown)}; choose from {VALIDATION}")
    wanted = [a for a in args.airframes.split(",") if a]
    if not wanted or set(wanted) - set(AIRFRAMES):
        ap.error(f"unknown airframes {sorted(set(wanted) - set(AIRFRAMES))}; choose from "
                 f"{','.join(AIRFRAMES)}")
    airframes = [a for a in AIRFRAMES if a in wanted]
    from windd.cli import single_blas_thread

    single_blas_thread()
    started = time.perf_counter()
    tmp = None
    if args.work:
        work = Path(args.work)
        work.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="bench_accuracy_")
        work = Path(tmp.name)
    seeds = list(range(args.seeds))
    cal = CALIBRATION_QUICK if args.quick else CALIBRATION
    sel = Selection(window_s=30.0)  # one point per steady hold, as the paper (289 points)
    skip = args.no_patterns or args.quick  # the patterns are 35-min flights: not in a test
    patterns = sorted({sc for scs, _, _ in PATTERN_ROWS.values() for sc in scs}) if not skip \
        else []
    graph = build_graph(work, airframes, seeds, cal, patterns, scenarios, args.quick, sel,
                        args.reuse_models)
    results = graph.run(args.jobs)
    slow = sorted(graph.timings.items(), key=lambda kv: kv[1][0] - kv[1][1])[:8]
    print("slowest jobs (wall s): " + ", ".join(f"{'/'.join(map(str, k))} {b - a:.0f}"
                                                 for k, (a, b) in slow), file=sys.stderr)

    runs = {af: collect(results, af, seeds, scenarios) for af in airframes}
    summaries, extras, texts = {}, {}, []
    for af, run in runs.items():
        summaries[af], lines = summarize(run, scenarios, bool(patterns))
        extras[af] = offset_and_sigma(run, scenarios)
        texts.append(f"=== airframe {af} ({VEHICLES[af].relative_to(ROOT)}): {len(seeds)} "
                     f"seed(s), {'quick' if args.quick else 'full'}; calibration "
                     f"{', '.join(cal)}; mean ± SD over seeds ===\n\n"
                     + render_airframe(run, scenarios, lines, extras[af]))
    print("windd accuracy benchmark: airframes " + ", ".join(airframes) + "\n")
    print("\n\n".join(texts))
    fig8: dict = {}
    if not (args.quick or args.no_fig8):
        import bench_fig8

        fig8 = bench_fig8.run(seeds=min(len(seeds), 3), jobs=args.jobs, work=work / "fig8")
        print(bench_fig8.render(fig8["results"]))
    first = airframes[0]
    per_af = {k: {af: extras[af][k] for af in airframes} for k in (
        *COVERAGE_KEYS, *OFFSET_KEYS,
        *(f"{k}_poor_imu" for k in (*COVERAGE_KEYS, *OFFSET_KEYS)))}
    elapsed = time.perf_counter() - started
    print(f"\n(ran {elapsed:.0f} s)")
    print(json.dumps(_clean({
        **{k: v for k, v in fig8.items() if k.startswith("fig8_")},
        "seeds": seeds, "quick": args.quick, "scenarios": scenarios, "calibration": list(cal),
        "airframes": airframes, "primary_airframe": first,
        "windd_path": "cli: windd calibrate (windd.cli.main), windd replay's function "
                      "(windd.evaluation.replay.replay)",
        "results": aggregate(runs[first].per_seed), "paper": PAPER,
        **summaries[first],
        **per_af,
        "sigma_cover_by_row": {af: extras[af]["sigma_cover_by_row"] for af in airframes},
        "vertical_by_row": {af: extras[af]["vertical_by_row"] for af in airframes},
        "low_wind": {af: extras[af]["low_wind"] for af in airframes},
        "trims": {af: extras[af]["trims"] for af in airframes},
        "results_by_airframe": {af: aggregate(runs[af].per_seed) for af in airframes},
        "by_airframe": summaries,
        "elapsed_s": elapsed,
    })))
    if tmp is not None:
        tmp.cleanup()
    return 0


def _clean(o: object) -> object:
    """JSON-safe copy: tuples → lists, NaN/inf → null, dict keys → str."""
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_clean(v) for v in o]
    if isinstance(o, float | np.floating):
        return float(o) if math.isfinite(float(o)) else None
    if isinstance(o, np.integer | np.bool_):
        return o.item()
    return o


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    sys.exit(main())
