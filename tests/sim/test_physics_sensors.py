"""Sensors: noise levels as configured, ESC rate and quantisation, estimator lag and
error, and the disturbance observer's force noise at still-air hover (paper: 0.07–0.35 N)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from windd.config import load_vehicle
from windd.core.frames import quat_to_dcm_batch
from windd.core.observer import measured_force_batch, observe_batch
from windd.core.thrust import RpmThrust
from windd.sim.airframes import AIRFRAMES, G0
from windd.sim.record import fly
from windd.sim.scenarios import ROTATION_END_S, TAKEOFF_HOVER_S
from windd.sim.vehicle import SimVehicle

AFTER_TURN_S = ROTATION_END_S + 5.0
"""The validation hovers open with a 360° turn: steady-hover statistics from after it."""


@pytest.fixture(scope="module")
def hover():
    return fly("indoor-hover", rate_hz=50.0)


def test_accel_noise_as_configured(hover) -> None:
    rec = hover
    v = rec.vehicle
    sp = v.airframe.sensors
    late = rec["t_s"] > AFTER_TURN_S
    true_b = np.einsum("nji,nj->ni", quat_to_dcm_batch(rec["true_q"][late]),
                       rec["acc_n"][late] - np.array([0, 0, G0]))
    err = rec["accel_b"][late] - true_b
    om = rec["true_rpm"][late].mean() / v.airframe.rpm_max / v.sensors.omega_hover
    expected = np.hypot(sp.accel_white, np.asarray(sp.accel_vib) * om * om)
    np.testing.assert_allclose(err.std(axis=0), expected, rtol=0.15)
    spread = 5 * np.hypot(sp.accel_bias, sp.accel_bias_gm)
    assert (np.abs(err.mean(axis=0) - np.asarray(sp.accel_bias_unit)) < spread).all()


def test_vibration_noise_grows_with_rotor_speed() -> None:
    v = SimVehicle("indoor-hover")
    v.advance_to(v.time_us + 2_000_000)
    base = np.std([v.imu().accel_b for _ in range(400)], axis=0)
    for i in range(v.airframe.n_rotors):
        v.dyn.omega[i] *= 1.3
    fast = np.std([v.imu().accel_b for _ in range(400)], axis=0)
    assert np.all(fast > 1.3 * base)


def test_esc_rate_quantisation_and_noise(hover) -> None:
    rec = hover
    v = rec.vehicle
    sp = v.airframe.sensors
    rpm = rec["rpm"]
    steps = np.round(rpm / sp.rpm_quantum)
    assert np.allclose(np.round(steps * sp.rpm_quantum), rpm)
    changes = np.count_nonzero(np.any(np.diff(rpm, axis=0) != 0, axis=1))
    n_updates = (rec["t_s"][-1] - rec["t_s"][0]) * sp.esc_rate_hz
    assert changes == pytest.approx(n_updates, rel=0.1)  # held between updates at 40 Hz
    err = (rpm - rec["true_rpm"])[rec["t_s"] > AFTER_TURN_S]
    expected = math.sqrt(sp.rpm_white**2 + sp.rpm_quantum**2 / 12)
    assert err.std() == pytest.approx(expected, rel=0.3)


def test_attitude_error_is_a_few_tenths_of_a_degree(hover) -> None:
    rec = hover
    z_est = quat_to_dcm_batch(rec["q"])[:, :, 2]
    z_true = quat_to_dcm_batch(rec["true_q"])[:, :, 2]
    tilt_err = np.degrees(np.arccos(np.clip(np.sum(z_est * z_true, axis=1), -1, 1)))
    assert 0.05 < tilt_err.mean() < 1.0
    r_est = quat_to_dcm_batch(rec["q"])
    yaw_est = np.arctan2(r_est[:, 1, 0], r_est[:, 0, 0])
    yaw_err = np.degrees(np.angle(np.exp(1j * (yaw_est - rec["true_yaw"]))))
    assert 0.1 < np.abs(yaw_err).mean() < 5.0


def test_velocity_noise_and_lag() -> None:
    rec = fly("indoor-translation", rate_hz=50.0, duration_s=TAKEOFF_HOVER_S + 40.0)
    sp = rec.vehicle.airframe.sensors
    x, y = rec["true_vel_n"][:, 0], rec["vel_n"][:, 0]
    lags = signal.correlation_lags(len(y), len(x))
    lag = lags[np.argmax(signal.correlate(y - y.mean(), x - x.mean()))] / 50.0
    assert lag == pytest.approx(sp.vel_lag_s, abs=0.03)
    still = fly("indoor-hover", rate_hz=50.0, duration_s=AFTER_TURN_S + 25.0)
    err = (still["vel_n"] - still["true_vel_n"])[still["t_s"] > AFTER_TURN_S]
    expected = np.hypot(sp.vel_white, sp.vel_gm)
    np.testing.assert_allclose(err.std(axis=0), expected, rtol=0.4)


def _dob_error(rec, vehicle_file: str, gain: float) -> np.ndarray:
    cfg = load_vehicle(vehicle_file)
    thrust = RpmThrust(tuple(cfg.thrust.rpm.coefficients_n), cfg.thrust.rpm.rpm_max)
    u = thrust.total_batch(rec["rpm"])
    f_meas = measured_force_batch(quat_to_dcm_batch(rec["q"]), rec["accel_b"], u, cfg.mass_kg)
    f_hat = observe_batch(f_meas, cfg.mass_kg, (gain, gain, gain), 0.02)
    return (f_hat - rec["fe_n"])[rec["t_s"] > AFTER_TURN_S]


def test_observer_force_noise_at_still_air_hover_matches_the_paper(hover) -> None:
    err = _dob_error(hover, str(AIRFRAMES["m300"].vehicle_file), 13.0)
    sd = err.std(axis=0)
    assert np.all(sd > 0.07) and np.all(sd < 0.35), sd
    assert sd[2] > sd[0]  # the vertical axis is the noisiest, as in the paper's table


@pytest.mark.parametrize("seed", [1, 2])
def test_observer_noise_in_range_for_other_seeds(seed: int) -> None:
    rec = fly("indoor-hover", seed=seed, rate_hz=50.0, duration_s=AFTER_TURN_S + 55.0)
    sd = _dob_error(rec, str(AIRFRAMES["m300"].vehicle_file), 13.0).std(axis=0)
    assert np.all(sd > 0.07) and np.all(sd < 0.35), sd


def test_the_attitude_estimate_takes_part_of_the_accel_offset_as_tilt(monkeypatch) -> None:
    """An EKF levelled on the accelerometer reads a forward offset b as nose-up pitch b/g
    and a leftward one as right roll (a share κ of it)."""
    import dataclasses

    from windd.sim import airframes

    base = airframes.AIRFRAMES["m300"]
    spec = dataclasses.replace(base.sensors, accel_bias_unit=(0.3, -0.2, 0.0), accel_bias=0.0,
                               accel_bias_gm=0.0, tilt_err_const_deg=0.0,
                               tilt_err_gm_deg=(0.0, 0.0))
    monkeypatch.setitem(airframes.AIRFRAMES, "m300",
                        dataclasses.replace(base, sensors=spec))
    rec = fly("vertical-sweep", rate_hz=20.0, duration_s=20.0)   # a hover, nose north
    r_est, r_true = quat_to_dcm_batch(rec["q"]), quat_to_dcm_batch(rec["true_q"])
    # tilt error about north (roll-like) and east (pitch-like): R_err = R_est R_trueᵀ
    r_err = np.einsum("nij,nkj->nik", r_est, r_true)
    theta_n, theta_e = r_err[:, 2, 1].mean(), -r_err[:, 2, 0].mean()
    k = spec.tilt_from_accel_bias / G0
    assert rec["true_yaw"].std() < 0.01 and abs(rec["true_yaw"].mean()) < 0.01  # nose north
    assert theta_e == pytest.approx(k * 0.3, rel=0.05)      # forward offset: nose-up
    assert theta_n == pytest.approx(k * 0.2, rel=0.05)      # leftward offset: roll right
    # nose-up: the body z axis (down) leans forward, north at this heading
    dz = r_est[:, 0, 2].mean() - r_true[:, 0, 2].mean()
    assert dz == pytest.approx(math.sin(k * 0.3), rel=0.05)


def test_a_poorer_imu_scales_only_the_per_flight_accelerometer_offset() -> None:
    """``accel_bias_m_s2`` replaces the turn-on offset's SD: the same draws, so the offset
    moves by a constant per axis over the whole flight, and every other error stays."""
    own = SimVehicle("outdoor-hover", "light", seed=3)
    same = SimVehicle("outdoor-hover", "light", seed=3,
                      accel_bias_m_s2=own.airframe.sensors.accel_bias)
    poor = SimVehicle("outdoor-hover", "light", seed=3, accel_bias_m_s2=0.04)
    assert poor.airframe.sensors.accel_bias == 0.04
    np.testing.assert_array_equal(same.sensors.slow, own.sensors.slow)
    d = poor.sensors.slow - own.sensors.slow
    np.testing.assert_array_equal(d[:, [0, 1, 2, *range(6, 12)]], 0.0)
    step = d[:, 3:6]
    np.testing.assert_allclose(step, np.broadcast_to(step[0], step.shape), atol=1e-12)
    assert np.abs(step[0]).max() > 1e-3
    for bad in (-0.01, math.nan, math.inf):
        with pytest.raises(ValueError, match="accel_bias_m_s2"):
            SimVehicle("outdoor-hover", "light", seed=3, accel_bias_m_s2=bad)
