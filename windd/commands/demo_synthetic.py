"""``windd demo --synthetic``: the estimator alone on a synthetic flight (no simulator, no daemon).

Calibrates the force-to-wind map from synthetic wind-tunnel points (noisy), then streams a
synthetic flight through ``WindEstimator.step()`` tick by tick — hover, then a leg at 4 m/s,
in a wind that turns and strengthens — and prints the true and estimated wind side by side.
(The synthetic flight is the rigid-body equation inverted with a known drag law, plus IMU and
RPM noise: windd.synthetic. The simulated vehicle and the daemon replace it as they land.)
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from windd import synthetic
from windd.core.estimator import WindEstimator
from windd.core.frames import angle_diff_deg, direction_from_deg
from windd.core.model_fit import fit_wind_model
from windd.core.telemetry import SampleBatch


def _flight(seconds: float, rng: np.random.Generator) -> tuple[SampleBatch, np.ndarray]:
    n = int(seconds / synthetic.DT)
    t = np.arange(n) * synthetic.DT
    half = t > seconds / 2
    ramp = np.clip((t - seconds / 2) / 5.0, 0, 1)
    vel = np.c_[4.0 * ramp * half, np.zeros(n), np.zeros(n)]
    speed = 3.0 + 2.0 * t / seconds
    turn = np.radians(200 + 60 * t / seconds)                 # direction the wind comes from
    wind = np.c_[-speed * np.cos(turn), -speed * np.sin(turn), 0.2 * np.sin(t / 9)]
    b, _ = synthetic.flight(vel, np.radians(30) + 0.002 * t, wind)
    noisy = SampleBatch(b.time_us, b.q, b.accel_b + rng.normal(scale=0.15, size=(n, 3)),
                        b.vel_n + rng.normal(scale=0.03, size=(n, 3)),
                        b.thrust + rng.normal(scale=8.0, size=b.thrust.shape), b.flags)
    return noisy, wind


def run(args: argparse.Namespace) -> int:
    rng = np.random.default_rng(args.seed)
    table = synthetic.tunnel_table(speeds=tuple(range(11)), yaw_step_deg=15.0, noise=0.08,
                                   seed=args.seed)
    model = fit_wind_model(table, "synthetic", form="auto")
    print(f"calibrated from {len(table.f_c)} synthetic tunnel points: form {model.form}, "
          f"λ = {model.vector.smoothing:g}, vertical degree {model.vertical.degree}, "
          f"CV RMS {model.meta['cv_rms_h_vector']:.3f} m/s per axis")
    batch, wind = _flight(args.seconds, rng)
    est = WindEstimator(synthetic.params(), model)
    print(f"{'t (s)':>6} {'true m/s':>9} {'from °':>7} {'est m/s':>8} {'from °':>7} "
          f"{'err m/s':>8} {'σ_h':>5} {'w_z true/est':>13}")
    errs, derr = [], []
    for i in range(len(batch)):
        e = est.step(batch.row(i))
        if not e.valid:
            continue
        true_sp = math.hypot(wind[i, 0], wind[i, 1])
        err = e.speed_h - true_sp
        d_true = direction_from_deg(wind[i, 0], wind[i, 1])
        errs.append(err)
        derr.append(angle_diff_deg(e.dir_from_deg, d_true))
        if i % int(5 / synthetic.DT) == 0:
            print(f"{i * synthetic.DT:6.1f} {true_sp:9.2f} {d_true:7.1f} {e.speed_h:8.2f} "
                  f"{e.dir_from_deg:7.1f} {err:+8.2f} {e.sigma_h:5.2f} "
                  f"{-wind[i, 2]:+6.2f}/{-e.wind_n[2]:+5.2f}")
    rmse = math.sqrt(float(np.mean(np.square(errs))))
    drmse = math.sqrt(float(np.mean(np.square(derr))))
    print(f"horizontal speed RMSE {rmse:.3f} m/s, direction RMSE {drmse:.2f}° "
          f"over {len(errs)} valid ticks (w_z shown positive up)")
    return 0
