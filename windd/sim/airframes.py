"""Simulated airframes: the hidden truth behind ``configs/vehicles/sim-*.yaml``.

The vehicle file holds what a user would know (mass on a scale, rotor count, a thrust-stand
curve, a PWM curve). Everything here that is not in that file — per-rotor thrust errors,
drag coefficients, inertia, motor lag, inflow effects, sensor noise — is the simulator's
secret: the estimator must learn its consequences from calibration flights.

Frames: body FRD, rotor positions in metres from the centre of gravity. Rotor order is
ArduPilot's quad-X (1 front-right, 2 back-left, 3 front-left, 4 back-right); ``spin`` is
+1 where the rotor's reaction torque on the body is positive yaw (nose right).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

RHO_AIR = 1.225
"""Air density, kg/m³ (ISA sea level)."""

G0 = 9.80665

_VEHICLES = Path(__file__).resolve().parents[1] / "data" / "vehicles"  # = configs/vehicles, shipped


@dataclass(frozen=True)
class SensorSpec:
    """Autopilot-reported sensor error levels (1-σ unless named otherwise).

    accel: white noise m/s² per output sample (x, y, z) plus vibration noise scaling with
    (mean rotor speed / hover speed)²; bias = the IMU unit's fixed offset ``accel_bias_unit``
    (the same on every flight of the airframe, so a calibration flight learns it, as the
    paper's DOB table shows: −0.27/−0.72/−1.87 N held over a session) + a per-flight
    turn-on offset N(0, accel_bias) per axis + a bounded temperature drift (Gauss-Markov
    σ ``accel_bias_gm``, τ ``accel_bias_tau_s``). A calibrated, warmed-up MEMS IMU repeats to
    ~1 mg between power cycles; an unbounded random walk would have it wander without limit.
    Attitude error: constant N(0, σ) plus a Gauss-Markov part (σ, τ s) for tilt
    (roll, pitch) and yaw, in degrees, plus the tilt the estimator takes from the
    accelerometer's offset: an EKF (PX4 EKF2, ArduPilot EKF3) levels its initial attitude on
    the accelerometer, and with GNSS velocity alone a horizontal accelerometer offset b and a
    tilt error b/g are the same observable in unaccelerated flight — it learns them apart
    only as the vehicle yaws or accelerates. A share ``tilt_from_accel_bias`` of the current
    horizontal offset (turned into NED with the heading) appears as tilt, followed with time
    constant ``tilt_from_accel_tau_s`` when the heading changes. Velocity/position: white
    noise, first-order lag τ, and a slow Gauss-Markov error. ESC: RPM noise, quantum (RPM),
    internal update rate.
    """

    accel_white: tuple[float, float, float] = (0.05, 0.05, 0.07)
    accel_vib: tuple[float, float, float] = (0.09, 0.12, 0.20)
    accel_bias_unit: tuple[float, float, float] = (0.04, -0.06, 0.05)
    accel_bias: float = 0.012
    accel_bias_gm: float = 0.01
    accel_bias_tau_s: float = 1200.0
    accel_lpf_hz: float = 30.0
    gyro_white: float = 0.004
    gyro_bias: float = 0.002
    tilt_err_const_deg: float = 0.15
    tilt_err_gm_deg: tuple[float, float] = (0.10, 0.22)
    tilt_err_tau_s: float = 20.0
    tilt_from_accel_bias: float = 0.8
    tilt_from_accel_tau_s: float = 30.0
    yaw_err_const_deg: float = 1.0
    yaw_err_gm_deg: float = 0.8
    yaw_err_tau_s: float = 60.0
    vel_white: tuple[float, float, float] = (0.03, 0.03, 0.04)
    vel_lag_s: float = 0.08
    vel_gm: float = 0.02
    vel_gm_tau_s: float = 10.0
    pos_white: tuple[float, float, float] = (0.02, 0.02, 0.03)
    pos_lag_s: float = 0.10
    pos_gm: float = 0.25
    pos_gm_tau_s: float = 100.0
    rpm_white: float = 8.0
    rpm_quantum: float = 100.0 / 7.0
    esc_rate_hz: float = 40.0
    imu_temp_c: float = 42.0


@dataclass(frozen=True)
class Airframe:
    """Hidden truth of one simulated quadrotor (SI units; body FRD; see module doc)."""

    name: str
    vehicle_file: Path
    mass_kg: float
    inertia: tuple[float, float, float]
    rotor_xy: tuple[tuple[float, float], ...]
    spin: tuple[int, ...]
    rotor_z: float
    rotor_diameter_m: float
    rpm_max: float
    thrust_nominal: tuple[float, float, float]
    thrust_scale: tuple[float, ...]
    thrust_quad_skew: tuple[float, ...]
    yaw_moment_m: float
    motor_tau_s: float
    cda_body: float
    body_4fold: float
    body_foreaft: float
    body_side: float
    cda_body_z: float
    barrel_cd: float
    barrel_area_m2: float
    barrel_z: float
    rotor_drag: float
    k_axial: float
    k_translift: float
    pwm_min_us: int
    pwm_max_us: int
    pwm_omega_max: float
    pwm_bend: float
    battery_cells: int
    sensors: SensorSpec = field(default_factory=SensorSpec)
    mocap_misalign_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Roll, pitch, yaw (deg, Z-Y-X) of the motion-capture marker frame against the body:
    a marker set is never exactly aligned with the thrust axis. Fixed per airframe."""

    @property
    def n_rotors(self) -> int:
        return len(self.rotor_xy)

    @property
    def disk_area_m2(self) -> float:
        return math.pi * self.rotor_diameter_m**2 / 4

    def rotor_thrust_true(self, i: int, omega: float) -> float:
        """Static thrust (N) of rotor ``i`` at normalised speed Ω (no inflow effects)."""
        c0, c1, c2 = self.thrust_nominal
        return self.thrust_scale[i] * (c0 + c1 * omega + c2 * (1 + self.thrust_quad_skew[i])
                                       * omega * omega)

    def nominal_thrust(self, omega: float) -> float:
        """Per-rotor thrust (N) of the nominal (vehicle-file) curve at normalised speed Ω."""
        c0, c1, c2 = self.thrust_nominal
        return c0 + c1 * omega + c2 * omega * omega

    def nominal_omega(self, thrust_n: float) -> float:
        """Inverse of :meth:`nominal_thrust` (Ω ≥ 0) — what the autopilot's mixer uses."""
        c0, c1, c2 = self.thrust_nominal
        d = c1 * c1 - 4 * c2 * (c0 - thrust_n)
        return max(0.0, (-c1 + math.sqrt(max(d, 0.0))) / (2 * c2))

    def hover_induced_velocity(self) -> float:
        """Momentum-theory induced velocity v_h (m/s) per rotor in hover."""
        t = self.mass_kg * G0 / self.n_rotors
        return math.sqrt(t / (2 * RHO_AIR * self.disk_area_m2))

    def pwm_curve_nominal(self) -> tuple[float, float, float]:
        """PWM→thrust polynomial (ascending, in t=(pwm−min)/(max−min)) a user would fit
        assuming RPM ∝ throttle; the real ESC's throttle→RPM map is bent (``pwm_bend``)."""
        c0, c1, c2 = self.thrust_nominal
        w = self.pwm_omega_max
        return (c0, c1 * w, c2 * w * w)

    def omega_to_pwm(self, omega: float) -> int:
        """PWM µs that the ESC needs for normalised speed Ω (inverse of the bent map
        Ω = Ω_max (t + b t (1 − t)))."""
        b = self.pwm_bend
        y = min(max(omega / self.pwm_omega_max, 0.0), 1.0)
        t = y if b == 0 else ((1 + b) - math.sqrt((1 + b) ** 2 - 4 * b * y)) / (2 * b)
        return round(self.pwm_min_us + t * (self.pwm_max_us - self.pwm_min_us))


def _quad_x(half_diag: float) -> tuple[tuple[float, float], ...]:
    a = half_diag / math.sqrt(2)
    return ((a, a), (-a, -a), (a, -a), (-a, a))


M300 = Airframe(
    name="m300",
    vehicle_file=_VEHICLES / "sim-m300.yaml",
    mass_kg=6.56,  # the file says 6.5: barrel and cabling weighed with the wrong scale
    inertia=(0.30, 0.30, 0.45),
    rotor_xy=_quad_x(0.4475),
    spin=(1, 1, -1, -1),
    rotor_z=-0.08,
    rotor_diameter_m=0.533,
    rpm_max=1.0 / 1.047e-4,
    thrust_nominal=(0.01315, 11.34, 207.0),
    thrust_scale=(1.035, 1.02, 1.04, 1.025),
    thrust_quad_skew=(0.01, -0.015, 0.0, 0.02),
    yaw_moment_m=0.025,
    motor_tau_s=0.05,
    cda_body=0.135,
    body_4fold=0.12,
    body_foreaft=0.08,
    body_side=0.05,
    cda_body_z=0.09,
    barrel_cd=1.47,
    barrel_area_m2=0.1065 * 0.150,
    barrel_z=0.22,
    rotor_drag=0.0032,
    k_axial=0.22,
    k_translift=0.06,
    pwm_min_us=1100,
    pwm_max_us=1950,
    pwm_omega_max=0.42,
    pwm_bend=0.12,
    battery_cells=12,
    mocap_misalign_deg=(0.3, -0.4, 0.6),
)

SMALL = Airframe(
    name="small",
    vehicle_file=_VEHICLES / "sim-small.yaml",
    mass_kg=1.52,
    inertia=(0.011, 0.012, 0.021),
    rotor_xy=_quad_x(0.225),
    spin=(1, 1, -1, -1),
    rotor_z=-0.03,
    rotor_diameter_m=0.254,
    rpm_max=12000.0,
    thrust_nominal=(0.005, 0.6, 15.6),
    thrust_scale=(0.97, 0.985, 0.975, 0.99),
    thrust_quad_skew=(-0.01, 0.0, 0.015, -0.02),
    yaw_moment_m=0.012,
    motor_tau_s=0.025,
    cda_body=0.021,
    body_4fold=0.15,
    body_foreaft=-0.10,
    body_side=0.06,
    cda_body_z=0.02,
    barrel_cd=0.0,
    barrel_area_m2=0.0,
    barrel_z=0.0,
    rotor_drag=0.0060,
    k_axial=0.25,
    k_translift=0.05,
    pwm_min_us=1000,
    pwm_max_us=2000,
    pwm_omega_max=1.0,
    pwm_bend=0.18,
    battery_cells=4,
    sensors=SensorSpec(
        accel_white=(0.06, 0.06, 0.08),
        accel_vib=(0.25, 0.28, 0.40),
        rpm_white=20.0,
        rpm_quantum=100.0 / 7.0,
        esc_rate_hz=50.0,
    ),
    mocap_misalign_deg=(-0.35, 0.25, -0.5),
)

LIGHT = Airframe(
    # ~2.6 kg lab quadrotor: 0.35 m half-diagonal X frame, 10-inch props on 6S, battery and
    # flight stack in a central box, motion-capture markers on short posts; no barrel.
    name="light",
    vehicle_file=_VEHICLES / "sim-light.yaml",
    mass_kg=2.63,  # the file says 2.6: markers and their posts went on after weighing
    inertia=(0.030, 0.033, 0.058),  # four 0.1 kg motors at 0.35 m + a 2 kg central box
    rotor_xy=_quad_x(0.35),
    spin=(1, 1, -1, -1),
    rotor_z=-0.04,
    rotor_diameter_m=0.254,
    rpm_max=10500.0,
    # C_T ≈ 0.11 (static, 10x4.5 prop): T = C_T ρ n² D⁴ ≈ 17.2 N at 10500 RPM; hover Ω ≈ 0.61
    thrust_nominal=(0.004, 0.25, 17.0),
    thrust_scale=(0.965, 0.975, 0.96, 0.97),  # installed: the arm under each prop blocks ~3 %
    thrust_quad_skew=(0.015, -0.01, 0.02, 0.005),
    yaw_moment_m=0.014,
    motor_tau_s=0.035,
    # frontal ≈ 0.04 m² (box, arms, motors, legs) at Cd ≈ 0.9: ≈ 3.2 N at 12 m/s
    cda_body=0.036,
    body_4fold=0.13,
    body_foreaft=-0.07,  # a front camera gimbal: head-on flow (β = π) sees more area
    body_side=0.05,
    cda_body_z=0.04,
    barrel_cd=0.0,
    barrel_area_m2=0.0,
    barrel_z=0.0,
    rotor_drag=0.0055,  # H-force ≈ 1.7 N at 12 m/s and hover thrust
    k_axial=0.24,
    k_translift=0.07,
    pwm_min_us=1000,
    pwm_max_us=2000,
    pwm_omega_max=1.0,
    pwm_bend=0.15,
    battery_cells=6,
    sensors=SensorSpec(
        accel_white=(0.05, 0.05, 0.07),
        accel_vib=(0.18, 0.20, 0.32),
        accel_bias_unit=(-0.05, 0.03, 0.06),
        accel_bias=0.014,
        tilt_err_const_deg=0.18,
        vel_white=(0.025, 0.025, 0.035),
        rpm_white=15.0,
        rpm_quantum=100.0 / 7.0,
        esc_rate_hz=50.0,
    ),
    mocap_misalign_deg=(0.4, 0.3, -0.7),
)

AIRFRAMES: dict[str, Airframe] = {a.name: a for a in (M300, SMALL, LIGHT)}


def get_airframe(name: str) -> Airframe:
    """The airframe called ``name`` (``m300``, ``small`` or ``light``; ``sim-`` prefix
    accepted)."""
    key = name.removeprefix("sim-")
    if key not in AIRFRAMES:
        raise KeyError(f"unknown airframe {name!r}; known: {', '.join(sorted(AIRFRAMES))}")
    return AIRFRAMES[key]
