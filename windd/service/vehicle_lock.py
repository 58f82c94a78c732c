"""Which vehicle the daemon serves: locked once, on the first flight controller's HEARTBEAT.

A link can carry more than one MAVLink system (a second vehicle on a shared radio or UDP
network, a ground station, a gimbal, another companion). The daemon serves one: the first
HEARTBEAT whose ``type`` is an aircraft's (:data:`FLIGHT_CONTROLLER_TYPES`) and whose
``autopilot`` is a real autopilot (not MAV_AUTOPILOT_INVALID) locks system and component
— restricted to the configured ``system_id`` / ``component_id`` when they are given. The
lock never moves: every other system's HEARTBEAT is counted (per system id, bounded) and
ignored, so WIND_COV keeps one identity and another vehicle's clock can fake no reboot.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

MAV_AUTOPILOT_INVALID = 8
FLIGHT_CONTROLLER_TYPES = frozenset({1, 2, 3, 4, 7, 13, 14, 15, 16, 19, 20, 21, 22, 23, 24, 25,
                                     28, 29, 35, 43})
"""MAV_TYPE of aircraft a flight controller reports: fixed wing 1, quadrotor 2, coaxial 3,
helicopter 4, airship 7, hexa-/octo-/tricopter 13–15, flapping wing 16, VTOL 19–25,
parafoil 28, dodecarotor 29, decarotor 35, generic multirotor 43 (not GCS 6, onboard
controller 18, gimbal 26, ADS-B 27, camera 30, ...)."""
OTHERS_KEPT = 32
"""Distinct other system ids counted by id; more are counted together as ``"more"``."""


@dataclass(frozen=True)
class Locked:
    """The vehicle served: ids and what its HEARTBEAT said."""

    system_id: int
    component_id: int
    mav_type: int
    autopilot: int


class VehicleLock:
    """Decide on each HEARTBEAT: lock the first flight controller, ignore every other."""

    def __init__(self, system_id: int | None = None, component_id: int | None = None) -> None:
        self.want_system = system_id
        self.want_component = component_id
        self.locked: Locked | None = None
        self.ignored: Counter[str] = Counter()
        """Heartbeats ignored, by system id (as text; ``"more"`` past :data:`OTHERS_KEPT`)."""

    def offer(self, system_id: int, component_id: int, mav_type: int, autopilot: int) -> str:
        """``"locked"`` (this HEARTBEAT made the lock), ``"same"`` (the locked vehicle),
        ``"other"`` (a flight controller of another system or component: ignored, counted)
        or ``"not_vehicle"`` (a GCS, companion, gimbal, ...: ignored)."""
        lk = self.locked
        if lk is not None and system_id == lk.system_id and component_id == lk.component_id:
            return "same"
        if mav_type not in FLIGHT_CONTROLLER_TYPES or autopilot == MAV_AUTOPILOT_INVALID:
            return "not_vehicle"
        wanted = ((self.want_system is None or system_id == self.want_system)
                  and (self.want_component is None or component_id == self.want_component))
        if lk is None and wanted:
            self.locked = Locked(system_id, component_id, mav_type, autopilot)
            return "locked"
        key = str(system_id)
        if key not in self.ignored and len(self.ignored) >= OTHERS_KEPT:
            key = "more"
        self.ignored[key] += 1
        return "other"

    def why(self) -> str:
        """Why the locked vehicle was chosen, for the log."""
        lk = self.locked
        if lk is None:
            return "no vehicle yet"
        conf = []
        if self.want_system is not None:
            conf.append(f"system_id {self.want_system}")
        if self.want_component is not None:
            conf.append(f"component_id {self.want_component}")
        rule = ("the configured " + " and ".join(conf)) if conf else "the first"
        return (f"{rule} flight controller's HEARTBEAT (MAV_TYPE {lk.mav_type}, "
                f"MAV_AUTOPILOT {lk.autopilot}); other systems are ignored")
