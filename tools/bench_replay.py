"""End-to-end replay throughput: a 1-hour 50 Hz .tlog through ``windd replay``'s path.

Synthesises the log (not timed) from windd.synthetic's rigid-body flight — hover while the
yaw turns slowly, in a wind that steps through 0–8 m/s, with IMU, velocity and RPM noise —
as MAVLink 2 records the way MAVProxy writes them: HIGHRES_IMU, ATTITUDE,
LOCAL_POSITION_NED and ESC_TELEMETRY_1_TO_4 at 50 Hz, HEARTBEAT at 1 Hz. Then times
``windd.evaluation.replay.replay`` + ``write_outputs`` (decode, align, estimate, write
estimates.csv) and, separately, the estimator alone (``run_batch`` on the aligned ticks).

Targets: replay_1h_s ≤ 20 s; estimator_samples_per_s ≥ 500 000.
Usage: python tools/bench_replay.py [--minutes 60] [--keep PATH] [--repeats 3]
Last line of output: one JSON object.
"""

from __future__ import annotations

import argparse
import os
import struct
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MAVLINK20", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tools.bench_common import median_time, report
from windd import synthetic
from windd.config import load_vehicle
from windd.core.estimator import WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.evaluation.replay import replay, write_outputs

ROOT = Path(__file__).resolve().parents[1]
VEHICLE = ROOT / "configs" / "vehicles" / "sim-m300.yaml"
BOOT_US = 5_000_000
UNIX0_US = 1_700_000_000_000_000


def synth_flight(seconds: float, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Telemetry arrays at 50 Hz: t_us, roll/pitch/yaw, accel_b, vel_n, rpm (noisy)."""
    rng = np.random.default_rng(seed)
    n = int(seconds / synthetic.DT)
    t = np.arange(n) * synthetic.DT
    speed = 8.0 * (np.floor(t / 120.0) % 9) / 8.0                  # 0..8 m/s, 2 min steps
    towards = np.radians(40.0) + 0.3 * np.sin(t / 300.0)
    wind = np.c_[speed * np.cos(towards), speed * np.sin(towards), 0.1 * np.sin(t / 50.0)]
    yaw = np.radians(10.0) * np.floor(t / 20.0)                    # +10° every 20 s
    vel = np.zeros((n, 3))
    b, _ = synthetic.flight(vel, yaw, wind, t0_us=BOOT_US)
    q = b.q
    roll = np.arctan2(2 * (q[:, 0] * q[:, 1] + q[:, 2] * q[:, 3]),
                      1 - 2 * (q[:, 1] ** 2 + q[:, 2] ** 2))
    pitch = np.arcsin(np.clip(2 * (q[:, 0] * q[:, 2] - q[:, 3] * q[:, 1]), -1, 1))
    yw = np.arctan2(2 * (q[:, 0] * q[:, 3] + q[:, 1] * q[:, 2]),
                    1 - 2 * (q[:, 2] ** 2 + q[:, 3] ** 2))
    acc = b.accel_b + rng.normal(scale=0.15, size=(n, 3))
    v = b.vel_n + rng.normal(scale=0.03, size=(n, 3))
    rpm = np.round(b.thrust + rng.normal(scale=8.0, size=b.thrust.shape))
    return b.time_us, roll, pitch, yw, acc, v, rpm


def write_tlog(path: Path, seconds: float) -> int:
    """Write the synthetic flight as a .tlog; returns the number of messages."""
    t_us, roll, pitch, yaw, acc, vel, rpm = synth_flight(seconds)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    ts = struct.Struct(">Q")
    n = 0
    chunk: list[bytes] = []
    with path.open("wb") as fh:
        for i in range(len(t_us)):
            t = int(t_us[i])
            ms = t // 1000
            recs = [
                mavlink.MAVLink_highres_imu_message(
                    t, acc[i, 0], acc[i, 1], acc[i, 2], 0, 0, 0, 0, 0, 0, 0, 0, 0, 25.0,
                    0x1FFF, 0),
                mavlink.MAVLink_attitude_message(ms, roll[i], pitch[i], yaw[i], 0, 0, 0),
                mavlink.MAVLink_local_position_ned_message(ms, 0, 0, -3.0, vel[i, 0],
                                                           vel[i, 1], vel[i, 2]),
                mavlink.MAVLink_esc_telemetry_1_to_4_message(
                    [30] * 4, [2400] * 4, [1200] * 4, [0] * 4,
                    [int(x) for x in rpm[i]], [i % 1000] * 4),
            ]
            if i % 50 == 0:
                recs.append(mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3))
            stamp = ts.pack(UNIX0_US + t)
            for m in recs:
                chunk.append(stamp + m.pack(mav))
            n += len(recs)
            if len(chunk) > 50_000:
                fh.write(b"".join(chunk))
                chunk.clear()
        fh.write(b"".join(chunk))
    return n


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0)
    ap.add_argument("--keep", type=Path, help="write/reuse the synthetic .tlog here")
    ap.add_argument("--repeats", type=int, default=5,
                    help="repeats of the estimator timing (best is reported)")
    args = ap.parse_args(argv)
    seconds = args.minutes * 60.0
    vehicle = load_vehicle(VEHICLE)
    model = fit_wind_model(synthetic.tunnel_table(yaw_step_deg=15.0, noise=0.05), vehicle.name,
                           horizontal_input=vehicle.observer.horizontal_input)
    with tempfile.TemporaryDirectory() as tmp:
        tlog = args.keep or Path(tmp) / "bench-1h.tlog"
        n_msgs = None
        if not tlog.exists():
            t0 = time.perf_counter()
            n_msgs = write_tlog(tlog, seconds)
            print(f"wrote {tlog}: {n_msgs} messages, {tlog.stat().st_size / 1e6:.1f} MB in "
                  f"{time.perf_counter() - t0:.1f} s", file=sys.stderr)
        t0 = time.perf_counter()
        res = replay(tlog, vehicle, model)
        write_outputs(res, Path(tmp) / "out")
        replay_s = time.perf_counter() - t0
        samples = res.samples
        est = WindEstimator(vehicle.estimator_params(), model)
        _, runs = median_time(lambda: est.run_batch(samples), args.repeats)
        est_s = min(runs)  # best of N: the machine is shared, contention only adds time
    n = len(samples)
    rate = n / est_s
    scale = 60.0 / args.minutes
    rows = [
        ("log", f"{args.minutes:g} min, {n} ticks", ""),
        ("replay end to end", f"{replay_s:.2f} s", "≤ 20 s for 1 h"),
        ("  decode", f"{res.timings['read_s']:.2f} s", ""),
        ("  align", f"{res.timings['align_s']:.2f} s", ""),
        ("  estimate", f"{res.timings['estimate_s']:.2f} s", ""),
        ("  write csv", f"{replay_s - res.timings['total_s']:.2f} s", ""),
        ("estimator alone", f"{rate:,.0f} samples/s", "≥ 500,000"),
        ("valid ticks", f"{int(res.estimates.valid.sum())}", ""),
    ]
    report("windd replay benchmark", rows, {
        "replay_1h_s": round(replay_s * scale, 3),
        "estimator_samples_per_s": round(rate),
    })
    return 0


if __name__ == "__main__":
    sys.exit(main())
