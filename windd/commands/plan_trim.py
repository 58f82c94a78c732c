"""``windd plan-trim``: the offset-trim rotation as a QGroundControl .plan file (and a QGC
WPL 110 .waypoints file): take off, hover at home turning through 450°, return.

    windd plan-trim --home LAT,LON[,AMSL] --out trim.plan [--alt 20] [--firmware px4]

Mark the turn for the daemon: ``windd trim start`` when the vehicle reaches its hover, and
``windd trim finish`` when the turn is done (or MAV_CMD_USER_1 from the ground station,
param1 1 then 0). In any steady wind the turn separates the flight's force offset from the
wind (a rotation trim); the daemon reports the offset it found and its σ. Exit codes: 0 ok,
2 usage.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from windd.commands.plan_calibration import _floats

EX_USAGE = 2


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan-trim", help="write the offset-trim rotation mission (.plan)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--home", required=True, help="LAT,LON[,AMSL_M]")
    p.add_argument("--out", required=True, help=".plan file to write")
    p.add_argument("--waypoints", help="also write this QGC WPL 110 file (default: next to "
                                        "--out with .waypoints)")
    p.add_argument("--alt", type=float, default=20.0, help="hover altitude above home (m)")
    p.add_argument("--hold", type=float, default=4.0, metavar="S",
                   help="hold at each quarter turn (s)")
    p.add_argument("--firmware", choices=("px4", "ardupilot"), default="px4")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from windd.mission.items import (
        MAV_CMD_NAV_RETURN_TO_LAUNCH,
        MAV_CMD_NAV_TAKEOFF,
        MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MAV_FRAME_MISSION,
        Home,
        MissionItem,
    )
    from windd.mission.qgc_plan import plan_json, write_plan
    from windd.mission.trim_rotation import rotation_items, rotation_seconds
    from windd.mission.wpl import wpl_text

    try:
        h = _floats(args.home, (2, 3), "--home")
    except argparse.ArgumentTypeError as exc:
        print(f"windd plan-trim: {exc}", file=sys.stderr)
        return EX_USAGE
    if not 2.0 <= args.alt <= 500.0 or not 2.0 <= args.hold <= 60.0:
        print("windd plan-trim: --alt must be 2–500 m and --hold 2–60 s", file=sys.stderr)
        return EX_USAGE
    home = Home(h[0], h[1], h[2] if len(h) == 3 else 0.0)
    items = [MissionItem(MAV_CMD_NAV_TAKEOFF, MAV_FRAME_GLOBAL_RELATIVE_ALT,
                         (0.0, 0.0, 0.0, float("nan")), home.lat_deg, home.lon_deg, args.alt),
             *rotation_items(home, args.alt, args.firmware, args.hold),
             MissionItem(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION, (0.0, 0.0, 0.0, 0.0))]
    out = write_plan(args.out, plan_json(items, home, args.firmware, cruise_speed_m_s=2.0,
                                         hover_speed_m_s=2.0))
    wp = Path(args.waypoints) if args.waypoints else out.with_suffix(".waypoints")
    wp.write_text(wpl_text(items, home), encoding="utf-8")
    print(f"wrote {out} and {wp}: {len(items)} mission items, a 450° turn at {args.alt:g} m "
          f"in about {rotation_seconds(args.hold):.0f} s; mark it with windd trim start / "
          f"finish")
    if args.firmware == "ardupilot":
        print("note: ArduPilot: WP_YAW_BEHAVIOR = 0 keeps the CONDITION_YAW heading")
    else:
        print("note: PX4 turns at MPC_YAWRAUTO_MAX; keep it at 45°/s or below")
    return 0
