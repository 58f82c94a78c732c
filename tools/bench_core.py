"""Benchmark of the estimator core: µs per streaming step, batch throughput, fit time.

    python tools/bench_core.py [--repeats N]

Prints a table, then (last line) one JSON object with ``step_us_median``,
``batch_samples_per_s`` and ``fit_289_s``. Inputs are the noise-free synthetic flights of
tests/core/synthetic.py with sensor noise added; the model has the paper's 289 points.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_common import median_time, report

from windd import synthetic
from windd.core.estimator import WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.core.telemetry import SampleBatch
from windd.core.wind_model import CalibrationTable


def table_289() -> CalibrationTable:
    """289 calibration points: 9 tunnel speeds × 30 yaws (= 270) + 19 still-air climbs."""
    t = synthetic.tunnel_table(speeds=tuple(range(9)), yaw_step_deg=12.0,
                               vz=(-5, -4, -3, -2, -1, 1, 2, 3, 4, 5), noise=0.1)
    keep = np.r_[np.arange(270), 270 + np.arange(19)]
    return CalibrationTable(t.f_c[keep], t.ar_c[keep])


def flight(n: int) -> SampleBatch:
    rng = np.random.default_rng(0)
    t = np.arange(n) * synthetic.DT
    vel = np.c_[3 * np.sin(t / 7), 2 * np.cos(t / 5), 0.3 * np.sin(t / 3)]
    b, _ = synthetic.flight(vel, 0.2 * t, np.array([2.0, -3.0, 0.1]))
    return SampleBatch(b.time_us, b.q, b.accel_b + rng.normal(scale=0.2, size=(n, 3)), b.vel_n,
                       b.thrust + rng.normal(scale=10, size=b.thrust.shape), b.flags)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()

    table = table_289()
    fit_s, _ = median_time(lambda: fit_wind_model(table, "bench"), args.repeats)
    model = fit_wind_model(table, "bench")
    est = WindEstimator(synthetic.params(), model)

    rows = flight(5000)
    samples = [rows.row(i) for i in range(len(rows))]
    per_step = []
    for _ in range(args.repeats):
        est.reset()
        for s in samples[:200]:      # warm
            est.step(s)
        t0 = time.perf_counter()
        for s in samples:
            est.step(s)
        per_step.append((time.perf_counter() - t0) / len(samples) * 1e6)
    step_us = statistics.median(per_step)

    big = flight(500_000)
    batch_s, _ = median_time(lambda: est.run_batch(big), args.repeats)
    throughput = len(big) / batch_s

    figures = {
        "step_us_median": round(step_us, 2),
        "batch_samples_per_s": round(throughput),
        "fit_289_s": round(fit_s, 3),
    }
    report(
        f"windd core benchmark (median of {args.repeats})",
        [
            ("step() per tick", f"{step_us:.1f} µs", "target ≤ 40 µs"),
            ("batch throughput", f"{throughput:,.0f} samples/s", "target ≥ 500 000 samples/s"),
            ("fit, 289 points + CV", f"{fit_s:.3f} s", "target ≤ 2 s"),
        ],
        figures,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
