"""The public dynamic protocol (O'Connell et al. 2022, *Neural-Fly*) on the simulated vehicle.

    python tools/bench_fig8.py [--seeds 3] [--airframes m300,small,light] [--jobs 2]
                               [--work DIR]

Each airframe flies the fan-array figure eight (``fig8-fan-*``: 0, 4.2, 8.5, 12.1 m/s) with
six controllers; the logs are what a motion-capture lab records (``flight.csv``: attitude,
velocity, commanded thrust, no accelerometer) and the only wind truth is the fans' setting
(``wind_nominal.csv``). Every flight draws its own errors (seed, scenario, controller).

* **P1**: calibrate on three controllers at all four speeds (:data:`CAL_CONTROLLERS`), test
  on the other three; horizontal vector RMSE (against the fans' wind) pooled per speed over
  the figure eight.
* **P2**: calibrate on all six controllers without 8.5 m/s; test at 8.5 m/s.

Rows: windd as ``windd calibrate`` makes it with no flags (its defaults: time-resolved,
lag-matched, body frame, load input, blocks CV), windd in the heading frame (the paper's
frame; an ablation), and the plain reference (tools/fig8_reference.py: DOB + vector TPS on
every 0.2 s sample with lag-filtered targets). σ coverage: the share of windd's per-axis
horizontal errors within ±1σ and ±2σ in P1. Figures are means over the seeds (± SD);
the last line is one JSON object. Also run by ``tools/bench_accuracy.py --only fig8``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_common import die_with_parent
from fig8_reference import Reference, Vehicle

from windd.calib.calibrate import CalibrationOptions, calibrate
from windd.cli import single_blas_thread
from windd.config import VehicleConfig, load_vehicle
from windd.core.estimator import WindEstimator
from windd.evaluation.metrics import horizontal_coverage
from windd.pipeline.run import align_log, log_estimator_params, read_vehicle_log
from windd.pipeline.truth import load_truth
from windd.sim.offline import run_offline
from windd.sim.scenarios import FAN_PREROLL_S, FAN_SPEEDS_MPS, FIG8_S

ROOT = Path(__file__).resolve().parents[1]
VEHICLES = ROOT / "windd" / "data" / "vehicles"
AIRFRAMES = ("m300", "small", "light")
CONTROLLERS = ("baseline", "soft", "stiff", "no-ff", "adaptive", "high-integral")
CAL_CONTROLLERS = ("baseline", "soft", "stiff")
"""P1 calibrates on these; the others (among them the untuned no-ff) are the test flights."""
QUICK_CONTROLLERS = ("baseline", "stiff", "adaptive")
"""``--quick``: P1 calibrates on the first two, tests on the last (one airframe, one seed)."""
SPEEDS = tuple(f"{s:g}" for s in FAN_SPEEDS_MPS)
P2_SPEED = "8.5"
SCORE_SKIP_S = 1.0
"""Scored from this long after the figure eight starts (its phase ramp) to its end."""
ROWS = {"windd": {}, "windd, heading frame": {"frame": "heading"}}
REFERENCE = "plain DOB + vector TPS (reference)"


def scenario(speed: str) -> str:
    return f"fig8-fan-{speed}"


def flight_dir(work: Path, airframe: str, seed: int, speed: str, controller: str) -> Path:
    return work / airframe / f"seed{seed}" / f"{scenario(speed)}-{controller}"


def fly(job: tuple[str, int, str, str, str]) -> str:
    """One offline flight (skipped when its logs exist; written beside its place and renamed,
    so an interrupted flight is never taken for a finished one)."""
    airframe, seed, speed, controller, out = job
    d = Path(out)
    if not (d / "flight.csv").exists():
        tmp = d.with_name(d.name + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        run_offline(scenario(speed), tmp, seed=seed, airframe=airframe, controller=controller)
        shutil.rmtree(d, ignore_errors=True)
        tmp.rename(d)
    return out


MOCAP_UNCERTAINTY = ["uncertainty:", "  accel_repeat_m_s2: 0.0", "  level_error_deg: 0.01",
                     "  level_wander_deg: 0.01", "  heading_repeat_deg: 0.01"]
"""What a motion-capture lab's vehicle file says of its force offset and heading: no
accelerometer (the acceleration comes from the markers' velocity) and an attitude from a
rigid marker set, whose misalignment with the thrust axis and heading is the same on every
flight (the calibration learns it) and does not wander."""


def mocap_vehicle(airframe: str, work: Path) -> Path:
    """The airframe's vehicle file as the lab writes it: thrust from the commanded thrust
    (N), the offset uncertainty of :data:`MOCAP_UNCERTAINTY` in place of the file's."""
    text = (VEHICLES / f"sim-{airframe}.yaml").read_text()
    lines, skip = [], False
    for line in text.splitlines():
        if line.startswith("thrust:"):
            lines += ["thrust:", "  source: thrust"]
            skip = True
            continue
        if line.startswith("uncertainty:"):
            skip = True
            continue
        if skip and (line.startswith(" ") or not line.strip()):
            continue
        skip = False
        lines.append(line)
    out = work / f"vehicle-{airframe}-mocap.yaml"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines + MOCAP_UNCERTAINTY) + "\n")
    return out


def _samples(vehicle: VehicleConfig, d: Path):
    return align_log(read_vehicle_log(d / "flight.csv", vehicle), vehicle.filter.rate_hz)


def _score_mask(t_s: np.ndarray) -> np.ndarray:
    t0 = t_s[0]
    return (t_s >= t0 + FAN_PREROLL_S + SCORE_SKIP_S) & (t_s <= t0 + FAN_PREROLL_S + FIG8_S)


def _errors(vehicle: VehicleConfig, model, dirs: list[Path]) -> dict[str, np.ndarray]:
    """windd's horizontal errors (M, 2) against the fans' wind, and σ_h (M,), pooled."""
    errs, sig = [], []
    for d in dirs:
        log = read_vehicle_log(d / "flight.csv", vehicle)
        s = align_log(log, vehicle.filter.rate_hz)
        e = WindEstimator(log_estimator_params(vehicle, log), model).run_batch(s)
        t = s.time_us / 1e6
        sel = _score_mask(t) & e.valid
        truth = load_truth(d / "wind_nominal.csv").wind_at(s.time_us)
        errs.append(e.wind_n[sel, :2] - truth[sel, :2])
        sig.append(e.sigma_h[sel])
    return {"err": np.concatenate(errs), "sigma": np.concatenate(sig)}


def _ref_errors(ref: Reference, vehicle: VehicleConfig, dirs: list[Path]) -> np.ndarray:
    out = []
    for d in dirs:
        s = _samples(vehicle, d)
        w = ref.wind(s)
        t = s.time_us / 1e6
        truth = load_truth(d / "wind_nominal.csv").wind_at(s.time_us)
        sel = _score_mask(t) & np.isfinite(w).all(axis=1)
        out.append(w[sel] - truth[sel, :2])
    return np.concatenate(out)


def _rmse(err: np.ndarray) -> float:
    return float(math.sqrt(np.mean((err**2).sum(axis=1)))) if len(err) else math.nan


def case(airframe: str, seed: int, work: str, quick: bool = False) -> dict:
    """Every figure of one airframe and seed (flights already flown)."""
    die_with_parent()
    controllers = QUICK_CONTROLLERS if quick else CONTROLLERS
    cal_ctrl = controllers[:2] if quick else CAL_CONTROLLERS
    w = Path(work)
    vpath = mocap_vehicle(airframe, w / airframe)
    vehicle = load_vehicle(vpath)

    def dirs(speeds: tuple[str, ...], ctrls: tuple[str, ...]) -> list[Path]:
        return [flight_dir(w, airframe, seed, sp, c) for sp in speeds for c in ctrls]

    def sources(ds: list[Path]) -> list[tuple[Path, Path]]:
        return [(d / "flight.csv", d / "wind_nominal.csv") for d in ds]

    val_ctrl = tuple(c for c in controllers if c not in cal_ctrl)
    p2_speeds = tuple(s for s in SPEEDS if s != P2_SPEED)
    cases = {"p1": (dirs(SPEEDS, cal_ctrl), {sp: dirs((sp,), val_ctrl) for sp in SPEEDS}),
             "p2": (dirs(p2_speeds, controllers), {P2_SPEED: dirs((P2_SPEED,), controllers)})}
    out: dict = {}
    for row, opts in (ROWS if not quick else {"windd": {}}).items():
        res: dict = {}
        for name, (cal, vals) in cases.items():
            model = calibrate(vehicle, sources(cal), CalibrationOptions(**opts)).model
            per = {sp: _errors(vehicle, model, ds) for sp, ds in vals.items()}
            res[name] = {sp: _rmse(x["err"]) for sp, x in per.items()}
            if name == "p1":
                e = np.concatenate([x["err"] for x in per.values()])
                s = np.concatenate([x["sigma"] for x in per.values()])
                res["sigma_cover_1"], res["sigma_cover_2"] = horizontal_coverage(e, s)
                res["p1_model"] = {"frame": model.frame, "load_scale": model.load_scale,
                                   "lambda": model.vector.smoothing,
                                   "points": int(model.meta["n_points"])}
        out[row] = res
    ref_v = Vehicle(vehicle.mass_kg, vehicle.gains_kg_s, vehicle.thrust_model(),
                    1.0 / vehicle.filter.rate_hz)
    res = {}
    for name, (cal, vals) in cases.items():
        ref = Reference(ref_v)
        logs = []
        for d in cal:
            s = _samples(vehicle, d)
            logs.append((s, load_truth(d / "wind_nominal.csv").wind_at(s.time_us)))
        ref.fit(logs)
        res[name] = {sp: _rmse(_ref_errors(ref, vehicle, ds)) for sp, ds in vals.items()}
    out[REFERENCE] = res
    return out


def _mean_sd(xs: list[float]) -> list[float]:
    a = np.asarray([x for x in xs if math.isfinite(x)], float)
    if not len(a):
        return [math.nan, math.nan]
    return [float(a.mean()), float(a.std(ddof=1)) if len(a) > 1 else 0.0]


def aggregate(results: dict[str, list[dict]]) -> dict:
    """{airframe: {row: {"p1": {speed: [mean, sd]}, "p2": …, "sigma_cover_1": …}}}."""
    out: dict = {}
    for af, per_seed in results.items():
        out[af] = {}
        for row in per_seed[0]:
            r: dict = {}
            for name in ("p1", "p2"):
                r[name] = {sp: _mean_sd([s[row][name][sp] for s in per_seed])
                           for sp in per_seed[0][row][name]}
                r[f"{name}_max"] = _mean_sd([max(s[row][name].values()) for s in per_seed])
            for k in ("sigma_cover_1", "sigma_cover_2"):
                if k in per_seed[0][row]:
                    r[k] = _mean_sd([s[row][k] for s in per_seed])
            out[af][row] = r
    return out


def render(agg: dict) -> str:
    lines = []
    for af, rows in agg.items():
        lines.append(f"Figure-eight protocol, airframe {af}: horizontal RMSE (m/s) against the "
                     f"fans' wind, mean ± SD over seeds")
        head = ["row"] + [f"P1 {sp}" for sp in SPEEDS] + ["P1 max", f"P2 {P2_SPEED}",
                                                            "±1σ", "±2σ"]
        table = [head]
        for row, r in rows.items():
            def f(x: list[float] | None, nd: int = 2) -> str:
                return "—" if not x or not math.isfinite(x[0]) else f"{x[0]:.{nd}f}±{x[1]:.{nd}f}"
            table.append([row] + [f(r["p1"].get(sp)) for sp in SPEEDS]
                         + [f(r["p1_max"]), f(r["p2"].get(P2_SPEED)),
                            f(r.get("sigma_cover_1")), f(r.get("sigma_cover_2"))])
        widths = [max(len(x[i]) for x in table) for i in range(len(head))]
        for k, x in enumerate(table):
            lines.append("  " + "  ".join(c.ljust(wd) if i == 0 else c.rjust(wd)
                                          for i, (c, wd) in enumerate(zip(x, widths,
                                                                          strict=True))))
            if k == 0:
                lines.append("  " + "  ".join("-" * wd for wd in widths))
        lines.append("")
    return "\n".join(lines)


def figures(agg: dict) -> dict:
    """The issue's keys, per airframe: ``fig8_p1_rmse`` {airframe: {speed: m/s}}, …"""
    def m(x: list[float]) -> float:
        return x[0]
    w, r = "windd", REFERENCE
    return {
        "fig8_p1_rmse": {af: {sp: m(v) for sp, v in rows[w]["p1"].items()}
                         for af, rows in agg.items()},
        "fig8_p1_rmse_max": {af: m(rows[w]["p1_max"]) for af, rows in agg.items()},
        "fig8_p2_speed_rmse": {af: m(rows[w]["p2"][P2_SPEED]) for af, rows in agg.items()},
        "fig8_ref_p1_rmse_max": {af: m(rows[r]["p1_max"]) for af, rows in agg.items()},
        "fig8_ref_p2_speed_rmse": {af: m(rows[r]["p2"][P2_SPEED]) for af, rows in agg.items()},
        "fig8_sigma_cover_1": {af: m(rows[w]["sigma_cover_1"]) for af, rows in agg.items()},
        "fig8_sigma_cover_2": {af: m(rows[w]["sigma_cover_2"]) for af, rows in agg.items()},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3, help="seeds 0..N-1 (default 3)")
    ap.add_argument("--airframes", default=",".join(AIRFRAMES),
                    help=f"comma-separated subset of {','.join(AIRFRAMES)}")
    ap.add_argument("--jobs", type=int, default=2, help="parallel worker processes")
    ap.add_argument("--work", help="working directory (kept; default a temporary one)")
    ap.add_argument("--quick", action="store_true",
                    help="a short variant (the test): one seed, the light airframe, three "
                         "controllers (P1 calibrates on two)")
    args = ap.parse_args(argv)
    if args.quick:
        args.seeds, args.airframes = 1, "light"
    airframes = args.airframes.split(",")
    if set(airframes) - set(AIRFRAMES):
        ap.error(f"unknown airframes {sorted(set(airframes) - set(AIRFRAMES))}")
    tmp = None if args.work else tempfile.TemporaryDirectory(prefix="bench_fig8_")
    work = Path(args.work or tmp.name)  # type: ignore[union-attr]
    out = run(args.seeds, args.jobs, work, airframes, args.quick)
    print(f"windd figure-eight benchmark: {args.seeds} seed(s), airframes "
          f"{', '.join(airframes)}; P1 calibrates on {', '.join(CAL_CONTROLLERS)}\n")
    print(render(out["results"]))
    print(json.dumps(out, default=_json))
    if tmp is not None:
        tmp.cleanup()
    return 0


def run(seeds: int, jobs: int, work: Path, airframes: tuple[str, ...] | list[str] = AIRFRAMES,
        quick: bool = False) -> dict:
    """Fly (what is missing in ``work``), calibrate and score; the figures as a dict (the
    issue's keys first, then ``results`` and ``per_seed``)."""
    single_blas_thread()
    seed_list = list(range(seeds))
    controllers = QUICK_CONTROLLERS if quick else CONTROLLERS
    flights = [(af, s, sp, c, str(flight_dir(work, af, s, sp, c)))
               for af in airframes for s in seed_list for sp in SPEEDS for c in controllers]
    with ProcessPoolExecutor(jobs, initializer=die_with_parent) as pool:
        list(pool.map(fly, flights, chunksize=4))
        futs = {(af, s): pool.submit(case, af, s, str(work), quick)
                for af in airframes for s in seed_list}
        results = {af: [futs[(af, s)].result() for s in seed_list] for af in airframes}
    agg = aggregate(results)
    return {**figures(agg), "seeds": seed_list, "airframes": list(airframes), "results": agg,
            "per_seed": results}


def _json(o: object) -> object:
    if isinstance(o, np.floating | np.integer):
        return o.item()
    raise TypeError(type(o))


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    sys.exit(main())
