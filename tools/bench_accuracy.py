"""Accuracy benchmark against the paper's section V tables, on the simulated vehicle.

    python tools/bench_accuracy.py [--seeds 5] [--quick] [--jobs 2] [--work DIR]

Per seed: fly the simulator's calibration scenarios (``windd sim``), calibrate windd
(``windd calibrate``) and the baselines (windd.baselines, on the same logs and truth), fly
every validation scenario of the paper and run windd (``windd replay``, scalar and vector
TPS, lag matching on and off) and the baselines side by side on the same aligned ticks.
Also calibrates windd without a tunnel from the ``pattern-still-air`` (``--truth still``) and
``pattern-steady-wind`` (``--truth unknown-steady``: the wind is not given) flights and runs
those models as extra rows (:data:`PATTERN_ROWS`), with each one's ratio to the
tunnel-calibrated vector TPS per RMSE figure (``pattern_ratios`` in the JSON), and from the
tunnel logs with ``windd calibrate --cv levels`` (:data:`LEVELS_CV_ROW`).
On the flights that begin with a still-air hover (:data:`TRIM_WINDOWS_S`: the tunnel
before it starts, the indoor flights' takeoff hover) every method also runs *trimmed* — the
operator's bias trim over that hover: ``windd replay --bias-trim`` for windd's rows,
:mod:`windd.baselines.trim` for each baseline — as rows ending in ", still-air trim";
``windd_beats_baselines_trimmed`` holds the trimmed hybrid against the trimmed baselines,
``pattern_ratios_trimmed`` the trimmed pattern rows against the trimmed reference, and
``pattern_ratios_deployment`` the pattern rows as an operator would fly them (trimmed where
the flight starts in still air, untrimmed outdoors).
Prints one table per experiment — rows: windd scalar TPS, windd vector TPS, windd vector
without lag matching, windd hybrid TPS, the levels-CV row, the pattern rows, each
baseline, the paper's
published rows — with mean ± SD over the seeds, then (last line) one JSON object with every
figure, the paper's numbers and
``windd_beats_baselines`` (per scenario and metric, windd hybrid TPS — :data:`COMPARED_ROW`
— against each baseline's RMSE; ``windd_losses_by_row`` for every windd row;
``windd_losses_beyond_noise`` the losses beyond one standard error of the paired per-seed
difference).

While ``windd calibrate`` / ``windd replay`` are not installed (another branch builds
them), the same steps run in-process on the core (fit_wind_model on the window-averaged
training points; WindEstimator.run_batch) and the JSON says ``"windd_path": "in-process"``.

Mapping to the paper: tunnel-validation = its Table (0/1/5/9/10 m/s; 9–10 lie outside the
0–8 m/s calibration); outdoor-hover = Sec. V outdoor hover, against the 0.3 Hz anemometer
6 m away (as the paper) and against the wind at the vehicle; indoor-figure8 / -translation
= still-air figure-eight and fast translation (direction against 0° as the paper did);
outdoor-circle = circular flight; outdoor-free = extended free flights, compared with the
paper's dynamic trials 3–5 (its hover trials 1–2 are the outdoor-hover setting).
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib.util
import json
import math
import os
import subprocess
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from accuracy_metrics import horizontal_metrics, interp_rows, steady_levels, vertical_rmse
from bench_common import Children, die_with_parent

from windd.baselines import (
    BaselineEstimator,
    Selection,
    TrainingSet,
    fit_baselines,
    map_from_dict,
    training_set,
)
from windd.baselines.trim import TrimmedMap, baseline_trim
from windd.config import VehicleConfig, load_vehicle
from windd.core.alignment import align_batch, tick_times
from windd.core.estimator import WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.core.telemetry import SampleBatch
from windd.core.wind_model import CalibrationTable
from windd.logs import read_log
from windd.model_file import load_model, save_model

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "configs" / "vehicles" / "sim-m300.yaml"
CALIBRATION = ("tunnel-sweep", "vertical-sweep")
CALIBRATION_QUICK = ("tunnel-sweep-short", "vertical-sweep")
VALIDATION = ("tunnel-validation", "outdoor-hover", "indoor-figure8", "indoor-translation",
              "outdoor-circle", "outdoor-free")
QUICK_DURATION_S = {"outdoor-hover": 120.0, "outdoor-circle": 90.0, "outdoor-free": 120.0}
TUNNEL_LEVELS = (0.0, 1.0, 5.0, 9.0, 10.0)
TUNNEL_FROM_DEG = 180.0  # the tunnel blows towards north: from the south
SKIP_S = 5.0             # estimates in the first seconds of a log are not scored
TRIM_WINDOWS_S = {"tunnel-validation": (3.0, 19.0), "indoor-figure8": (3.0, 19.0),
                  "indoor-translation": (3.0, 19.0)}
"""Validation flights that begin with a still-air hover (the tunnel off; indoors: the
simulator's TAKEOFF_HOVER_S) and the mark of it (s after the log's first tick) the trimmed
rows use: ``windd replay --bias-trim`` for windd, :mod:`windd.baselines.trim` for the
baselines — the same information for every method."""
TRIM_SETTLE_S = 5.0
"""On a flight with a trim window every row, trimmed or not, is scored from this long after
the mark's end (the same ticks for all; the filters have forgotten the switch)."""
TRIM = ", still-air trim"
"""Suffix of a trimmed row's name."""
WINDD_ROWS = {           # row name → (form, lag matching)
    "windd scalar TPS": ("scalar", True),
    "windd vector TPS": ("vector", True),
    "windd vector TPS, no lag matching": ("vector", False),
    "windd hybrid TPS": ("hybrid", True),
}
LEVELS_CV_ROW = "windd hybrid TPS, λ by leave-one-level-out CV"
"""The compared row calibrated with ``windd calibrate --cv levels`` (same logs): λ of the
TPS chosen leaving one speed level out, which sees each level's share of the calibration
flight's force drift as error instead of structure."""
TRIMMED_WINDD_ROWS = {   # row → (form, which model: "tunnel" or a pattern scenario)
    "windd hybrid TPS" + TRIM: ("hybrid", "tunnel"),
    "windd vector TPS" + TRIM: ("vector", "tunnel"),
}
REFERENCE_ROW = "windd vector TPS"
"""The tunnel-calibrated row the pattern rows (also vector TPS) are measured against."""
COMPARED_ROW = "windd hybrid TPS"
"""The row held against the baselines (``windd_beats_baselines``, ``windd_losses``): the
hybrid form (speed of the vector TPS, direction from the force with the zero-airspeed offset
removed and the airframe's k ≥ 2 angular correction; windd.core.direction), which does not
carry the calibration flight's own heading error and force-offset drift into other flights.
``windd_losses_by_row`` gives every windd row's losses."""
PATTERN_ROWS = {   # row name → (calibration scenarios, truth, allowed ratio to REFERENCE_ROW)
    "windd vector TPS, still-air pattern": (("pattern-still-air",), "still", 1.10),
    "windd vector TPS, steady-wind pattern (wind unknown)":
        (("pattern-steady-wind",), "unknown-steady", 1.20),
    "windd vector TPS, steady-wind pattern + fast pass (wind unknown)":
        (("pattern-steady-wind", "pattern-steady-wind-fast"), "unknown-steady", 1.20),
}
"""Calibrations without a wind tunnel (issue 8): the plan of ``windd plan-calibration`` flown
in still air (truth ``still``) and in a 4 m/s turbulent wind the calibrator is not told
(``--truth unknown-steady``); each must score within its ratio of the tunnel-calibrated
reference row on every RMSE figure (direction in still air excepted), or beyond it by less
than one standard error over the seeds (:func:`pattern_ratios`). The third row adds a second
flight of the fast legs only (``pattern-steady-wind-fast``, flown with another seed: another
flight's wind, turbulence and sensor offsets), the remedy ``windd calibrate``'s turbulence
warning suggests."""
SIM_SEED_OFFSET = {"pattern-steady-wind-fast": 1000}
"""Scenarios flown with seed + this: a separate flight, not the same draw as the others."""


def pattern_key(row: str) -> str:
    """The name of a pattern row's model (``model-KEY.npz``, trim work ``trim-KEY``)."""
    return "+".join(PATTERN_ROWS[row][0])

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


# -- running the CLI -----------------------------------------------------------------------
CHILDREN = Children()
"""Every ``windd`` subprocess: killed with the benchmark (SIGTERM/SIGINT), never orphaned."""


def _windd(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return CHILDREN.run([sys.executable, "-m", "windd", *args], env=env)


def _have(command: str) -> bool:
    return importlib.util.find_spec(f"windd.commands.{command}") is not None


def simulate(scenario: str, seed: int, out: Path, duration: float | None) -> Path:
    """``windd sim`` one scenario into ``out`` (reused when already there)."""
    if (out / "truth.csv").exists() and (out / "flight.tlog").exists():
        return out
    args = ["sim", scenario, "--out", str(out), "--seed", str(seed)]
    if duration is not None:
        args += ["--duration", str(duration)]
    r = _windd(*args)
    if r.returncode != 0:
        raise RuntimeError(f"windd sim {scenario} failed ({r.returncode}): {r.stderr[-800:]}")
    return out


# -- inputs --------------------------------------------------------------------------------
@dataclasses.dataclass
class Flight:
    """One simulated log, aligned, with its truth on the ticks."""

    batch: SampleBatch
    t_s: np.ndarray
    wind_true: np.ndarray
    anemometer: np.ndarray | None  # (M, 3): time_s, wind_n, wind_e


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open() as fh:
        head = fh.readline().strip().split(",")
    return head, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def load_flight(vehicle: VehicleConfig, d: Path) -> Flight:
    log = read_log(d / "flight.tlog", vehicle.thrust.source, rotors=vehicle.rotors)
    ticks = tick_times(log, vehicle.filter.rate_hz)
    batch = align_batch(log, ticks)
    head, tr = _csv(d / "truth.csv")
    t_s = ticks / 1e6
    cols = [head.index(c) for c in ("wind_n", "wind_e", "wind_d")]
    wind = interp_rows(tr[:, 0], tr[:, cols], t_s)
    anemo = None
    if (d / "anemometer.csv").exists():
        ah, an = _csv(d / "anemometer.csv")
        anemo = an[:, [0, ah.index("wind_n"), ah.index("wind_e")]]
    return Flight(batch, t_s, wind, anemo)


# -- calibration ---------------------------------------------------------------------------
def calibrate(vehicle_path: Path, dirs: list[Path], model_path: Path, sel: Selection
              ) -> dict:
    """windd's model (CLI, else in-process) and the baselines' maps, from the same logs."""
    vehicle = load_vehicle(vehicle_path)
    params = vehicle.estimator_params()
    sets = []
    for d in dirs:
        f = load_flight(vehicle, d)
        ar_true = f.wind_true - np.asarray(f.batch.vel_n, float)
        sets.append(training_set(params, f.batch, ar_true, sel))
    ts = TrainingSet.concat(sets)
    maps = fit_baselines(ts)
    if _have("calibrate"):
        args = ["calibrate", "--vehicle", str(vehicle_path)]
        for d in dirs:
            args += ["--log", str(d / "flight.tlog"), "--truth", str(d / "truth.csv")]
        for out, extra in ((model_path, []), (levels_model_path(model_path), ["--cv", "levels"])):
            r = _windd(*args, *extra, "--out", str(out))
            if r.returncode != 0:
                raise RuntimeError(f"windd calibrate failed ({r.returncode}): "
                                   f"{r.stderr[-800:]}")
        path = "cli"
    else:
        table = CalibrationTable(ts.force_c, ts.ar_c)
        save_model(fit_wind_model(table, vehicle.name, form="vector",
                                  horizontal_input=vehicle.observer.horizontal_input), model_path)
        path = "in-process"
    return {"maps": [m.to_dict() for m in maps], "windd_path": path, "points": len(ts)}


def levels_model_path(model_path: Path) -> Path:
    """Where :func:`calibrate` writes the ``--cv levels`` model beside ``model_path``."""
    return model_path.with_name(model_path.stem + "-levels-cv.npz")


# -- evaluation ----------------------------------------------------------------------------
def _variant_vehicle(base: Path, form: str, lag: bool, out: Path) -> Path:
    text = base.read_text()
    text += f"\nfilter:\n  form: {form}\n  lag_matching: {'true' if lag else 'false'}\n"
    out.write_text(text)
    return out


def _windd_estimates(vehicle_path: Path, model_path: Path, d: Path, f: Flight, form: str,
                     lag: bool, work: Path, trim_s: tuple[float, float] | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """windd's wind (N, 3) and validity (N,) on the flight's ticks; ``trim_s``: a still-air
    mark (s, log time base) for ``windd replay --bias-trim``."""
    vpath = _variant_vehicle(vehicle_path, form, lag, work / f"vehicle-{form}-{int(lag)}.yaml")
    if _have("replay"):
        out = work / f"replay-{form}-{int(lag)}{'-trim' if trim_s else ''}"
        extra = ["--bias-trim", f"{trim_s[0]:.3f}:{trim_s[1]:.3f}"] if trim_s else []
        r = _windd("replay", "--vehicle", str(vpath), "--model", str(model_path), "--log",
                   str(d / "flight.tlog"), "--out", str(out), "--no-plots", *extra)
        if r.returncode != 0:
            raise RuntimeError(f"windd replay failed ({r.returncode}): {r.stderr[-800:]}")
        head, e = _csv(out / "estimates.csv")
        t = e[:, head.index("time_s")]
        w = e[:, [head.index(c) for c in ("wind_n", "wind_e", "wind_d")]]
        valid = e[:, head.index("valid")] > 0.5
        i = np.clip(np.searchsorted(t, f.t_s - 1e-4), 0, len(t) - 1)
        same = np.abs(t[i] - f.t_s) < 1e-3
        return np.where(same[:, None], w[i], np.nan), valid[i] & same
    if trim_s:
        raise RuntimeError("a trimmed row needs windd replay")
    vehicle = load_vehicle(vpath)
    est = WindEstimator(vehicle.estimator_params(), load_model(model_path, vehicle.name))
    out_b = est.run_batch(f.batch)
    return out_b.wind_n, out_b.valid


def score_from_s(scenario: str) -> float:
    """Seconds after a flight's first tick from which it is scored."""
    w = TRIM_WINDOWS_S.get(scenario)
    return w[1] + TRIM_SETTLE_S if w else SKIP_S


def score(scenario: str, f: Flight, wind: np.ndarray, valid: np.ndarray) -> dict:
    """The paper's figures for one scenario and method."""
    sel = (valid & np.isfinite(wind[:, :2]).all(axis=1)
           & (f.t_s >= f.t_s[0] + score_from_s(scenario)))
    res: dict = {}
    if scenario == "tunnel-validation":
        speed = np.hypot(f.wind_true[:, 0], f.wind_true[:, 1])
        for v, mask in steady_levels(f.t_s, speed, TUNNEL_LEVELS, settle_s=8.0).items():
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


def calibrate_pattern(vehicle_path: Path, dirs: list[Path], truth: str, model_path: Path
                      ) -> Path:
    """``windd calibrate`` from pattern flights with ``truth`` for each ("still" or
    "unknown-steady[:S]": the simulator's truth.csv is not given to it)."""
    logs = [a for d in dirs for a in ("--log", str(d / "flight.tlog"), "--truth", truth)]
    r = _windd("calibrate", "--vehicle", str(vehicle_path), *logs, "--out", str(model_path))
    if r.returncode != 0:
        raise RuntimeError(f"windd calibrate --truth {truth} failed ({r.returncode}): "
                           f"{r.stderr[-800:]}")
    return model_path


def evaluate(vehicle_path: Path, model_path: Path, maps: list[dict], scenario: str, d: Path,
             work: Path, extra_models: dict[str, Path] | None = None) -> dict:
    """Every method's figures on one validation flight; ``extra_models``: row → model file,
    run as windd vector TPS with lag matching. On a flight with a trim window
    (:data:`TRIM_WINDOWS_S`) also the trimmed rows: windd's and each baseline's."""
    pattern_models = {pattern_key(row): p for row, p in (extra_models or {}).items()}
    vehicle = load_vehicle(vehicle_path)
    f = load_flight(vehicle, d)
    work.mkdir(parents=True, exist_ok=True)
    out = {}
    for row, (form, lag) in WINDD_ROWS.items():
        w, v = _windd_estimates(vehicle_path, model_path, d, f, form, lag, work)
        out[row] = score(scenario, f, w, v)
    for k, (row, mpath) in enumerate((extra_models or {}).items()):
        sub = work / f"pattern{k}"
        sub.mkdir(exist_ok=True)
        w, v = _windd_estimates(vehicle_path, mpath, d, f, "vector", True, sub)
        out[row] = score(scenario, f, w, v)
    levels = levels_model_path(model_path)
    if levels.exists():
        sub = work / "levels-cv"
        sub.mkdir(exist_ok=True)
        w, v = _windd_estimates(vehicle_path, levels, d, f, "hybrid", True, sub)
        out[LEVELS_CV_ROW] = score(scenario, f, w, v)
    params = vehicle.estimator_params()
    for md in maps:
        est = BaselineEstimator(params, map_from_dict(md)).run(f.batch)
        out[est_name(md)] = score(scenario, f, est.wind_n, est.valid)
    window = TRIM_WINDOWS_S.get(scenario)
    if window is None:
        return out
    t0 = f.t_s[0]
    mark = (t0 + window[0], t0 + window[1])
    models = {"tunnel": model_path, **pattern_models}
    if levels.exists():
        models["levels-cv"] = levels
    for row, (form, which) in trimmed_windd_rows(extra_models, levels.exists()).items():
        sub = work / f"trim-{which}"
        sub.mkdir(exist_ok=True)
        w, v = _windd_estimates(vehicle_path, models[which], d, f, form, True, sub, mark)
        out[row] = score(scenario, f, w, v)
    for md in maps:
        base = BaselineEstimator(params, map_from_dict(md))
        trim = baseline_trim(base, f.batch, int(mark[0] * 1e6), int(mark[1] * 1e6))
        est = BaselineEstimator(params, TrimmedMap(base.map, tuple(trim))).run(f.batch)
        out[est_name(md) + TRIM] = score(scenario, f, est.wind_n, est.valid)
    return out


def trimmed_windd_rows(extra_models: dict[str, Path] | None, levels_cv: bool = False
                       ) -> dict[str, tuple[str, str]]:
    """The trimmed windd rows: :data:`TRIMMED_WINDD_ROWS`, the levels-CV row when its model
    exists and each pattern row given."""
    rows = dict(TRIMMED_WINDD_ROWS)
    if levels_cv:
        rows[LEVELS_CV_ROW + TRIM] = ("hybrid", "levels-cv")
    for row in extra_models or {}:
        rows[row + TRIM] = ("vector", pattern_key(row))
    return rows


def est_name(md: dict) -> str:
    return map_from_dict(md).name


# -- aggregation and printing --------------------------------------------------------------
def _leaves(d: dict, prefix: tuple = ()) -> dict[tuple, float]:
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_leaves(v, (*prefix, k)))
        else:
            out[(*prefix, k)] = v
    return out


def aggregate(per_seed: list[dict]) -> dict:
    """{method: {scenario: ... {metric: [mean, sd]}}} over seeds (NaN-aware)."""
    keys: dict[tuple, list[float]] = {}
    for r in per_seed:
        for k, v in _leaves(r).items():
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


def _fmt(x: list[float] | None, nd: int = 2) -> str:
    if x is None or not math.isfinite(x[0]):
        return "—"
    return f"{x[0]:.{nd}f}±{x[1]:.{nd}f}"


def _pfmt(x: float | None, nd: int = 2) -> str:
    return "—" if x is None else f"{x:.{nd}f}"


def _table(title: str, header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    lines = [title, "  " + "  ".join(h.ljust(w) if i == 0 else h.rjust(w)
                                     for i, (h, w) in enumerate(zip(header, widths,
                                                                    strict=True)))]
    lines.append("  " + "  ".join("-" * w for w in widths))
    for r in rows:
        lines.append("  " + "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                      for i, (c, w) in enumerate(zip(r, widths, strict=True))))
    return "\n".join(lines)


def render(agg: dict, all_methods: list[str], scenarios: list[str]) -> str:
    """The tables; each lists the rows that have figures for its scenario."""
    out = []
    g = lambda m, *ks: _get(agg, m, *ks)  # noqa: E731

    def rows_for(sc: str) -> list[str]:
        return [m for m in all_methods if g(m, sc) is not None]

    methods = rows_for("tunnel-validation")
    if "tunnel-validation" in scenarios:
        hdr = ["method"] + [f"{v:g} m/s {q}" for v in TUNNEL_LEVELS for q in ("v", "θ°")]
        rows = [[m] + [_fmt(g(m, "tunnel-validation", f"{v:g}", k), nd)
                       for v in TUNNEL_LEVELS
                       for k, nd in (("speed_rmse", 2), ("dir_rmse", 1))] for m in methods]
        rows += [[p] + [_pfmt(vals[f"{v:g}"][i], nd) for v in TUNNEL_LEVELS
                        for i, nd in ((0, 2), (1, 1))]
                 for p, vals in PAPER["tunnel-validation"].items()]
        out.append(_table("Wind tunnel validation: RMSE of speed (m/s) and direction (deg)",
                          hdr, rows))
    for sc, title in (("outdoor-hover", "Outdoor hover"), ("outdoor-circle", "Outdoor circle")):
        if sc not in scenarios:
            continue
        hdr = ["method", "anem v RMSE", "r", "anem θ RMSE", "r", "vehicle v RMSE", "r",
               "vehicle θ RMSE", "r"]
        rows = []
        for m in rows_for(sc):
            row = [m]
            for ref in ("anemometer", "vehicle"):
                for k, nd in (("speed_rmse", 2), ("speed_r", 2), ("dir_rmse", 1),
                              ("dir_r", 2)):
                    row.append(_fmt(g(m, sc, ref, k), nd))
            rows.append(row)
        rows += [[p, _pfmt(v[0]), _pfmt(v[1]), _pfmt(v[2], 1), _pfmt(v[3]), "", "", "", ""]
                 for p, v in PAPER[sc].items()]
        out.append(_table(f"{title}: RMSE (m/s, deg) and Pearson r, against the anemometer "
                          "(as the paper) and the wind at the vehicle", hdr, rows))
    for sc, title in (("indoor-figure8", "Indoor figure-eight (still air)"),
                      ("indoor-translation", "Indoor fast translation (still air)")):
        if sc not in scenarios:
            continue
        hdr = ["method", "horizontal RMSE", "direction RMSE", "vertical RMSE"]
        rows = [[m, _fmt(g(m, sc, "speed_rmse")), _fmt(g(m, sc, "dir_rmse"), 1),
                 _fmt(g(m, sc, "vert_rmse"))] for m in rows_for(sc)]
        rows += [[p, _pfmt(v[0]), _pfmt(v[1], 1), _pfmt(v[2])] for p, v in PAPER[sc].items()]
        out.append(_table(f"{title}: RMSE (m/s, deg)", hdr, rows))
    if "outdoor-free" in scenarios:
        hdr = ["method", "anem v RMSE", "anem θ RMSE", "vehicle v RMSE", "vehicle θ RMSE"]
        rows = [[m, _fmt(g(m, "outdoor-free", "anemometer", "speed_rmse")),
                 _fmt(g(m, "outdoor-free", "anemometer", "dir_rmse"), 1),
                 _fmt(g(m, "outdoor-free", "vehicle", "speed_rmse")),
                 _fmt(g(m, "outdoor-free", "vehicle", "dir_rmse"), 1)]
                for m in rows_for("outdoor-free")]
        for p, trials in PAPER["outdoor-free"].items():
            dyn = np.array(trials[2:])
            rows.append([f"{p}, trials 3-5", f"{dyn[:, 0].mean():.2f}±{dyn[:, 0].std(ddof=1):.2f}",
                         f"{dyn[:, 1].mean():.1f}±{dyn[:, 1].std(ddof=1):.1f}", "", ""])
        out.append(_table("Outdoor extended free flight (dynamic): RMSE (m/s, deg)", hdr, rows))
    return "\n\n".join(out)


def _get(agg: dict, *keys: str) -> list[float] | None:
    node = agg
    for k in keys:
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node  # type: ignore[return-value]


STILL_AIR = ("indoor-figure8", "indoor-translation", "tunnel-validation/0")
"""Where the true wind is zero: a direction error has no meaning there (any estimate of a
calm has a random direction), so direction is left out of the comparison."""


def _undefined(key: str) -> bool:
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
    ``suffix`` (:data:`TRIM`): the trimmed pattern rows against the trimmed reference."""
    out: dict = {}
    ref_row = REFERENCE_ROW + suffix
    ref = agg.get(ref_row, {})
    for base_row, (_, _, allowed) in PATTERN_ROWS.items():
        row = base_row + suffix
        ratios, floor = {}, []
        for (sc, *path), val in _leaves(agg.get(row, {})).items():
            if sc not in scenarios or not path or not path[-1].endswith("rmse"):
                continue
            mine = _get(ref, sc, *path)
            key = "/".join([sc, *path])
            if (mine is None or not isinstance(val, list) or _undefined(key)
                    or not math.isfinite(val[0]) or not math.isfinite(mine[0])):
                continue
            ratios[key] = val[0] / mine[0] if mine[0] > 0 else math.inf
            if ratios[key] > allowed and _excess_within_se(per_seed, row, ref_row, sc, path,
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


def _excess_within_se(per_seed: list[dict] | None, row: str, ref_row: str, sc: str,
                      path: list[str], allowed: float) -> bool:
    """mean(d) ≤ SD(d)/√n for d_s = row_s − allowed × ref_s (see :func:`pattern_ratios`);
    False without per-seed results or with fewer than 2 seeds that have both."""
    if not per_seed:
        return False
    d = []
    for r in per_seed:
        a, b = _get(r.get(row, {}), sc, *path), _get(r.get(ref_row, {}), sc, *path)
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
    """Per scenario and RMSE metric: does windd's ``row`` (default :data:`COMPARED_ROW`)
    beat each baseline (mean)? Direction in still air is not compared (see
    :data:`STILL_AIR`)."""
    out: dict = {}
    ref = agg.get(row, {})
    for b in baselines:
        for (sc, *path), val in _leaves(agg.get(b, {})).items():
            if sc not in scenarios or not path or not path[-1].endswith("rmse"):
                continue
            if not isinstance(val, list):
                continue
            mine = _get(ref, sc, *path)
            if mine is None or not math.isfinite(val[0]) or not math.isfinite(mine[0]):
                continue
            key = "/".join([sc, *path])
            if not _undefined(key):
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
            if not ok and not _excess_within_se(per_seed, row, b, sc, path, 1.0):
                out.append(f"{key} vs {b}")
    return sorted(out)


# -- main ----------------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5, help="number of seeds (0..N-1)")
    ap.add_argument("--quick", action="store_true",
                    help="short calibration sweep and shorter outdoor flights (a test)")
    ap.add_argument("--jobs", type=int, default=2, help="parallel workers")
    ap.add_argument("--work", help="working directory (kept; default a temporary one)")
    ap.add_argument("--scenarios", help="comma-separated subset of the validation scenarios")
    ap.add_argument("--no-patterns", action="store_true",
                    help="skip the calibrations without a tunnel (pattern rows; --quick "
                         "skips them too)")
    ap.add_argument("--only", choices=("fig8",),
                    help="fig8: only the public dynamic protocol (tools/bench_fig8.py: fan "
                         "figure eights, three airframes, 3 seeds unless --seeds)")
    ap.add_argument("--no-fig8", action="store_true",
                    help="skip the figure-eight protocol (its keys: tools/bench_fig8.py)")
    args = ap.parse_args(argv)
    CHILDREN.install()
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

    def sim_dir(seed: int, sc: str) -> Path:
        return work / f"seed{seed}" / sc

    # 1. fly everything (subprocesses; longest first)
    from windd.sim.scenarios import SCENARIOS

    skip = args.no_patterns or args.quick  # the patterns are 35-min flights: not in a test
    patterns = sorted({sc for scs, _, _ in PATTERN_ROWS.values() for sc in scs}) if not skip \
        else []
    tasks = [(seed, sc) for seed in seeds for sc in (*cal, *patterns, *scenarios)]
    dur = {sc: (QUICK_DURATION_S.get(sc) if args.quick else None) for _, sc in tasks}
    tasks.sort(key=lambda t: -(dur[t[1]] or SCENARIOS[t[1]].duration_s))
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        list(pool.map(lambda t: simulate(t[1], t[0] + SIM_SEED_OFFSET.get(t[1], 0),
                                         sim_dir(*t), dur[t[1]]), tasks))

    # 2. calibrate per seed, 3. evaluate per (seed, scenario)
    with ProcessPoolExecutor(max_workers=args.jobs, initializer=die_with_parent) as pool:
        cal_f = {seed: pool.submit(calibrate, VEHICLE, [sim_dir(seed, sc) for sc in cal],
                                   work / f"seed{seed}" / "model.npz", sel) for seed in seeds}
        pat_f = {(seed, row): pool.submit(calibrate_pattern, VEHICLE,
                                          [sim_dir(seed, sc) for sc in scs], truth,
                                          work / f"seed{seed}" / f"model-{pattern_key(row)}.npz")
                 for seed in seeds for row, (scs, truth, _) in PATTERN_ROWS.items()
                 if set(scs) <= set(patterns)}
        cals = {seed: f.result() for seed, f in cal_f.items()}
        extra = {seed: {row: f.result() for (s2, row), f in pat_f.items() if s2 == seed}
                 for seed in seeds}
        ev_f = {(seed, sc): pool.submit(evaluate, VEHICLE, work / f"seed{seed}" / "model.npz",
                                        cals[seed]["maps"], sc, sim_dir(seed, sc),
                                        work / f"seed{seed}" / f"eval-{sc}", extra[seed])
                for seed in seeds for sc in scenarios}
        per_seed: list[dict] = [{} for _ in seeds]
        for (seed, sc), f in ev_f.items():
            for method, res in f.result().items():
                per_seed[seed].setdefault(method, {})[sc] = res

    agg = aggregate(per_seed)
    baselines = [map_from_dict(m).name for m in cals[seeds[0]]["maps"]]
    trimmed = [r for r in agg if r.endswith(TRIM)]
    methods = [*WINDD_ROWS, *(r for r in (LEVELS_CV_ROW, *PATTERN_ROWS) if r in agg),
               *baselines,
               *(r for r in trimmed if r.startswith("windd")),
               *(r for r in trimmed if not r.startswith("windd"))]
    print(f"windd accuracy benchmark: {len(seeds)} seed(s), "
          f"{'quick' if args.quick else 'full'}; calibration {', '.join(cal)}; "
          f"windd path: {cals[seeds[0]]['windd_path']}; mean ± SD over seeds\n")
    print(render(agg, methods, scenarios))
    beats = comparisons(agg, baselines, scenarios)
    losses = sorted(f"{k} vs {b}" for k, v in beats.items() for b, ok in v.items() if not ok)
    n_won = sum(all(v.values()) for v in beats.values())
    beyond = losses_beyond_noise(per_seed, beats, COMPARED_ROW)
    print(f"\n{COMPARED_ROW} beats every baseline on {n_won} of {len(beats)} RMSE figures"
          + (f"; loses: {', '.join(losses)}" if losses else "")
          + (f" (beyond one standard error of the paired per-seed difference: "
             f"{', '.join(beyond) or 'none'})" if losses else ""))
    losses_by_row = {row: sorted(f"{k} vs {b}" for k, v in
                                 comparisons(agg, baselines, scenarios, row).items()
                                 for b, ok in v.items() if not ok)
                     for row in (*WINDD_ROWS, LEVELS_CV_ROW) if row in agg}
    for row, lo in losses_by_row.items():
        if row != COMPARED_ROW:
            print(f"({row}: loses {len(lo)})")
    trim_sc = [sc for sc in scenarios if sc in TRIM_WINDOWS_S]
    beats_t = comparisons(agg, [b + TRIM for b in baselines], trim_sc, COMPARED_ROW + TRIM)
    losses_t = sorted(f"{k} vs {b}" for k, v in beats_t.items() for b, ok in v.items() if not ok)
    beyond_t = losses_beyond_noise(per_seed, beats_t, COMPARED_ROW + TRIM)
    if beats_t:
        print(f"with the still-air trim ({', '.join(trim_sc)}; every method trimmed): "
              f"{COMPARED_ROW + TRIM} beats every trimmed baseline on "
              f"{sum(all(v.values()) for v in beats_t.values())} of {len(beats_t)} RMSE figures"
              + (f"; loses: {', '.join(losses_t)}" if losses_t else "")
              + (f" (beyond one standard error: {', '.join(beyond_t) or 'none'})"
                 if losses_t else ""))
    ratios = pattern_ratios(agg, scenarios, per_seed) if patterns else {}
    ratios_t = pattern_ratios(agg, trim_sc, per_seed, TRIM) if patterns else {}
    for rs, ref_row in ((ratios, REFERENCE_ROW), (ratios_t, REFERENCE_ROW + TRIM)):
        for row, r in rs.items():
            floor = (f"; beyond it only within one standard error over the seeds: "
                     f"{', '.join(r['noise_floor'])}" if r["noise_floor"] else "")
            print(f"{row}: worst ratio to {ref_row} {r['worst_ratio']:.2f} ({r['worst']}), "
                  f"allowed {r['allowed']:.2f}{floor}: "
                  f"{'within' if r['within'] else 'NOT within'}")
    deploy = deployment_ratios(ratios, ratios_t, trim_sc)
    for row, r in deploy.items():
        print(f"{row}, trimmed where the flight starts in still air: worst ratio "
              f"{r['worst_ratio']:.2f} ({r['worst']}), allowed {r['allowed']:.2f}: "
              f"{'within' if r['within'] else 'NOT within'}")
    fig8: dict = {}
    if not (args.quick or args.no_fig8):
        import bench_fig8

        fig8 = bench_fig8.run(seeds=min(len(seeds), 3), jobs=args.jobs, work=work / "fig8")
        print(bench_fig8.render(fig8["results"]))
    print(json.dumps(_clean({
        **{k: v for k, v in fig8.items() if k.startswith("fig8_")},
        "seeds": seeds, "quick": args.quick, "scenarios": scenarios, "calibration": list(cal),
        "windd_path": cals[seeds[0]]["windd_path"],
        "training_points": [cals[s]["points"] for s in seeds],
        "baseline_fits": {s: cals[s]["maps"] for s in seeds},
        "results": agg, "paper": PAPER, "windd_beats_baselines": beats,
        "windd_losses": losses, "windd_losses_beyond_noise": beyond,
        "windd_losses_by_row": losses_by_row,
        "pattern_ratios": ratios,
        "windd_beats_baselines_trimmed": beats_t, "windd_losses_trimmed": losses_t,
        "windd_losses_trimmed_beyond_noise": beyond_t,
        "pattern_ratios_trimmed": ratios_t, "pattern_ratios_deployment": deploy,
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
    sys.exit(main())
