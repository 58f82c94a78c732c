"""Physical bounds of the decoded MAVLink inputs (a frame beyond them is ``out_of_range``)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class InputLimits:
    """Physical bounds of the decoded inputs; a message beyond them is ``out_of_range``.

    ``accel_max_m_s2``: largest |specific force| (HIGHRES_IMU, m/s², 3-D magnitude);
    ``accel_xy_max_m_s2``: largest |body x| and |body y| specific force, and largest
    downward (+z) one (m/s²: a multirotor's thrust pulls along −z, so x, y and +z carry only
    aerodynamic force and vibration);
    ``speed_max_m_s``: largest |ground velocity| (LOCAL_POSITION_NED, m/s, 3-D magnitude);
    ``rpm_max``: largest rotor speed (rev/min; negative is refused too);
    ``pwm_min_us`` / ``pwm_max_us``: accepted servo pulse range (µs; 0 = output off is
    accepted as well). The defaults are the widest any airframe needs (log readers without a
    vehicle); the daemon and replay use the vehicle's own (``VehicleConfig.input_limits``).
    """

    accel_max_m_s2: float = 400.0
    accel_xy_max_m_s2: float = 400.0
    speed_max_m_s: float = 150.0
    rpm_max: float = 100_000.0
    pwm_min_us: float = 400.0
    pwm_max_us: float = 2600.0
