"""The simulated vehicle behind the simulator contract (HELPERS.md): physics, wind,
controller and sensors of one scenario, advanced in fixed physics steps.

Two clocks: *scenario time* ``sim_time_s`` (physics, wind and trajectory run on it; starts
at 0 and never jumps) and *autopilot time* ``time_us`` (µs since boot, as the autopilot
reports it: starts at ``boot_time_us`` of a few seconds and restarts near 0 on
:meth:`reboot`). Readings carry the autopilot time of the physics state they show.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import yaml

from windd.sim.airframes import Airframe, get_airframe
from windd.sim.controller import Controller
from windd.sim.controllers import ControllerGains, get_controller
from windd.sim.dynamics import QuadDynamics
from windd.sim.scenarios import ANEMOMETER_RATE_HZ, SCENARIOS, Scenario
from windd.sim.seeding import DEFAULT_CONTROLLER, FlightKey
from windd.sim.sensors import (
    AttitudeReading,
    EscReading,
    ImuReading,
    PositionReading,
    SensorSuite,
)
from windd.sim.wind_field import WindField, WindSpec

__all__ = [
    "AnemometerReading",
    "AttitudeReading",
    "EscReading",
    "ImuReading",
    "PositionReading",
    "SimVehicle",
    "TruthReading",
]


@dataclass(frozen=True)
class TruthReading:
    """Ground truth at ``time_us`` (NED, SI). ``wind_n`` wind at the vehicle; ``ar_n`` =
    wind − vel; ``fe_n`` external force as the DOB's model defines it,
    f_e = m p̈ + u_nom z_B − m g₀ e₃ with u_nom the *nominal* thrust curve at the true rotor
    speeds (so it contains drag plus the thrust curve's error and inflow effects);
    ``drag_n`` the aerodynamic force alone; ``thrust_n`` the true total thrust;
    ``thrust_nominal_n`` u_nom; ``acc_n`` p̈; ``rpm`` true rotor speeds; ``q`` true
    attitude; ``yaw`` true yaw rad; ``t_s`` scenario time."""

    time_us: int
    t_s: float
    wind_n: np.ndarray
    ar_n: np.ndarray
    fe_n: np.ndarray
    drag_n: np.ndarray
    vel_n: np.ndarray
    pos_n: np.ndarray
    acc_n: np.ndarray
    yaw: float
    q: tuple[float, float, float, float]
    thrust_n: float
    thrust_nominal_n: float
    rpm: np.ndarray


@dataclass(frozen=True)
class AnemometerReading:
    """The ground anemometer's latest sample: ``wind_n`` (3,) NED m/s, down = 0 (2-D
    instrument), 1 s average ending at ``time_us`` (autopilot time base)."""

    time_us: int
    wind_n: np.ndarray


def _file_mass(af: Airframe) -> float:
    with open(af.vehicle_file, encoding="utf-8") as f:
        return float(yaml.safe_load(f)["mass_kg"])


class SimVehicle:
    """One simulated flight of ``scenario`` on ``airframe`` (see module doc)."""

    def __init__(self, scenario: str = "outdoor-hover", airframe: str = "m300",
                 seed: int = 0, physics_hz: float = 400.0,
                 wind: WindSpec | None = None, *, flight: int = 0,
                 controller: str = DEFAULT_CONTROLLER,
                 accel_bias_m_s2: float | None = None) -> None:
        """``wind`` (optional) replaces the scenario's wind, e.g. to fly a pattern in a
        wind of one's choosing; everything else stays as the scenario defines it.
        ``flight``: the flight index (another flight of the same scenario and seed: other
        wind draws, turbulence and sensor errors); ``controller``: the controller variant
        (windd.sim.controllers); ``accel_bias_m_s2`` (optional, ≥ 0) replaces the
        airframe's per-flight accelerometer turn-on offset SD (m/s² per axis,
        SensorSpec.accel_bias): the same vehicle with a poorer or better IMU. Every random
        draw comes from ``key`` = (seed, scenario, flight, controller)."""
        if scenario not in SCENARIOS:
            raise KeyError(f"unknown scenario {scenario!r}; known: {', '.join(SCENARIOS)}")
        self.scenario: Scenario = SCENARIOS[scenario]
        self.gains: ControllerGains = get_controller(controller)
        self.key = FlightKey(seed, scenario, flight, controller)
        self.seed = seed
        self.flight = flight
        self.physics_hz = float(physics_hz)
        self.airframe: Airframe = get_airframe(airframe)
        if accel_bias_m_s2 is not None:
            if not (math.isfinite(accel_bias_m_s2) and accel_bias_m_s2 >= 0):
                raise ValueError(f"accel_bias_m_s2 must be finite and >= 0, got "
                                 f"{accel_bias_m_s2!r}")
            self.airframe = dataclasses.replace(self.airframe, sensors=dataclasses.replace(
                self.airframe.sensors, accel_bias=float(accel_bias_m_s2)))
        self.duration_s = self.scenario.duration_s
        self.setup = self.scenario.build(self.key)
        if wind is not None:
            self.setup = dataclasses.replace(self.setup, wind=wind)
        self.wind_field = WindField(self.setup.wind, self.duration_s,
                                    self.key.sequence("wind"))
        self.dt = 1.0 / self.physics_hz
        self.dyn = QuadDynamics(self.airframe, self.wind_field, self.dt,
                                self.setup.start_p, self.setup.start_yaw,
                                self.key.sequence("dynamics"), self.duration_s)
        self.mass_file_kg = _file_mass(self.airframe)
        self.controller = Controller(self.airframe, self.dyn, self.setup.trajectory,
                                     self.mass_file_kg,
                                     max(1, round(self.physics_hz / 50.0)), self.gains)
        self.sensors = SensorSuite(self.airframe, self.dyn, self.duration_s,
                                   self.key.sequence("sensors"))
        self.boot_time_us = 4_000_000 + (seed % 997) * 1_000
        self._offset_us = self.boot_time_us
        self._anemo_k = -1
        self._anemo: AnemometerReading | None = None

    # --- clocks ---------------------------------------------------------------------
    @property
    def sim_time_s(self) -> float:
        """Scenario time, s (0 at the start; unaffected by reboots)."""
        return self.dyn.t

    @property
    def sim_time_us(self) -> int:
        return round(self.dyn.k * 1e6 / self.physics_hz)

    @property
    def time_us(self) -> int:
        """Autopilot time since boot, µs."""
        return self._offset_us + round(self.dyn.k * 1e6 / self.physics_hz)

    @property
    def done(self) -> bool:
        return self.dyn.t >= self.duration_s - 0.5 * self.dt

    def step(self) -> None:
        """One physics step (1 / physics_hz)."""
        self.controller.update(self.dyn.t)
        self.dyn.step()
        self.sensors.update()

    def advance_to(self, time_us: int) -> None:
        """Step until the autopilot time is at or past ``time_us`` (at most one step past)."""
        dyn, ctrl, sens = self.dyn, self.controller, self.sensors
        k_target = math.ceil((time_us - self._offset_us) * self.physics_hz / 1e6 - 1e-9)
        while dyn.k < k_target:
            ctrl.update(dyn.t)
            dyn.step()
            sens.update()

    def reboot(self) -> None:
        """Autopilot reboot: ``time_us`` restarts near 0 (physics carries on)."""
        self._offset_us = 300_000 - self.sim_time_us

    # --- readings -------------------------------------------------------------------
    def imu(self) -> ImuReading:
        return self.sensors.imu(self.time_us, self.dyn.t)

    def attitude(self) -> AttitudeReading:
        return self.sensors.attitude(self.time_us, self.dyn.t)

    def local_position(self) -> PositionReading:
        return self.sensors.local_position(self.time_us, self.dyn.t)

    def esc(self) -> EscReading:
        return self.sensors.esc(self.time_us, self.dyn.t)

    def servo_pwm(self) -> tuple[int, ...]:
        """PWM µs per rotor the autopilot outputs (from the commanded rotor speeds)."""
        return tuple(self.airframe.omega_to_pwm(o) for o in self.dyn.omega_cmd)

    def truth(self) -> TruthReading:
        d, af = self.dyn, self.airframe
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = d.r
        fx, fy, fz = d.f_aero_b
        dn = r00 * fx + r01 * fy + r02 * fz
        de = r10 * fx + r11 * fy + r12 * fz
        dd = r20 * fx + r21 * fy + r22 * fz
        c0, c1, c2 = af.thrust_nominal
        u_nom = sum(c0 + o * (c1 + o * c2) for o in d.omega)
        k = u_nom - d.thrust_sum
        wn, we, wd = d.wind_n
        vn, ve, vd = d.vn, d.ve, d.vd
        return TruthReading(
            time_us=self.time_us, t_s=d.t, wind_n=np.array(d.wind_n),
            ar_n=np.array([wn - vn, we - ve, wd - vd]),
            fe_n=np.array([dn + k * r02, de + k * r12, dd + k * r22]),
            drag_n=np.array([dn, de, dd]), vel_n=np.array([vn, ve, vd]),
            pos_n=np.array([d.pn, d.pe, d.pd]), acc_n=np.array(d.acc_n),
            yaw=math.atan2(r10, r00), q=(d.qw, d.qx, d.qy, d.qz), thrust_n=d.thrust_sum,
            thrust_nominal_n=u_nom, rpm=np.array(d.omega) * af.rpm_max)

    def setpoint(self) -> tuple[float, ...]:
        """The controller's current trajectory setpoint (see trajectories.Setpoint)."""
        return self.controller.setpoint

    def anemometer(self) -> AnemometerReading | None:
        """Outdoor scenarios: the ground anemometer's latest sample (6 m away, 0.3 Hz,
        1 s averages, 0.05 m/s noise); None indoors, in the tunnel, or before its first
        sample."""
        pos = self.setup.anemometer_p
        if pos is None:
            return None
        k = int(self.dyn.t * ANEMOMETER_RATE_HZ + 1e-9)
        if k != self._anemo_k:
            self._anemo_k = k
            t_k = k / ANEMOMETER_RATE_HZ
            ts = t_k - 1.0 + np.arange(1, 11) * 0.1
            w = self.wind_field.at_batch(ts, np.array(pos)).mean(axis=0)
            rng = np.random.default_rng([*self.key.entropy("anemometer"), k])
            w[:2] += rng.standard_normal(2) * 0.05
            w[2] = 0.0
            self._anemo = AnemometerReading(self._offset_us + round(t_k * 1e6), w)
        return self._anemo
