"""Rigid body, rotors, clocks and reproducibility of the simulated vehicle."""

from __future__ import annotations

import time

import numpy as np
import pytest

from windd.sim.airframes import AIRFRAMES, G0
from windd.sim.record import fly
from windd.sim.scenarios import SCENARIOS
from windd.sim.vehicle import SimVehicle


@pytest.mark.parametrize("airframe", sorted(AIRFRAMES))
def test_hover_thrust_equals_weight(airframe: str) -> None:
    rec = fly("indoor-hover", airframe, duration_s=40.0)
    af = rec.vehicle.airframe
    late = rec["t_s"] > 10.0
    weight = af.mass_kg * G0
    assert abs(rec["thrust_n"][late].mean() - weight) / weight < 2e-3
    assert np.abs(rec["acc_n"][late].mean(axis=0)).max() < 0.01
    # the per-rotor thrust errors make the nominal curve disagree with the truth
    nominal = np.array([sum(af.nominal_thrust(r / af.rpm_max) for r in row)
                        for row in rec["true_rpm"][late]])
    assert abs(nominal.mean() - weight) / weight > 0.01
    # in still-air hover (no inflow) the true static curves carry the weight
    true_static = np.array([sum(af.rotor_thrust_true(i, r / af.rpm_max)
                                for i, r in enumerate(row)) for row in rec["true_rpm"][late]])
    assert abs(true_static.mean() - weight) / weight < 2e-3


def test_motor_lag_is_first_order() -> None:
    v = SimVehicle("indoor-hover")
    d = v.dyn
    tau = v.airframe.motor_tau_s
    start = d.omega[0]
    d.omega_cmd[0] = start + 0.05
    steps = round(tau * v.physics_hz)
    for _ in range(steps):
        d.step()
    frac = (d.omega[0] - start) / 0.05
    assert frac == pytest.approx(1 - np.exp(-1), abs=0.02)


def test_same_seed_same_flight_other_seed_differs() -> None:
    a = fly("outdoor-hover", seed=3, duration_s=15.0)
    b = fly("outdoor-hover", seed=3, duration_s=15.0)
    c = fly("outdoor-hover", seed=4, duration_s=15.0)
    for key in ("accel_b", "q", "rpm", "vel_n", "wind_n", "fe_n"):
        np.testing.assert_array_equal(a[key], b[key])
        assert not np.array_equal(a[key], c[key])


def test_physics_does_not_depend_on_how_often_sensors_are_read() -> None:
    quiet = SimVehicle("outdoor-hover", seed=1)
    busy = SimVehicle("outdoor-hover", seed=1)
    end = quiet.time_us + 5_000_000
    quiet.advance_to(end)
    while busy.time_us < end:
        busy.advance_to(min(busy.time_us + 7_000, end))
        busy.imu(), busy.attitude(), busy.local_position(), busy.esc(), busy.anemometer()
    assert quiet.time_us == busy.time_us
    np.testing.assert_array_equal(quiet.truth().pos_n, busy.truth().pos_n)
    np.testing.assert_array_equal(quiet.truth().fe_n, busy.truth().fe_n)


def test_clock_advance_and_reboot() -> None:
    v = SimVehicle("indoor-hover", physics_hz=400.0)
    t0 = v.time_us
    assert 1_000_000 < t0 < 10_000_000
    v.advance_to(t0 + 1_234_567)
    assert t0 + 1_234_567 <= v.time_us < t0 + 1_234_567 + 2_500
    assert v.imu().time_us == v.time_us
    sim_before = v.sim_time_s
    v.reboot()
    assert 0 <= v.time_us < 1_000_000
    v.step()
    assert v.sim_time_s > sim_before
    v.advance_to(v.time_us + 100_000)
    assert v.time_us < 1_000_000


def test_done_after_duration() -> None:
    v = SimVehicle("indoor-hover")
    v.advance_to(v.time_us + int(v.duration_s * 1e6) - 10_000)
    assert not v.done
    v.advance_to(v.time_us + 20_000)
    assert v.done


def test_scenarios_are_documented() -> None:
    required = {"tunnel-sweep", "tunnel-sweep-short", "vertical-sweep", "tunnel-validation",
                "outdoor-hover", "indoor-figure8", "indoor-translation", "outdoor-circle",
                "outdoor-free"}
    assert required <= set(SCENARIOS)
    for s in SCENARIOS.values():
        assert len(s.description) > 40
        assert s.purpose in ("calibration", "validation")
        setup = s.build(0)
        assert setup.trajectory.duration <= s.duration_s + 1e-6
        assert (setup.anemometer_p is not None) == s.outdoor
    assert 1.5 * 3600 < SCENARIOS["tunnel-sweep"].duration_s < 2.2 * 3600
    assert SCENARIOS["tunnel-sweep-short"].duration_s <= 600


def test_physics_is_not_pathologically_slow() -> None:
    """The 400 Hz physics in CPU time of this thread, with room for a machine three times
    slower than the 60× real-time target (its figure: tools/bench_sim.py). CPU time, not
    wall time: a loaded machine preempts the thread without slowing the code."""
    v = SimVehicle("outdoor-hover")
    for _ in range(400):
        v.step()
    n = 8000
    t0 = time.thread_time()
    for _ in range(n):
        v.step()
    cpu = time.thread_time() - t0
    assert n / v.physics_hz / cpu > 15.0


@pytest.mark.parametrize("name", sorted(AIRFRAMES))
def test_vehicle_file_holds_what_a_user_knows_not_the_truth(name: str) -> None:
    from windd.config import load_vehicle

    af = AIRFRAMES[name]
    cfg = load_vehicle(af.vehicle_file)
    assert cfg.name == f"sim-{name}"
    assert cfg.rotors == af.n_rotors
    assert tuple(cfg.thrust.rpm.coefficients_n) == af.thrust_nominal
    assert cfg.mass_kg == pytest.approx(af.mass_kg, rel=0.03)
    assert cfg.mass_kg != af.mass_kg
    assert max(abs(s - 1) for s in af.thrust_scale) > 0.01  # per-rotor truth ≠ nominal
    # the file's PWM curve assumes RPM ∝ throttle; the real ESC map is bent
    t = 0.5
    pwm = af.pwm_min_us + t * (af.pwm_max_us - af.pwm_min_us)
    c = cfg.thrust.pwm.coefficients_n
    file_thrust = c[0] + c[1] * t + c[2] * t * t
    omega_true = af.pwm_omega_max * (t + af.pwm_bend * t * (1 - t))
    assert abs(af.omega_to_pwm(omega_true) - pwm) <= 1
    assert abs(af.nominal_thrust(omega_true) - file_thrust) / file_thrust > 0.03
