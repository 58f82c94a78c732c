"""Every flight draws its own errors from (seed, scenario, flight, controller); the airframe's
constant properties stay the same on every flight."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from windd.sim.seeding import FlightKey, text_words
from windd.sim.vehicle import SimVehicle

SLOW = ("tilt_n", "tilt_e", "yaw", "bias_x", "bias_y", "bias_z", "vel_n", "vel_e", "vel_d",
        "pos_n", "pos_e", "pos_d")


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    return float(np.dot(a, b) / np.sqrt(np.dot(a, a) * np.dot(b, b)))


def test_calibration_and_validation_flights_with_one_seed_draw_independent_errors() -> None:
    """The tilt-error trajectories of tunnel-sweep and tunnel-validation used to be the same
    draw; now their slow error processes (tilt, heading, IMU offset, velocity and position
    errors) are uncorrelated."""
    cal, val = SimVehicle("tunnel-sweep", seed=0), SimVehicle("tunnel-validation", seed=0)
    n = min(len(cal.sensors.slow), len(val.sensors.slow))
    for k, name in enumerate(SLOW):
        a, b = cal.sensors.slow[:n, k], val.sensors.slow[:n, k]
        assert not np.allclose(a, b), name
    # the fast-varying ones (τ ≤ 20 s over 330 s: ~16 independent stretches) decorrelate
    for k in (0, 1, 6, 7, 8):
        assert abs(_corr(cal.sensors.slow[:n, k], val.sensors.slow[:n, k])) < 0.6, SLOW[k]
    assert cal.sensors.gyro_bias != val.sensors.gyro_bias


def test_the_same_key_reproduces_and_any_other_field_changes_the_draws() -> None:
    def draws(**kw) -> np.ndarray:
        v = SimVehicle(**{"scenario": "outdoor-hover", "seed": 3, **kw})
        v.advance_to(v.time_us + 300_000)
        imu = v.imu().accel_b
        return np.concatenate([v.sensors.slow[:50].ravel(), imu, v.truth().wind_n,
                               [v.setup.wind.towards_deg]])

    ref = draws()
    np.testing.assert_array_equal(ref, draws())
    np.testing.assert_array_equal(ref, draws(flight=0, controller="baseline"))
    for other in (dict(seed=4), dict(flight=1), dict(controller="soft"),
                  dict(scenario="outdoor-circle")):
        assert not np.array_equal(ref, draws(**other)), other


def test_outdoor_wind_and_gusts_are_drawn_per_flight() -> None:
    a = SimVehicle("outdoor-hover", seed=0, flight=0).setup.wind
    b = SimVehicle("outdoor-hover", seed=0, flight=1).setup.wind
    assert a.towards_deg != b.towards_deg
    assert [g.t_s for g in a.gusts] != [g.t_s for g in b.gusts]


def test_the_imu_units_fixed_offset_is_the_airframes_on_every_flight() -> None:
    """Per-flight IMU offsets scatter around the unit's fixed offset, which a calibration
    may learn; the turn-on offset is redrawn on each flight."""
    biases = np.array([SimVehicle("indoor-hover", seed=0, flight=k).sensors.slow[0, 3:6]
                       for k in range(40)])
    v = SimVehicle("indoor-hover")
    sp = v.airframe.sensors
    spread = np.hypot(sp.accel_bias, sp.accel_bias_gm)
    np.testing.assert_allclose(biases.mean(axis=0), sp.accel_bias_unit,
                               atol=4 * spread / np.sqrt(40))
    assert np.all(biases.std(axis=0) > 0.5 * spread)
    assert np.all(biases.std(axis=0) < 1.6 * spread)


def test_the_flight_key_hash_does_not_depend_on_pythons_salted_hash() -> None:
    code = ("from windd.sim.seeding import FlightKey; "
            "print(FlightKey(5, 'tunnel-sweep', 2, 'soft').entropy('sensors'))")
    outs = set()
    for salt in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": salt}
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env=env, check=True)
        outs.add(r.stdout.strip())
    assert outs == {str(FlightKey(5, "tunnel-sweep", 2, "soft").entropy("sensors"))}
    assert text_words("a") != text_words("b")


@pytest.mark.parametrize("bad", [dict(seed=-1), dict(flight=-1), dict(seed=2**64)])
def test_flight_key_rejects_out_of_range_fields(bad: dict) -> None:
    with pytest.raises(ValueError):
        FlightKey(**{"seed": 0, "scenario": "x", **bad})
