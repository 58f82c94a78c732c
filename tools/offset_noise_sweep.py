#!/usr/bin/env python3
"""The in-flight offset filter's reading noise (``OffsetParams.meas_floor_m_s``) against the
horizontal wind error, on the flights and models a ``tools/bench_accuracy.py --work DIR``
run kept.

For each airframe, seed and scenario: the vehicle file's estimator (hybrid form) with offset
learning off, and on at each floor; the horizontal wind-vector RMSE (m/s) against the
truth at the vehicle, from 60 s into the flight, over all ticks and over the ticks where
the true wind is ≤ 3 m/s; pooled over seeds. Usage::

    python tools/offset_noise_sweep.py --work /tmp/ba [--airframes m300,light]
        [--scenarios outdoor-hover,outdoor-circle] [--floors 0.1,0.3,0.5,1.0]

Prints a table, then one JSON line: {airframe: {floor or "off": {"low": m/s, "all": m/s}}}.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from accuracy_metrics import interp_rows  # noqa: E402
from bench_common import report  # noqa: E402

from windd.config import load_vehicle  # noqa: E402
from windd.core.estimator import WindEstimator  # noqa: E402
from windd.model_file import load_model  # noqa: E402
from windd.pipeline.run import align_log, read_vehicle_log  # noqa: E402
from windd.pipeline.truth import load_truth  # noqa: E402

LOW_WIND_M_S = 3.0
SKIP_S = 60.0
"""Scored from this far into a flight (after the opening turn has let the filter learn)."""


def sweep(work: Path, airframe: str, scenarios: list[str], floors: list[float]
          ) -> dict[str, dict[str, float]]:
    """RMSE (m/s) over all and low-wind ticks for learning off and each floor."""
    root = work if airframe == "m300" else work / airframe
    vehicle = load_vehicle(ROOT / "configs" / "vehicles" / f"sim-{airframe}.yaml")
    base = vehicle.estimator_params()
    keys = ["off", *(f"{x:g}" for x in floors)]
    acc = {k: np.zeros(4) for k in keys}  # low sq, low n, all sq, all n
    for seed_dir in sorted(root.glob("seed*")):
        model = load_model(seed_dir / "model.npz")
        for sc in scenarios:
            d = seed_dir / sc
            samples = align_log(read_vehicle_log(d / "flight.tlog", vehicle),
                                vehicle.filter.rate_hz)
            truth = load_truth(d / "truth.csv")
            for k in keys:
                off = dataclasses.replace(base.offset, enabled=k != "off",
                                          **({} if k == "off" else {"meas_floor_m_s": float(k)}))
                p = dataclasses.replace(base, form="hybrid", frame=model.frame, offset=off)
                e = WindEstimator(p, model).run_batch(samples)
                tw = interp_rows(truth.time_us, truth.wind_n[:, :2], e.time_us)
                ok = e.valid & (e.time_us > e.time_us[0] + SKIP_S * 1e6)
                low = ok & (np.hypot(tw[:, 0], tw[:, 1]) <= LOW_WIND_M_S)
                sq = ((e.wind_n[:, :2] - tw) ** 2).sum(axis=1)
                acc[k] += [sq[low].sum(), low.sum(), sq[ok].sum(), ok.sum()]
    return {k: {"low": float(np.sqrt(a[0] / max(a[1], 1))),
                "all": float(np.sqrt(a[2] / max(a[3], 1)))} for k, a in acc.items()}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, required=True)
    ap.add_argument("--airframes", default="m300,light")
    ap.add_argument("--scenarios", default="outdoor-hover,outdoor-circle")
    ap.add_argument("--floors", default="0.1,0.3,0.5,1.0")
    a = ap.parse_args(argv)
    floors = [float(x) for x in a.floors.split(",")]
    out, rows = {}, []
    for af in a.airframes.split(","):
        out[af] = sweep(a.work, af, a.scenarios.split(","), floors)
        for k, r in out[af].items():
            rows.append((f"{af} {'learning off' if k == 'off' else 'floor ' + k + ' m/s'}",
                         f"{r['low']:.3f} / {r['all']:.3f}", "m/s (true wind ≤ 3 m/s / all)"))
    report(f"offset filter reading noise, {a.scenarios}: horizontal RMSE", rows, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
