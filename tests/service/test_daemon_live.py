"""The daemon against the simulated vehicle over loopback, both autopilot flavours.

One live run per flavour shows: WIND_COV reaches a ground station with the vehicle's system
id and component 191; the companion's HEARTBEAT is MAV_TYPE_ONBOARD_CONTROLLER /
MAV_AUTOPILOT_INVALID; every SET_MESSAGE_INTERVAL request was acknowledged; and in a steady
8 m/s wind-tunnel hover (tunnel-validation, a seed other than the calibration flights') the
estimate converges to the truth.

Tolerance. Besides the IMU's fixed offset (which calibration learns), the simulator draws a
per-flight accelerometer offset and drift (SensorSpec.accel_bias, accel_bias_gm: together
σ ≈ 0.016 m/s² per axis), i.e. a force bias of σ_F = m·0.016 ≈ 0.1 N that no calibration of
another flight can know. Across the wind it turns the force direction by σ_F/|F|, i.e.
σ ≈ V·σ_F/|F| in m/s; along it, ∂V/∂F·σ_F (smaller). With |F| at the test speed taken from
the model's own training table, the converged horizontal error must be within
3·√2·V·σ_F/|F| (≈ 0.4 m/s at 8 m/s) and the vertical within 0.5 m/s, and the estimate must
have settled (5-s SD < 0.3 m/s per axis).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from tests.service.harness import (
    MODEL,
    DaemonThread,
    GcsListener,
    daemon_config,
    sim_vehicle,
    truth_at,
    wait_for,
)
from windd.model_file import load_model
from windd.sim.airframes import SensorSpec
from windd.sim.scenarios import ROTATION_END_S

# tunnel-validation: 8 m/s hold from scenario time 224 s to 244 s after the opening turn
# (ramps 6 s, holds 20 s).
START_S, RUN_S, SPEED = ROTATION_END_S + 225.0, 13.0, 8.0
G_MASS = 6.5
ACCEL_BIAS = math.hypot(SensorSpec.accel_bias, SensorSpec.accel_bias_gm)


def _tolerance_h() -> float:
    m = load_model(MODEL)
    ar = np.hypot(m.table.ar_c[:, 0], m.table.ar_c[:, 1])
    near = np.abs(ar - SPEED) < 0.5
    f = float(np.mean(np.hypot(m.table.f_c[near, 0], m.table.f_c[near, 1])))
    return 3.0 * math.sqrt(2.0) * SPEED * G_MASS * ACCEL_BIAS / f


@pytest.mark.timeout(360)
@pytest.mark.parametrize("flavour", ["ardupilot", "px4"])
def test_live_flavour(tmp_path, flavour):
    out = tmp_path / "sim"
    gcs = GcsListener()
    try:
        with sim_vehicle(out, seed=11, flavour=flavour, start_s=START_S,
                         duration_s=RUN_S + 5) as (port, _box):
            cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 10.0})
            with DaemonThread(cfg, tmp_path / "daemon.log") as d:
                assert wait_for(lambda: len([w for w in gcs.wind if w.valid]) > 5, 15)
                time.sleep(RUN_S - 5)
                daemon = d.daemon
                assert daemon is not None
                snap = daemon.snapshot()
    finally:
        gcs.close()

    # ids and heartbeat
    assert gcs.wind and {(w.sysid, w.compid) for w in gcs.wind} == {(1, 191)}
    assert (1, 191, 18, 8) in gcs.heartbeats
    # every stream request acknowledged, with the flavour's ESC message
    esc = "ESC_STATUS" if flavour == "px4" else "ESC_TELEMETRY_1_TO_4"
    assert snap["requests"] == {"ATTITUDE": "accepted", "HIGHRES_IMU": "accepted",
                                "LOCAL_POSITION_NED": "accepted", esc: "accepted"}, snap
    assert snap["decoder"]["accepted"].get(esc, 0) > 100
    # WIND_COV rate: 10 Hz (time_usec steps of 100 ms in the autopilot's time base)
    t = np.array([w.time_usec for w in gcs.wind if w.time_usec > 0])
    assert np.median(np.diff(t)) == pytest.approx(100_000, rel=0.05)

    # convergence over the last 5 s of the steady hold
    valid = [w for w in gcs.wind if w.valid]
    tv = np.array([w.time_usec for w in valid])
    last = tv >= tv[-1] - 5_000_000
    est = np.array([w.wind for w in valid])[last]
    true = truth_at(out, tv[last])
    assert np.ptp(true[:, 0]) < 0.5 and abs(true[:, 0].mean() - SPEED) < 0.3  # steady
    err = est.mean(axis=0) - true.mean(axis=0)
    tol = _tolerance_h()
    assert math.hypot(err[0], err[1]) < tol, (err, tol)
    assert abs(err[2]) < 0.5, err
    assert est.std(axis=0).max() < 0.3, est.std(axis=0)
    sig = np.array([w.sigma_h for w in valid])[last]
    assert np.all(np.isfinite(sig)) and np.all(sig > 0)
