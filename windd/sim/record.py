"""Fly a scenario offline and keep everything as arrays (no MAVLink): for tests, analysis
and quick experiments. All readings are taken at one common rate.

``Recording`` arrays (N rows, NED / FRD, SI): ``time_us`` autopilot µs, ``t_s`` scenario s,
``q`` (N, 4) reported attitude, ``accel_b`` (N, 3) IMU, ``gyro_b`` (N, 3), ``pos_n``,
``vel_n`` (N, 3) reported, ``rpm`` (N, R) ESC, ``pwm`` (N, R); truth: ``wind_n``, ``ar_n``,
``fe_n``, ``drag_n``, ``true_vel_n``, ``true_pos_n``, ``acc_n`` (N, 3), ``true_q`` (N, 4),
``true_yaw`` (N,), ``thrust_n`` (N,), ``true_rpm`` (N, R), ``setpoint`` (N, 11); the
controller's commanded collective thrust ``thrust_cmd_n`` (N,) N.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from windd.sim.seeding import DEFAULT_CONTROLLER
from windd.sim.vehicle import SimVehicle


@dataclass(frozen=True)
class Recording:
    """Arrays of one offline flight (see module doc); ``vehicle`` is the finished sim."""

    vehicle: SimVehicle
    arrays: dict[str, np.ndarray]

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key]


def fly(scenario: str, airframe: str = "m300", seed: int = 0, rate_hz: float = 50.0,
        physics_hz: float = 400.0, duration_s: float | None = None, *, flight: int = 0,
        controller: str = DEFAULT_CONTROLLER) -> Recording:
    """Fly ``scenario`` (to its end or for ``duration_s``) sampling every reading at
    ``rate_hz``; ``flight`` and ``controller`` as :class:`SimVehicle`."""
    v = SimVehicle(scenario, airframe, seed, physics_hz, flight=flight, controller=controller)
    end = v.duration_s if duration_s is None else min(duration_s, v.duration_s)
    step_us = round(1e6 / rate_hz)
    cols: dict[str, list] = {k: [] for k in (
        "time_us", "t_s", "q", "accel_b", "gyro_b", "pos_n", "vel_n", "rpm", "pwm",
        "wind_n", "ar_n", "fe_n", "drag_n", "true_vel_n", "true_pos_n", "acc_n", "true_q",
        "true_yaw", "thrust_n", "true_rpm", "setpoint", "thrust_cmd_n")}
    target = v.time_us
    while v.sim_time_s < end - 1e-9:
        target += step_us
        v.advance_to(target)
        imu, att, pos, esc, tr = v.imu(), v.attitude(), v.local_position(), v.esc(), v.truth()
        cols["time_us"].append(v.time_us)
        cols["t_s"].append(v.sim_time_s)
        cols["q"].append(att.q)
        cols["accel_b"].append(imu.accel_b)
        cols["gyro_b"].append(imu.gyro_b)
        cols["pos_n"].append(pos.pos_n)
        cols["vel_n"].append(pos.vel_n)
        cols["rpm"].append(esc.rpm)
        cols["pwm"].append(v.servo_pwm())
        cols["wind_n"].append(tr.wind_n)
        cols["ar_n"].append(tr.ar_n)
        cols["fe_n"].append(tr.fe_n)
        cols["drag_n"].append(tr.drag_n)
        cols["true_vel_n"].append(tr.vel_n)
        cols["true_pos_n"].append(tr.pos_n)
        cols["acc_n"].append(tr.acc_n)
        cols["true_q"].append(tr.q)
        cols["true_yaw"].append(tr.yaw)
        cols["thrust_n"].append(tr.thrust_n)
        cols["true_rpm"].append(tr.rpm)
        cols["setpoint"].append(v.setpoint())
        cols["thrust_cmd_n"].append(v.controller.thrust_cmd_n)
    arrays = {k: np.asarray(x, dtype=np.int64 if k == "time_us" else float)
              for k, x in cols.items()}
    return Recording(v, arrays)
