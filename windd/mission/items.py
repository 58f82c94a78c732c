"""MAVLink mission items for the calibration pattern, and the local ↔ geodetic conversion.

A :class:`MissionItem` is one MISSION_ITEM(_INT) as a ground station stores it: command
(MAV_CMD), frame (MAV_FRAME), param1..4, x/y/z (latitude, longitude in degrees and altitude
in m for global frames) and autocontinue. :func:`pattern_items` writes a
:class:`~windd.mission.pattern.Pattern` as: NAV_TAKEOFF; for each leg DO_CHANGE_SPEED when the
speed changes (param1 = 1 ground speed, 2 climb speed, 3 descent speed; param2 m/s; param3
−1 = throttle unchanged), for ArduPilot a CONDITION_YAW (param1 yaw deg, param2 deg/s,
param3 direction 0, param4 0 = absolute) — for PX4 the yaw goes into NAV_WAYPOINT param4 —
then NAV_WAYPOINT (param1 hold s, param2 acceptance radius m, param4 yaw deg or NaN);
finally NAV_RETURN_TO_LAUNCH. Altitudes are relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT).

Local positions are NED metres from home on a local tangent plane (equirectangular,
WGS-84 equatorial radius): exact enough for boxes of a few hundred metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from windd.mission.pattern import Pattern

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_CONDITION_YAW = 115
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
SPEED_GROUND, SPEED_CLIMB, SPEED_DESCENT = 1, 2, 3
NAV_COMMANDS = (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_TAKEOFF)
EARTH_RADIUS_M = 6378137.0
FIRMWARES = ("px4", "ardupilot")
YAW_RATE_DEG_S = 45.0
"""CONDITION_YAW turn rate (ArduPilot)."""


@dataclass(frozen=True)
class MissionItem:
    """One mission item (see the module doc); ``x``/``y`` degrees, ``z`` m."""

    command: int
    frame: int
    params: tuple[float, float, float, float]
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    autocontinue: bool = True

    @property
    def is_nav(self) -> bool:
        return self.command in NAV_COMMANDS


@dataclass(frozen=True)
class Home:
    """The home point: latitude, longitude (deg), altitude AMSL (m)."""

    lat_deg: float
    lon_deg: float
    amsl_m: float = 0.0

    def to_global(self, n_m: float, e_m: float) -> tuple[float, float]:
        """(lat, lon) deg of the point ``n_m`` north and ``e_m`` east of home."""
        lat = self.lat_deg + math.degrees(n_m / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(e_m / (EARTH_RADIUS_M * math.cos(math.radians(
            self.lat_deg))))
        return lat, lon

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(north, east) m of (lat, lon) from home (inverse of :meth:`to_global`)."""
        n = math.radians(lat_deg - self.lat_deg) * EARTH_RADIUS_M
        e = math.radians(lon_deg - self.lon_deg) * EARTH_RADIUS_M * math.cos(
            math.radians(self.lat_deg))
        return n, e


def pattern_items(pattern: Pattern, home: Home, firmware: str = "px4",
                  acceptance_m: float = 1.0) -> list[MissionItem]:
    """The mission for ``pattern`` (see the module doc); ``firmware`` "px4" or
    "ardupilot" decides where the yaw goes."""
    if firmware not in FIRMWARES:
        raise ValueError(f"firmware must be one of {FIRMWARES}, got {firmware!r}")
    s = pattern.spec
    out = [MissionItem(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                       (0.0, 0.0, 0.0, math.nan), home.lat_deg, home.lon_deg, s.altitude_m)]
    speed: dict[int, float] = {}
    yaw_now: float | None = None
    for g in pattern.legs:
        kind = {"climb": SPEED_CLIMB, "descent": SPEED_DESCENT}.get(g.kind, SPEED_GROUND)
        if g.kind == "transit" and abs(g.start[2] - g.end[2]) > abs(g.start[0] - g.end[0]) + abs(
                g.start[1] - g.end[1]):
            kind = SPEED_CLIMB if g.end[2] < g.start[2] else SPEED_DESCENT
        if speed.get(kind) != g.speed_m_s:
            out.append(MissionItem(MAV_CMD_DO_CHANGE_SPEED, MAV_FRAME_MISSION,
                                   (float(kind), g.speed_m_s, -1.0, 0.0)))
            speed[kind] = g.speed_m_s
        if firmware == "ardupilot" and yaw_now != g.yaw_deg:
            out.append(MissionItem(MAV_CMD_CONDITION_YAW, MAV_FRAME_MISSION,
                                   (g.yaw_deg, YAW_RATE_DEG_S, 0.0, 0.0)))
        yaw_now = g.yaw_deg
        lat, lon = home.to_global(g.end[0], g.end[1])
        p4 = g.yaw_deg if firmware == "px4" else math.nan
        out.append(MissionItem(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                               (g.hold_s, acceptance_m, 0.0, p4), lat, lon, -g.end[2]))
    out.append(MissionItem(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION,
                           (0.0, 0.0, 0.0, 0.0)))
    return out
