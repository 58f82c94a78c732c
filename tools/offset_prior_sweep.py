#!/usr/bin/env python3
"""The IMU repeatability a vehicle file states (``uncertainty.accel_repeat_m_s2``) against
the one the IMU has, on the flights and models a ``tools/bench_accuracy.py --work DIR`` run
kept.

A user seldom knows their accelerometer's flight-to-flight repeatability, and the offset
filter's prior and σ come from what the file says. For each airframe, IMU (``own``: the
airframe's own, 1.2–1.4 mg; ``poor``: the benchmark's poorer-IMU flights,
:data:`accuracy_flights.POOR_IMU_ACCEL_M_S2`) and stated repeatability (mg), windd as
shipped (:data:`accuracy_rows.SIGMA_ROW`: hybrid form, offset learning on; ``--form`` for
another map form) on every validation flight.
Per scenario, pooled over the seeds and on the benchmark's ticks
(:func:`accuracy_scoring.vehicle_ticks`):

* ``err``: the horizontal error's RMS per axis (m/s, against the wind at the vehicle);
* ``sigma``: the RMS of σ_h (m/s per axis);
* ``cover_1``, ``cover_2``: the share of errors within ±1σ and ±2σ (tools/sigma_coverage.py);
* ``low_wind``: the outdoor hover's and circle's speed RMSE (m/s) where the true wind is
  ≤ 3 m/s (:func:`offset_figures.low_wind_metrics`, ticks pooled).

Usage::

    python tools/offset_prior_sweep.py --work /tmp/ba5 [--airframes m300,light]
        [--imus own,poor] [--stated-mg 1.5,4] [--scenarios …] [--form hybrid] [--jobs 2]

Prints a table, then one JSON line: {airframe: {imu: {stated mg: {scenario: figures}}}}.
"""

from __future__ import annotations

import math
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

import offset_figures  # noqa: E402
from accuracy_flights import (  # noqa: E402
    POOR_IMU,
    VEHICLES,
    airframe_dir,
    chosen,
    load_flight,
    stated_imu_vehicle,
    work_parser,
)
from accuracy_rows import COMPARED_ROW, SIGMA_ROW, WINDD_ROWS, RowSpec, windd_estimates  # noqa: E402
from accuracy_scoring import scored, vehicle_ticks  # noqa: E402
from bench_common import die_with_parent, report  # noqa: E402
from sigma_coverage import horizontal_coverage  # noqa: E402

from windd.cli import single_blas_thread  # noqa: E402
from windd.config import load_vehicle  # noqa: E402
from windd.core.modes import FORMS  # noqa: E402
from windd.core.observer import G0  # noqa: E402

IMUS = ("own", "poor")
MG_M_S2 = 1e-3 * G0
"""One milli-g in m/s²."""


def pooled(err: list[np.ndarray], sigma: list[np.ndarray], low: list[dict]) -> dict:
    """One scenario's figures (module doc) from its flights: ``err`` (M_i, 2) horizontal
    errors and ``sigma`` (M_i,) σ_h, m/s; ``low`` the flights' low-wind metrics (empty
    where the scenario has none)."""
    e, s = np.concatenate(err), np.concatenate(sigma)
    c1, c2 = horizontal_coverage(e, s)
    out = {"err": float(np.sqrt(np.mean(e**2))), "sigma": float(np.sqrt(np.mean(s**2))),
           "cover_1": c1, "cover_2": c2, "n": len(s)}
    n = sum(x["n"] for x in low)
    if n:
        out["low_wind"] = math.sqrt(sum(x["speed_rmse"] ** 2 * x["n"] for x in low if x["n"])
                                    / n)
    return out


def case(work: str, airframe: str, imu: str, stated_mg: float, scenarios: list[str],
         form: str = "hybrid") -> dict[str, dict]:
    """One airframe, IMU and stated repeatability on every seed's flights of ``scenarios``,
    the map in ``form``."""
    single_blas_thread()
    root = airframe_dir(Path(work), airframe)
    out_dir = root / "prior-sweep" / f"{imu}-{stated_mg:g}mg-{form}"
    out_dir.mkdir(parents=True, exist_ok=True)
    vpath = stated_imu_vehicle(VEHICLES[airframe], out_dir / "vehicle.yaml",
                               stated_mg * MG_M_S2)
    vehicle = load_vehicle(vpath)
    spec = RowSpec(SIGMA_ROW, "tunnel", form, learning=True)
    res = {}
    for sc in scenarios:
        err, sig, low = [], [], []
        for seed_dir in sorted(root.glob("seed*")):
            d = seed_dir / sc if imu == "own" else seed_dir / POOR_IMU / sc
            f = load_flight(vehicle, d)
            e = windd_estimates(vpath, seed_dir / "model.npz", f, spec, out_dir)
            sel = vehicle_ticks(sc, f, e) & np.isfinite(e.sigma_h)
            err.append(e.wind[sel, :2] - f.wind_true[sel, :2])
            sig.append(e.sigma_h[sel])
            if sc in offset_figures.GAIN_SCENARIOS:
                low.append(offset_figures.low_wind_metrics(e.wind, f.wind_true,
                                                           scored(sc, f, e.wind, e.valid)))
        res[sc] = pooled(err, sig, low)
    return res


def main(argv: list[str] | None = None) -> int:
    ap = work_parser(__doc__)
    ap.add_argument("--imus", default=",".join(IMUS), help=f"subset of {','.join(IMUS)}")
    ap.add_argument("--stated-mg", default="1.5,4",
                    help="repeatabilities the vehicle file states, mg per axis")
    ap.add_argument("--form", default=WINDD_ROWS[COMPARED_ROW][0], choices=FORMS,
                    help="the map's form (default the shipped row's, the one windd calibrate "
                         "--form auto picks unless scalar wins)")
    a = ap.parse_args(argv)
    imus = a.imus.split(",")
    if set(imus) - set(IMUS):
        ap.error(f"--imus: choose from {IMUS}, got {a.imus!r}")
    try:
        stated = [float(x) for x in a.stated_mg.split(",")]
    except ValueError:
        ap.error(f"--stated-mg: expected comma-separated numbers, got {a.stated_mg!r}")
    if not all(math.isfinite(x) and x >= 0 for x in stated):
        ap.error(f"--stated-mg: expected finite values >= 0, got {a.stated_mg!r}")
    airframes, scenarios = chosen(ap, a)
    keys = [(af, imu, mg) for af in airframes for imu in imus for mg in stated]
    with ProcessPoolExecutor(a.jobs, initializer=die_with_parent) as pool:
        futs = {k: pool.submit(case, str(a.work), *k, scenarios, a.form) for k in keys}
        done = {k: f.result() for k, f in futs.items()}
    out: dict = {}
    rows = []
    for (af, imu, mg), res in done.items():
        out.setdefault(af, {}).setdefault(imu, {})[f"{mg:g}"] = res
        for sc, r in res.items():
            lw = f", low wind {r['low_wind']:.3f}" if "low_wind" in r else ""
            rows.append((f"{af} {imu} IMU, file says {mg:g} mg, {sc}",
                         f"{r['err']:.3f} / {r['sigma']:.3f}",
                         f"m/s (error / σ_h per axis); ±1σ {r['cover_1']:.2f}, "
                         f"±2σ {r['cover_2']:.2f}{lw}"))
    report(f"stated IMU repeatability against the IMU's: windd as shipped, {a.form} form",
           rows, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
