"""The first valid estimates after a (re)start are as good as σ says: the observers and the
dynamic filter start from the running mean of their inputs, not from one noisy sample they
would forget only with their time constants (the first estimate after an uplink outage was
5.4 σ off). Step and batch agree on it."""

from __future__ import annotations

import numpy as np
import pytest

from tests.service.harness import MODEL, VEHICLE
from windd.config import load_vehicle
from windd.core.estimator import WindEstimator
from windd.core.telemetry import SampleBatch, SampleFlag
from windd.model_file import load_model
from windd.pipeline.run import align_log, read_vehicle_log
from windd.pipeline.truth import load_truth
from windd.sim.offline import run_offline
from windd.sim.vehicle import SimVehicle

PERIOD = 15 * 50  # a restart every 15 s (ticks)


@pytest.fixture(scope="module")
def restarts(tmp_path_factory):
    """A calm tunnel hover (2 m/s) whose inputs drop out for 0.6 s every 15 s."""
    out = tmp_path_factory.mktemp("tunnel")
    vehicle = SimVehicle(scenario="tunnel-sweep", airframe="m300", seed=3)
    vehicle.advance_to(vehicle.time_us + 1_480_000_000)
    run_offline("tunnel-sweep", out, seed=3, duration_s=200.0, vehicle=vehicle)
    v = load_vehicle(VEHICLE)
    b = align_log(read_vehicle_log(out / "flight.tlog", v), v.filter.rate_hz)
    flags = b.flags.copy()
    for k in range(200, len(b), PERIOD):
        flags[k:k + 30] |= int(SampleFlag.STALE_IMU)
    b = SampleBatch(b.time_us, b.q, b.accel_b, b.vel_n, b.thrust, flags, b.thrust_kind)
    return v, b, load_truth(out / "truth.csv").wind_at(b.time_us)


def test_the_first_valid_estimates_after_a_restart_are_within_3_sigma(restarts):
    v, b, truth = restarts
    e = WindEstimator(v.estimator_params(), load_model(MODEL, vehicle=v.name)).run_batch(b)
    err = np.abs(e.wind_n - truth)
    z = np.maximum(np.maximum(err[:, 0], err[:, 1]) / e.sigma_h, err[:, 2] / e.sigma_v)
    firsts = []
    for k in range(200, len(b) - 400, PERIOD):
        seg = np.flatnonzero(e.valid[k + 30:k + 30 + 250]) + k + 30
        assert len(seg) > 100, "no valid estimate after the restart"
        firsts.append(float(z[seg[:50]].max()))  # the first second of validity
    assert len(firsts) >= 10
    assert max(firsts) < 3.0, np.round(firsts, 2)


def test_step_and_batch_agree_across_restarts(restarts):
    v, b, _ = restarts
    n = 3 * PERIOD
    part = SampleBatch(b.time_us[:n], b.q[:n], b.accel_b[:n], b.vel_n[:n], b.thrust[:n],
                       b.flags[:n], b.thrust_kind)
    est = WindEstimator(v.estimator_params(), load_model(MODEL, vehicle=v.name))
    batch = est.run_batch(part)
    steps = [est.step(part.row(i)) for i in range(n)]
    w = np.array([s.wind_n for s in steps])
    f = np.array([s.force_c for s in steps])
    np.testing.assert_allclose(w, batch.wind_n, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose(f, batch.force_c, atol=1e-9, equal_nan=True)
    assert [int(s.flags) for s in steps] == [int(x) for x in batch.flags]
