"""Named, seeded flight scenarios reproducing the experiments of the paper's section V.

Each :class:`Scenario` has a fixed ``duration_s``, a ``purpose`` ("calibration" —
training data with known wind — or "validation"), ``outdoor`` (a ground anemometer 6 m
away, 0.3 Hz, is the wind truth a real test would have) and a ``description`` for
``windd sim --list``. ``scenario.build(key)`` gives the wind field spec and trajectory of
one flight; the flight's key (:class:`~windd.sim.seeding.FlightKey`: seed, scenario,
flight index, controller) drives the wind's direction, speed and gust timing and the
random legs here, and (elsewhere) turbulence and sensor errors.

Wind-tunnel scenarios: the tunnel blows towards north (+x of NED) with a uniform,
nearly laminar flow (turbulence intensity 0.5 %); the vehicle holds position and turns.

Fan-array scenarios (``fig8-fan-*``, the public dynamic protocol of O'Connell et al. 2022,
*Neural-Fly*): a motion-capture lab with a fan array blowing towards north at a set speed
of 0, 4.2, 8.5 or 12.1 m/s; the fans spin up during a hover (FAN_SPINUP_S), then the vehicle
flies a vertical figure eight along the wind axis, x = 1.25 sin t, z = 0.75 sin 2t (m, t in
s), for FIG8_S s with its nose held into the wind. The log holds the whole flight, pre-roll
hover included (the figure eight starts at FAN_PREROLL_S).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from windd.mission.items import Home, MissionItem, pattern_items
from windd.mission.pattern import PatternSpec, plan_pattern
from windd.sim.mission import mission_builder
from windd.sim.seeding import FlightKey
from windd.sim.trajectories import Builder, Trajectory
from windd.sim.wind_field import Gust, WindSpec

HOVER_P = (0.0, 0.0, -3.0)
ANEMOMETER_DISTANCE_M = 6.0
ANEMOMETER_RATE_HZ = 0.3
D2R = math.pi / 180


@dataclass(frozen=True)
class ScenarioSetup:
    """What a scenario flies: the wind, the trajectory, where the vehicle starts and (for
    outdoor scenarios) where the ground anemometer stands (NED m)."""

    wind: WindSpec
    trajectory: Trajectory
    start_p: tuple[float, float, float]
    start_yaw: float
    anemometer_p: tuple[float, float, float] | None = None


BuildFn = Callable[[np.random.Generator, float], ScenarioSetup]
"""A scenario's builder: (the flight's "scenario" random stream, duration s) → setup."""


@dataclass(frozen=True)
class Scenario:
    """A named experiment; see the module doc."""

    name: str
    description: str
    duration_s: float
    outdoor: bool
    purpose: str
    builder: BuildFn
    mocap: bool = False
    """A motion-capture lab: the offline run also writes flight.csv (mocap attitude and
    velocity, commanded thrust) and wind_nominal.csv (the fan's set speed)."""

    def build(self, key: FlightKey | int = 0) -> ScenarioSetup:
        """The setup of the flight ``key`` (an int: that seed, flight 0, default
        controller)."""
        if not isinstance(key, FlightKey):
            key = FlightKey(key, self.name)
        return self.builder(key.rng("scenario"), self.duration_s)


def _tunnel_wind(speeds: list[float], t_first: float, block_s: float, ramp_s: float
                 ) -> WindSpec:
    kt, ks = [0.0], [0.0]
    t = t_first
    prev = 0.0
    for v in speeds:
        kt += [t, t + ramp_s]
        ks += [prev, v]
        t += ramp_s + block_s
        prev = v
    return WindSpec(knots_t=tuple(kt), knots_speed=tuple(ks), towards_deg=0.0,
                    intensity=(0.005, 0.005, 0.005), lengths_m=(1.5, 1.5, 1.5),
                    u_adv_min=0.5, lateral_range_m=5.0)


def _tunnel_sweep(speeds: list[float], yaw_step_deg: float, hold_s: float, ramp_s: float,
                  settle_s: float = 10.0) -> BuildFn:
    n_yaw = round(360 / yaw_step_deg)

    def build(rng: np.random.Generator, duration: float) -> ScenarioSetup:
        b = Builder(HOVER_P, 0.0).hold(settle_s)
        for _ in speeds:
            b.hold(ramp_s, 0.0)
            for k in range(n_yaw):
                b.hold(hold_s, _wrap(k * yaw_step_deg * D2R))
        wind = _tunnel_wind(speeds, settle_s, n_yaw * hold_s, ramp_s)
        return ScenarioSetup(wind, b.build(), HOVER_P, 0.0)

    return build


def _sweep_duration(n_speeds: int, yaw_step_deg: float, hold_s: float, ramp_s: float,
                    settle_s: float = 10.0) -> float:
    return settle_s + n_speeds * (ramp_s + round(360 / yaw_step_deg) * hold_s)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


ROTATION_HOVER_S = 5.0
"""Hover before a validation flight's opening 360° turn (s)."""
ROTATION_S = 30.0
"""The opening 360° yaw turn of every validation flight (s): what an operator flies for an
offset trim in any steady wind, and what lets the in-flight offset filter learn at once."""
ROTATION_END_S = ROTATION_HOVER_S + ROTATION_S


def _with_rotation(b: Builder) -> Builder:
    """A validation flight's opening: hover, then a 360° turn in place."""
    return b.hold(ROTATION_HOVER_S).turn(ROTATION_S, 360.0)


def _validation(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    speeds = [float(v) for v in range(11)]
    b = _with_rotation(Builder(HOVER_P, 30 * D2R))
    b.hold(duration - ROTATION_END_S)
    return ScenarioSetup(_tunnel_wind(speeds, ROTATION_END_S + 10.0, 20.0, 6.0), b.build(),
                         HOVER_P, 30 * D2R)


def _vertical(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    p0 = (0.0, 0.0, -10.0)
    b = Builder(p0, 0.0).hold(10.0).hold(20.0)
    for v in range(1, 6):
        b.constant_speed((0.0, 0.0, -1.0), float(v), 20.0, 2.0, settle=4.0)
        b.constant_speed((0.0, 0.0, 1.0), float(v), 20.0, 2.0, settle=4.0)
    b.hold(max(duration - b.build().duration, 0.0))
    return ScenarioSetup(WindSpec(), b.build(), p0, 0.0)


def _natural_wind(rng: np.random.Generator, duration: float, speed: float,
                  towards_deg: float) -> WindSpec:
    n_g = max(1, int(duration / 90))
    gusts = tuple(Gust(float(rng.uniform(20, duration - 20)), float(rng.uniform(1.0, 2.2)),
                       float(rng.uniform(30, 80)), float(rng.uniform(-0.3, 0.3)))
                  for _ in range(n_g))
    return WindSpec(knots_t=(0.0,), knots_speed=(speed,), towards_deg=towards_deg,
                    vertical_mps=-0.05, sigma=(0.55, 0.45, 0.25),
                    lengths_m=(67.0, 67.0, 10.0), gusts=gusts, lateral_coherence_m=25.0,
                    shear_alpha=0.14, ref_height_m=3.0)


def _anemometer_at(center: tuple[float, float, float], towards_deg: float
                   ) -> tuple[float, float, float]:
    """6 m cross-wind of ``center`` (left of the flow), at the same height."""
    a = (towards_deg - 90) * D2R
    return (center[0] + ANEMOMETER_DISTANCE_M * math.cos(a),
            center[1] + ANEMOMETER_DISTANCE_M * math.sin(a), center[2])


def _outdoor_hover(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    towards = float(rng.uniform(0, 360))
    wind = _natural_wind(rng, duration, float(rng.uniform(2.5, 4.5)), towards)
    b = _with_rotation(Builder(HOVER_P, 0.0)).hold(duration - ROTATION_END_S)
    return ScenarioSetup(wind, b.build(), HOVER_P, 0.0, _anemometer_at(HOVER_P, towards))


def _still_hover(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    b = _with_rotation(Builder(HOVER_P, 0.0)).hold(duration - ROTATION_END_S)
    return ScenarioSetup(WindSpec(), b.build(), HOVER_P, 0.0)


TAKEOFF_HOVER_S = ROTATION_END_S + 5.0
"""Still-air hover (with its 360° turn) at the start of the indoor flights (s): where an
operator marks the bias trim (``windd trim``), as tools/bench_accuracy.py's trimmed rows
do."""


def _figure8(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    p0 = (0.0, 0.0, -1.5)
    b = _with_rotation(Builder(p0, 0.0)).hold(TAKEOFF_HOVER_S - ROTATION_END_S)
    b.figure8(duration - TAKEOFF_HOVER_S - 8.0, 4.0, 4.0, 30.0).hold(8.0)
    return ScenarioSetup(WindSpec(), b.build(), p0, 0.0)


def _translation(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    p0 = (0.0, 0.0, -2.0)
    b = _with_rotation(Builder(p0, 0.0)).hold(TAKEOFF_HOVER_S - ROTATION_END_S)
    for axis, dist, v, a in ((0, 12.0, 5.0, 3.0), (1, 12.0, 5.0, 3.0), (2, -5.0, 2.5, 2.0)):
        p1 = list(p0)
        p1[axis] += dist
        b.move_to(tuple(p1), v, a, settle=3.0)  # type: ignore[arg-type]
        b.move_to(p0, v, a, settle=3.0)
        b.move_to(tuple(p1), v, a, settle=3.0)  # type: ignore[arg-type]
        b.move_to(p0, v, a, settle=3.0)
    b.hold(max(duration - b.build().duration, 0.0))
    return ScenarioSetup(WindSpec(), b.build(), p0, 0.0)


def _circle(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    towards = float(rng.uniform(0, 360))
    wind = _natural_wind(rng, duration, float(rng.uniform(2.0, 4.0)), towards)
    r = 5.0
    start = (HOVER_P[0] + r, HOVER_P[1], HOVER_P[2])
    b = _with_rotation(Builder(start, 0.0)).hold(3.0)
    b.circle(duration - ROTATION_END_S - 11.0, r, 2.5).hold(8.0)
    return ScenarioSetup(wind, b.build(), start, 0.0, _anemometer_at(HOVER_P, towards))


def _free(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    towards = float(rng.uniform(0, 360))
    wind = _natural_wind(rng, duration, float(rng.uniform(2.5, 4.5)), towards)
    anemo = (0.0, 0.0, -3.0)
    b = _with_rotation(Builder(HOVER_P, 0.0))
    # fly around a point 7.5 m from the anemometer, 5–10 m away from it on average
    a = float(rng.uniform(0, 2 * math.pi))
    centre = (7.5 * math.cos(a), 7.5 * math.sin(a))
    b.move_to((centre[0], centre[1], -3.0), 2.0, 1.5).hold(10.0)
    while b.build().duration < duration - 30:
        rr = float(rng.uniform(0, 4.0))
        aa = float(rng.uniform(0, 2 * math.pi))
        target = (centre[0] + rr * math.cos(aa), centre[1] + rr * math.sin(aa),
                  -float(rng.uniform(2.0, 6.0)))
        b.move_to(target, float(rng.uniform(1.0, 5.0)), float(rng.uniform(1.0, 3.0)),
                  settle=float(rng.uniform(0.0, 6.0)), yaw=float(rng.uniform(-math.pi,
                                                                             math.pi)))
        if rng.uniform() < 0.2:
            b.hold(float(rng.uniform(3, 10)), yaw=float(rng.uniform(-math.pi, math.pi)))
    b.hold(max(duration - b.build().duration, 1.0))
    return ScenarioSetup(wind, b.build(), HOVER_P, 0.0, anemo)


FAN_SPEEDS_MPS = (0.0, 4.2, 8.5, 12.1)
"""The fan array's set speeds of the protocol (m/s)."""
FAN_PREROLL_S = 10.0
"""Hover before the figure eight (s): the fans spin up and the controller settles."""
FAN_SPINUP_S = (0.5, 5.0)
"""The fans' set speed ramps linearly from 0 to the set speed between these times (s)."""
FIG8_S = 50.0
"""Length of the figure eight (s), its 1 s phase ramp-in and ramp-out included."""
FAN_HOVER_P = (0.0, 0.0, -1.5)
"""Centre of the figure eight (NED m): 1.5 m above the floor, on the array's axis."""


def fan_wind(speed: float) -> WindSpec:
    """A fan array's flow towards north at set ``speed`` (m/s): spin-up ramp
    (FAN_SPINUP_S), turbulence intensity 2.5 % along and 2 % across with metre-scale eddies
    (the fans' wakes), a residual 0.02 m/s of room draught, lateral coherence of 0.6 m
    (one fan cell), the jet slowing 1.5 %/m downstream and 4 %/m² away from the array's
    centre height."""
    return WindSpec(knots_t=(0.0, *FAN_SPINUP_S), knots_speed=(0.0, 0.0, speed),
                    towards_deg=0.0, sigma=(0.02, 0.02, 0.02),
                    intensity=(0.025, 0.02, 0.02), lengths_m=(1.0, 0.7, 0.7),
                    lateral_coherence_m=0.6, lateral_range_m=3.0, u_adv_min=0.5,
                    ref_height_m=-FAN_HOVER_P[2], decay_per_m=-0.015, core_per_m2=-0.04)


def _fig8_fan(speed: float) -> BuildFn:
    def build(rng: np.random.Generator, duration: float) -> ScenarioSetup:
        yaw = math.pi  # nose into the wind, towards the fans
        b = Builder(FAN_HOVER_P, yaw).hold(FAN_PREROLL_S)
        b.vertical_figure8(FIG8_S, 1.25, 0.75, 1.0, 0.0, ramp=1.0)
        b.hold(max(duration - b.build().duration, 0.0))
        return ScenarioSetup(fan_wind(speed), b.build(), FAN_HOVER_P, yaw)

    return build


def _fan_scenario(speed: float) -> Scenario:
    return Scenario(
        f"fig8-fan-{speed:g}",
        f"Motion-capture lab, fan array at {speed:g} m/s towards north (2-2.5 % turbulence, "
        "metre-scale wakes): vertical figure eight x = 1.25 sin t, z = 0.75 sin 2t along "
        f"the wind axis, nose into the wind, {FIG8_S:g} s after a {FAN_PREROLL_S:g} s "
        "hover while the fans spin up (Neural-Fly protocol). Writes flight.csv (mocap) "
        "and wind_nominal.csv. Calibration and validation.",
        FAN_PREROLL_S + FIG8_S + 3.0, False, "validation", _fig8_fan(speed), mocap=True)


PATTERN_HOME = Home(47.397742, 8.545594, 488.0)
"""Home of the simulated calibration pattern (PX4 SITL's default home)."""


FAST_PASS = PatternSpec(speeds_m_s=(5.0, 6.0, 7.0, 8.0), vertical_speeds_m_s=())
"""A second pass of the pattern's fast legs only (``windd plan-calibration --speeds
5,6,7,8``, no climbs): what the unknown-steady calibration's turbulence warning suggests."""


def pattern_mission(spec: PatternSpec | None = None) -> tuple[list[MissionItem], Home]:
    """The calibration plan the pattern scenarios fly: ``windd plan-calibration``'s default
    (100 m × 100 m box around home, legs at 20 m, climbs 15–60 m) or ``spec``, as PX4
    mission items."""
    return pattern_items(plan_pattern(spec or PatternSpec()), PATTERN_HOME, "px4"), PATTERN_HOME


def _pattern_trajectory(spec: PatternSpec | None = None) -> Builder:
    items, home = pattern_mission(spec)
    return mission_builder(items, home)


def _pattern_duration(spec: PatternSpec | None = None) -> float:
    return math.ceil(_pattern_trajectory(spec).build().duration + 10.0)


def _pattern_setup(wind: WindSpec, anemometer: bool, spec: PatternSpec | None = None
                   ) -> ScenarioSetup:
    b = _pattern_trajectory(spec)
    b.hold(10.0)
    traj = b.build()
    p0 = tuple(traj.setpoint(0.0)[:3])
    anemo = _anemometer_at(p0, wind.towards_deg) if anemometer else None
    return ScenarioSetup(wind, traj, p0, 0.0, anemo)  # type: ignore[arg-type]


def _pattern_still(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    return _pattern_setup(WindSpec(), False)


def _pattern_wind_spec(rng: np.random.Generator) -> WindSpec:
    towards = float(rng.uniform(0, 360))
    return WindSpec(knots_t=(0.0,), knots_speed=(4.0,), towards_deg=towards,
                    vertical_mps=-0.05, sigma=(0.35, 0.3, 0.15),
                    lengths_m=(67.0, 67.0, 10.0), lateral_coherence_m=25.0,
                    shear_alpha=0.14, ref_height_m=20.0)


def _pattern_wind(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    return _pattern_setup(_pattern_wind_spec(rng), True)


def _pattern_wind_fast(rng: np.random.Generator, duration: float) -> ScenarioSetup:
    return _pattern_setup(_pattern_wind_spec(rng), True, FAST_PASS)


_SWEEP = ([float(v) for v in range(9)], 10.0, 20.0, 8.0)
_SHORT = ([0.0, 2.0, 4.0, 6.0, 8.0], 45.0, 10.0, 6.0)

SCENARIOS: dict[str, Scenario] = {s.name: s for s in (
    Scenario("tunnel-sweep",
             "Wind tunnel, hover in uniform laminar wind 0-8 m/s (1 m/s steps); yaw +10 deg "
             "every 20 s, full 360 deg per speed (paper Sec. IV-B; ~1.8 h). Calibration.",
             _sweep_duration(len(_SWEEP[0]), *_SWEEP[1:]), False, "calibration",
             _tunnel_sweep(*_SWEEP)),
    Scenario("tunnel-sweep-short",
             "Wind tunnel yaw sweep, short: 0/2/4/6/8 m/s, yaw +45 deg every 10 s "
             "(about 7.5 min). Calibration, for tests.",
             _sweep_duration(len(_SHORT[0]), *_SHORT[1:]), False, "calibration",
             _tunnel_sweep(*_SHORT)),
    Scenario("vertical-sweep",
             "Still air: climbs and descents at 1-5 m/s (1 m/s steps), 20 s at each speed, "
             "after 20 s of hover (paper's vertical calibration). Calibration.",
             320.0, False, "calibration", _vertical),
    Scenario("tunnel-validation",
             "Wind tunnel, fixed heading 30 deg to the flow, 0-10 m/s in 1 m/s steps, 20 s "
             "each, after a 360 deg turn in still air; 9-10 m/s lie outside the calibration "
             "range. Validation.",
             ROTATION_END_S + 10.0 + 11 * 26.0, False, "validation", _validation),
    Scenario("outdoor-hover",
             "Outdoor hover at 3 m in natural turbulent wind (Dryden, gusts, shear); ground "
             "anemometer 6 m away at 0.3 Hz as truth (6 min after a 360 deg turn). "
             "Validation.",
             ROTATION_END_S + 360.0, True, "validation", _outdoor_hover),
    Scenario("indoor-hover",
             "Indoor, still air: hover at 3 m for 2 min (the observer's noise floor, as the "
             "paper's static DOB force tests), after a 360 deg turn. Validation.",
             ROTATION_END_S + 120.0, False, "validation", _still_hover),
    Scenario("indoor-figure8",
             "Indoor, still air: horizontal figure-eight 8 m x 4 m, 30 s per loop, heading "
             "along the path (low speed, changing heading), after a 40 s hover with a "
             "360 deg turn. Validation.",
             TAKEOFF_HOVER_S + 122.0, False, "validation", _figure8),
    Scenario("indoor-translation",
             "Indoor, still air: fast accelerate-decelerate translations along x and y "
             "(12 m, 5 m/s, 3 m/s^2) and z (5 m, 2.5 m/s), twice each, after a 40 s hover "
             "with a 360 deg turn. Validation.",
             TAKEOFF_HOVER_S + 105.0, False, "validation", _translation),
    Scenario("outdoor-circle",
             "Outdoor circles (radius 5 m, 2.5 m/s, heading tangent) in natural wind; ground "
             "anemometer 6 m from the centre; a 360 deg turn first. Validation.",
             ROTATION_END_S + 150.0, True, "validation", _circle),
    Scenario("outdoor-free",
             "Outdoor extended free flight (6 min): random legs 1-5 m/s with heading, "
             "altitude and velocity changes, 5-10 m from the anemometer; a 360 deg turn "
             "first. Validation.",
             ROTATION_END_S + 360.0, True, "validation", _free),
    Scenario("pattern-still-air",
             "Calibration pattern without a tunnel, still air: the plan of windd plan-calibration "
             "(legs every 30 deg of course at 1-8 m/s, nose at 2x the course, climbs and "
             "descents 1-5 m/s) flown as a mission. Calibration.",
             _pattern_duration(), False, "calibration", _pattern_still),
    Scenario("pattern-steady-wind",
             "The same pattern outdoors in a 4 m/s mean wind with light turbulence; ground "
             "anemometer 6 m from the start point. Calibration (wind unknown to the "
             "calibrator).",
             _pattern_duration(), True, "calibration", _pattern_wind),
    Scenario("pattern-steady-wind-fast",
             "A second pass of the pattern's fast legs only (5-8 m/s, no climbs) in the same "
             "kind of wind (4 m/s mean, light turbulence); a flight of its own: its wind, "
             "turbulence and sensor offsets are drawn apart from pattern-steady-wind's. "
             "Calibration (wind unknown to the calibrator).",
             _pattern_duration(FAST_PASS), True, "calibration", _pattern_wind_fast),
    *(_fan_scenario(v) for v in FAN_SPEEDS_MPS),
)}
