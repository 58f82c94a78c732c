"""The calibration flight pattern without a wind tunnel, as geometry.

Straight legs through the centre of a box, on every ``course_step_deg`` of course (out and
back on the same line), at each speed of a ladder; then climbs and descents at each
vertical speed of another ladder; a few hovers at four headings at the start (the
zero-airspeed points). The nose is held at a fixed yaw on each line, different from line
to line: line p (course c_p = p·step) flies at the i-th speed with yaw
ψ = 2·c_p + i·150°, so that in still air the airflow reaches the body from c_p − ψ on the out
leg and 180° + c_p − ψ on the way back — every sector of 360° once per speed — and the nose
points in six different directions per speed. The turn of 150° per speed matters in a wind:
there the fastest airflow comes from the legs flown upwind, on the same one or two lines at
every speed, and with one nose rule for all speeds (ψ = 2·c_p) it would meet the body from
the same sector at every speed — the map would be extrapolated in direction at its highest
airspeeds (measured on the simulator in 4 m/s wind: no point within 0–90° of the nose above
8 m/s). With the turn, each speed's upwind leg meets the body from another sector. The yaw
variety is what lets a calibration in an *unknown* wind tell a constant force offset of the
airframe (fixed in the body) from the wind (fixed in NED); the opposite legs tell the
vehicle's own airspeed from the wind (see :mod:`windd.calib.unknown_wind`).

Positions are local NED metres relative to the home point (x north, y east, z down); the
pattern is pure geometry and timing (no I/O). :mod:`windd.mission.items` turns it into
MAVLink mission items, :mod:`windd.mission.qgc_plan` and :mod:`windd.mission.wpl` into ground
station files; :mod:`windd.sim.mission` flies those items.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

D2R = math.pi / 180.0


@dataclass(frozen=True)
class PatternSpec:
    """What to fly and where (units in the names; box relative to home, NED m)."""

    box_n_m: tuple[float, float] = (-50.0, 50.0)
    """North extent (min, max) of the box the vehicle must stay in."""
    box_e_m: tuple[float, float] = (-50.0, 50.0)
    """East extent (min, max)."""
    altitude_m: float = 20.0
    """Height of the horizontal legs above home."""
    climb_band_m: tuple[float, float] = (15.0, 60.0)
    """Heights above home between which the climbs and descents run."""
    speeds_m_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0)
    course_step_deg: float = 30.0
    vertical_speeds_m_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0)
    const_s: float = 9.0
    """Wanted time at constant speed per leg (shortened where the box is too small)."""
    accel_m_s2: float = 2.5
    """Horizontal acceleration the autopilot uses (ArduPilot WPNAV_ACCEL, PX4 MPC_ACC_HOR)."""
    vertical_accel_m_s2: float = 2.0
    hold_s: float = 2.0
    """Hold at the end of every leg (the yaw turns, the observer settles)."""
    hover_s: float = 12.0
    """Each of the four hovers at the start (headings 0/90/180/270°)."""
    transit_speed_m_s: float = 5.0
    margin_m: float = 5.0
    """Distance kept from the box's edges."""

    def __post_init__(self) -> None:
        if not (self.box_n_m[0] < 0 < self.box_n_m[1] and self.box_e_m[0] < 0 < self.box_e_m[1]):
            raise ValueError("the box must contain the home point strictly inside it")
        if not self.speeds_m_s or min(self.speeds_m_s) <= 0:
            raise ValueError("speeds_m_s must be positive")
        if not 0 < self.course_step_deg <= 180 or (180.0 / self.course_step_deg) % 1:
            raise ValueError("course_step_deg must divide 180")
        if self.climb_band_m[0] >= self.climb_band_m[1] or self.climb_band_m[0] <= 0:
            raise ValueError("climb_band_m must be (low, high) with 0 < low < high")
        for name in ("const_s", "accel_m_s2", "vertical_accel_m_s2", "transit_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")


@dataclass(frozen=True)
class Leg:
    """One straight piece: from ``start`` to ``end`` (NED m from home) at ``speed_m_s``
    (ground speed; vertical speed for climbs/descents), nose at ``yaw_deg``, then a hold
    of ``hold_s``. ``kind``: hover | transit | leg | climb | descent. ``course_deg`` is
    the direction of motion (None for hovers and vertical legs)."""

    kind: str
    start: tuple[float, float, float]
    end: tuple[float, float, float]
    speed_m_s: float
    yaw_deg: float
    hold_s: float
    course_deg: float | None = None

    @property
    def length_m(self) -> float:
        return math.dist(self.start, self.end)


@dataclass(frozen=True)
class Pattern:
    """The legs in flying order, the spec, and notes (legs shortened by the box)."""

    spec: PatternSpec
    legs: tuple[Leg, ...]
    notes: tuple[str, ...]

    def duration_s(self, accel_m_s2: float | None = None) -> float:
        """Flight time estimate (s): trapezoidal speed profiles at the spec's accelerations
        plus every hold (the takeoff and the return home not included)."""
        t = 0.0
        for g in self.legs:
            vertical = g.kind in ("climb", "descent")
            a = self.spec.vertical_accel_m_s2 if vertical else (accel_m_s2 or self.spec.accel_m_s2)
            t += trapezoid_s(g.length_m, g.speed_m_s, a) + g.hold_s
        return t


def trapezoid_s(dist_m: float, vmax: float, amax: float) -> float:
    """Time (s) to cover ``dist_m`` from rest to rest at most ``vmax``, ``amax``."""
    if dist_m <= 0:
        return 0.0
    ta = vmax / amax
    if vmax * ta > dist_m:
        return 2.0 * math.sqrt(dist_m / amax)
    return 2.0 * ta + (dist_m - vmax * ta) / vmax


YAW_STEP_PER_SPEED_DEG = 150.0
"""The nose rule turns by this much from one speed of the ladder to the next (a multiple of
30°, so in still air every speed still gets every 30° sector; 150° gives eight different
turns for eight speeds)."""


def line_yaw_deg(course_deg: float, speed_index: int = 0) -> float:
    """The nose's yaw (deg, 0..360) on the line whose out leg flies ``course_deg``, at the
    ``speed_index``-th speed of the ladder: 2 × course + speed_index × 150°."""
    return (2.0 * course_deg + YAW_STEP_PER_SPEED_DEG * speed_index) % 360.0


def _max_length(spec: PatternSpec, u: tuple[float, float]) -> float:
    """Longest segment centred on home along unit ``u`` inside the box minus the margin."""
    lim = math.inf
    for comp, (lo, hi) in ((u[0], spec.box_n_m), (u[1], spec.box_e_m)):
        if abs(comp) > 1e-9:
            half = min(-lo, hi) - spec.margin_m
            lim = min(lim, 2.0 * half / abs(comp))
    return max(lim, 0.0)


def plan_pattern(spec: PatternSpec | None = None) -> Pattern:
    """The pattern for ``spec`` (see the module doc)."""
    s = spec or PatternSpec()
    z = -s.altitude_m
    home = (0.0, 0.0, z)
    legs: list[Leg] = []
    notes: list[str] = []
    here = home
    for yaw in (0.0, 90.0, 180.0, 270.0):
        legs.append(Leg("hover", here, here, s.transit_speed_m_s, yaw, s.hover_s))
    n_lines = round(180.0 / s.course_step_deg)
    for i, v in enumerate(s.speeds_m_s):
        for p in range(n_lines):
            c = p * s.course_step_deg
            u = (math.cos(c * D2R), math.sin(c * D2R))
            want = v * s.const_s + v * v / s.accel_m_s2
            length = min(want, _max_length(s, u))
            t_const = (length - v * v / s.accel_m_s2) / v
            if length < want - 1e-6:
                notes.append(f"{v:g} m/s, course {c:g}°: the box allows {t_const:.1f} s at "
                             f"constant speed (wanted {s.const_s:g} s)")
            a = (-u[0] * length / 2, -u[1] * length / 2, z)
            b = (u[0] * length / 2, u[1] * length / 2, z)
            yaw = line_yaw_deg(c, i)
            legs.append(Leg("transit", here, a, s.transit_speed_m_s, yaw, s.hold_s))
            legs.append(Leg("leg", a, b, v, yaw, s.hold_s, c))
            legs.append(Leg("leg", b, a, v, yaw, s.hold_s, (c + 180.0) % 360.0))
            here = a
    legs.append(Leg("transit", here, (0.0, 0.0, z), s.transit_speed_m_s, 0.0, s.hold_s))
    if not s.vertical_speeds_m_s:   # no climbs (e.g. a second pass of the fast legs)
        return Pattern(s, tuple(legs), tuple(notes))
    lo, hi = (-s.climb_band_m[0], -s.climb_band_m[1])
    bottom = (0.0, 0.0, lo)
    legs.append(Leg("transit", (0.0, 0.0, z), bottom, min(s.vertical_speeds_m_s), 0.0,
                    s.hold_s))
    band = hi - lo
    for w in s.vertical_speeds_m_s:
        t_const = (abs(band) - w * w / s.vertical_accel_m_s2) / w
        if t_const < s.const_s:
            notes.append(f"climb/descent {w:g} m/s: the height band allows {t_const:.1f} s at "
                         f"constant speed (wanted {s.const_s:g} s)")
        top = (0.0, 0.0, hi)
        legs.append(Leg("climb", bottom, top, w, 0.0, s.hold_s))
        legs.append(Leg("descent", top, bottom, w, 0.0, s.hold_s))
    return Pattern(s, tuple(legs), tuple(notes))
