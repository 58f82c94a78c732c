"""What limits the steady-wind calibration pattern: the wind estimate, or each leg's turbulence.

    python tools/pattern_turbulence.py --work DIR [--seeds 5] [--fast-passes K]

DIR is a ``tools/bench_accuracy.py --work DIR`` directory (its flights and tunnel models are
reused; nothing is flown here but the extra fast passes). Per seed, ``windd calibrate
--truth unknown-steady``'s own code calibrates from ``pattern-steady-wind`` without the true
wind; then the same points are refitted four ways, differing only in their targets A_r
(heading frame C):

- **found wind**: W_found − v, the targets the calibration used;
- **true mean wind**: W_true − v with W_true the simulated wind averaged over the level legs
  (a perfect constant-wind estimate);
- **true leg airspeed**: each leg's true mean airspeed (the simulator's truth, turbulence
  included) — what no constant-wind calibration can know;
- **true leg airspeed + ½ error**: halfway between the last and the first — each leg's
  target error (true leg airspeed − W_found + v) halved, as in air half as turbulent, or
  with each leg's error averaged over four times the legs (it falls as 1/√legs).

With ``--fast-passes K`` also rows "pattern + k fast passes" (k = 1..K): calibrated from the
pattern and k flights of ``pattern-steady-wind-fast`` (pass k flown with seed + 1000·k, the
benchmark's first one; later ones into ``pattern-steady-wind-fast<k>``), found wind — how the
error falls with more fast legs.

Each map replays the ``tunnel-validation`` flight with the benchmark's still-air trim (as
``windd replay --bias-trim``) next to the tunnel-calibrated model, scored as the benchmark
scores it (speed RMSE per tunnel level). Also printed: the wind found against W_true, the
RMS per axis of each leg's target error (true leg airspeed − W_found + v), and the
correlation of that error between consecutive legs. A table, then one JSON line.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from accuracy_flights import (
    SIM_SEED_OFFSET,
    TRIM_WINDOWS_S,
    TUNNEL_LEVELS,
    VEHICLE,
    load_flight,
    read_csv_table,
    simulate,
)
from accuracy_scoring import score

from windd.calib.calibrate import CalibrationOptions, calibrate
from windd.calib.unknown_wind import LEVEL_M_S
from windd.config import load_vehicle
from windd.core import frames
from windd.core.model_fit import fit_wind_model
from windd.core.wind_model import CalibrationTable
from windd.evaluation.trim_replay import TrimMark, estimate_with_trims
from windd.model_file import load_model

PATTERN = "pattern-steady-wind"
TUNNEL = "tunnel-validation"
FAST = "pattern-steady-wind-fast"
ROWS = ("tunnel-calibrated", "pattern, found wind", "pattern, true mean wind",
        "pattern, true leg airspeed", "pattern, true leg airspeed + ½ error")


def leg_truth(truth_csv: Path, t0: np.ndarray, t1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per segment (P): the true mean wind (P, 2) and true mean airspeed A_r (P, 2), NED m/s."""
    head, tr = read_csv_table(truth_csv)
    t = tr[:, 0]
    cols = [head.index(c) for c in ("wind_n", "wind_e", "ar_n", "ar_e")]
    out = np.array([tr[(t >= a) & (t <= b)][:, cols].mean(axis=0) for a, b in zip(t0, t1,
                                                                                 strict=True)])
    return out[:, :2], out[:, 2:]


def tunnel_scores(vehicle, model, flight) -> dict[str, float]:
    """Speed RMSE (m/s) per tunnel level of ``model``, trimmed as in the benchmark."""
    params = dataclasses.replace(vehicle.estimator_params(), form="vector")
    t0 = float(flight.t_s[0])
    a, b = TRIM_WINDOWS_S[TUNNEL]
    est, _ = estimate_with_trims(flight.batch, params, model, [TrimMark(t0 + a, t0 + b)])
    res = score(TUNNEL, flight, est.wind_n, est.valid)
    return {lv: res[lv]["speed_rmse"] for lv in res}


def fast_pass_dir(work: Path, seed: int, k: int) -> Path:
    """Where fast pass k (1, 2, ...) of ``seed`` is flown: the benchmark's for k = 1."""
    return work / f"seed{seed}" / (FAST if k == 1 else f"{FAST}{k}")


def pass_row(k: int) -> str:
    return f"pattern + {k} fast pass{'es' if k > 1 else ''}"


def one_seed(work: Path, seed: int, fast_passes: int = 0) -> dict:
    vehicle = load_vehicle(VEHICLE)
    pdir, tdir = work / f"seed{seed}" / PATTERN, work / f"seed{seed}" / TUNNEL
    opts = CalibrationOptions(form="vector")
    result = calibrate(vehicle, [(pdir / "flight.tlog", "unknown-steady")], opts)
    p = result.points
    w_found = result.wind_fit.wind_n[0, :2]
    leg_wind, leg_air = leg_truth(pdir / "truth.csv", p.t0_s, p.t1_s)
    level = np.abs(p.air_z_ned) < LEVEL_M_S
    w_true = leg_wind[level].mean(axis=0)
    yaw = np.radians(p.yaw_deg)
    used_n = frames.heading_to_ned_batch(p.ar_c[:, :2], yaw)
    err = leg_air - used_n                                  # (P, 2) NED, level legs only
    order = np.argsort(p.t0_s[level])
    e = err[level][order] - err[level].mean(axis=0)
    rho = float(np.mean(np.sum(e[:-1] * e[1:], 1)) / np.mean(np.sum(e * e, 1)))

    def refit(ar_c: np.ndarray):
        table = CalibrationTable(p.f_c, ar_c, group=p.speed_level)
        return fit_wind_model(table, vehicle.name, "vector",
                              force_bias_sd_n=vehicle.horizontal_bias_sd_n("heading"),
                              horizontal_input=vehicle.observer.horizontal_input)

    shift = frames.ned_to_heading_batch(np.broadcast_to(w_true - w_found, (len(p), 2)), yaw)
    true_mean = p.ar_c.copy()
    true_mean[:, :2] += shift
    true_leg = p.ar_c.copy()
    true_leg[:, :2] = frames.ned_to_heading_batch(leg_air, yaw)
    models = {ROWS[0]: load_model(work / f"seed{seed}" / "model.npz", vehicle.name),
              ROWS[1]: refit(p.ar_c), ROWS[2]: refit(true_mean), ROWS[3]: refit(true_leg),
              ROWS[4]: refit(0.5 * (true_leg + p.ar_c))}
    for k in range(1, fast_passes + 1):
        simulate(FAST, seed + SIM_SEED_OFFSET[FAST] * k, fast_pass_dir(work, seed, k), None)
        logs = [(pdir / "flight.tlog", "unknown-steady")] + [
            (fast_pass_dir(work, seed, j) / "flight.tlog", "unknown-steady")
            for j in range(1, k + 1)]
        models[pass_row(k)] = calibrate(vehicle, logs, opts).model
    flight = load_flight(vehicle, tdir)
    return {
        "wind_found_m_s": float(np.hypot(*w_found)), "wind_true_m_s": float(np.hypot(*w_true)),
        "wind_error_m_s": float(np.hypot(*(w_found - w_true))),
        "leg_target_error_rms_m_s": float(np.sqrt(np.mean(err[level] ** 2))),
        "consecutive_leg_correlation": rho,
        "legs": int(level.sum()),
        "tunnel_speed_rmse": {row: tunnel_scores(vehicle, m, flight) for row, m in models.items()},
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--work", required=True, help="a tools/bench_accuracy.py --work directory")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--fast-passes", type=int, default=0, metavar="K",
                    help="also calibrate with 1..K fast passes (flown here when missing)")
    args = ap.parse_args(argv)
    work = Path(args.work)
    need = [work / f"seed{s}" / x for s in range(args.seeds)
            for x in (f"{PATTERN}/flight.tlog", f"{TUNNEL}/flight.tlog", "model.npz")]
    missing = [str(p) for p in need if not p.exists()]
    if missing:
        print(f"missing {missing[0]} (and {len(missing) - 1} more): run "
              f"python tools/bench_accuracy.py --seeds {args.seeds} --work {work} first",
              file=sys.stderr)
        return 2
    per_seed = [one_seed(work, s, args.fast_passes) for s in range(args.seeds)]
    rows = (*ROWS, *(pass_row(k) for k in range(1, args.fast_passes + 1)))
    levels = [f"{v:g}" for v in TUNNEL_LEVELS]
    mean = {row: {lv: float(np.mean([s["tunnel_speed_rmse"][row][lv] for s in per_seed]))
                  for lv in levels} for row in rows}
    ref = mean[ROWS[0]]
    print(f"tunnel-validation speed RMSE (m/s, trimmed, mean of {args.seeds} seeds; "
          f"ratio to the tunnel-calibrated model)")
    print(f"  {'model':<38}" + "".join(f"{lv + ' m/s':>14}" for lv in levels))
    for row in rows:
        cells = "".join(f"{mean[row][lv]:>7.3f} ({mean[row][lv] / ref[lv]:.2f})" for lv in levels)
        print(f"  {row:<38}{cells}")
    print("per seed: wind found / true (m/s), leg target error RMS per axis (m/s), "
          "consecutive-leg correlation")
    for k, s in enumerate(per_seed):
        print(f"  seed {k}: {s['wind_found_m_s']:.3f} / {s['wind_true_m_s']:.3f} "
              f"(error {s['wind_error_m_s']:.3f}), {s['leg_target_error_rms_m_s']:.3f}, "
              f"{s['consecutive_leg_correlation']:+.2f} over {s['legs']} legs")
    out = {"tunnel_speed_rmse_mean": mean, "per_seed": per_seed,
           "ratio_to_tunnel": {row: {lv: mean[row][lv] / ref[lv] for lv in levels}
                               for row in rows[1:]}}
    print(json.dumps(out, sort_keys=True, default=lambda x: None if not math.isfinite(x) else x))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
