"""The offset-trim rotation as mission items: a hover at home turning through 450°.

A 360° turn of the heading in a hover separates the flight's body-fixed force offset from
the wind in any steady wind (:mod:`windd.core.trim`); one more quarter turn keeps the marked
span above 360° after the trim's settling time. ArduPilot: CONDITION_YAW (param1 90°,
param2 the rate, param3 1 = clockwise, param4 1 = relative) before each NAV_WAYPOINT at
home; PX4: the waypoint's own yaw (param4, absolute: 90, 180, 270, 0, 90° — at least 450°
from any starting heading less the first step, never less than 360°), turned at
MPC_YAWRAUTO_MAX. Each waypoint holds ``hold_s`` so the turn is done before the next.
"""

from __future__ import annotations

import math

from windd.mission.items import (
    FIRMWARES,
    MAV_CMD_CONDITION_YAW,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_MISSION,
    Home,
    MissionItem,
)

STEP_DEG = 90.0
STEPS = 5
RATE_DEG_S = 12.0
"""ArduPilot's turn rate: 90° in 7.5 s, the 450° in about 57 s with the holds."""


def rotation_items(home: Home, altitude_m: float, firmware: str = "px4",
                   hold_s: float = 4.0) -> list[MissionItem]:
    """The rotation (module doc) at ``altitude_m`` above home."""
    if firmware not in FIRMWARES:
        raise ValueError(f"firmware must be one of {FIRMWARES}, got {firmware!r}")
    out = []
    for k in range(1, STEPS + 1):
        if firmware == "ardupilot":
            out.append(MissionItem(MAV_CMD_CONDITION_YAW, MAV_FRAME_MISSION,
                                   (STEP_DEG, RATE_DEG_S, 1.0, 1.0)))
            yaw = math.nan
        else:
            yaw = (k * STEP_DEG) % 360.0
        out.append(MissionItem(MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                               (hold_s, 1.0, 0.0, yaw), home.lat_deg, home.lon_deg,
                               altitude_m))
    return out


def rotation_seconds(hold_s: float = 4.0) -> float:
    """About how long the rotation takes (s)."""
    return STEPS * (hold_s + STEP_DEG / RATE_DEG_S)
