"""``windd plan-calibration``: the calibration flight pattern without a wind tunnel, as a
QGroundControl .plan file (and a QGC WPL 110 .waypoints file).

    windd plan-calibration --box LAT_S,LON_W,LAT_N,LON_E --out cal.plan [--home LAT,LON[,AMSL]]
    windd plan-calibration --box 100x100 --home LAT,LON[,AMSL] --out cal.plan

Straight legs through the box's home point every 30° of course, out and back, at a ladder
of speeds (DO_CHANGE_SPEED + NAV_WAYPOINT, the nose at twice the course plus 150° per speed
so the airframe sees the flow from every side at every speed, in a wind too), four hovers
at the start, climbs and descents at the end; altitudes relative to home. Fly it in still
air (calibrate with ``--truth still``) or in a steady wind (``--truth unknown-steady``).
After takeoff the vehicle turns through 450° in a hover (``--no-trim-rotation`` leaves it
out): mark it with ``windd trim start`` / ``finish`` for the flight's offset trim.
Exit codes: 0 ok, 2 usage.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from windd.mission.items import Home

EX_USAGE = 2


def _floats(text: str, n: tuple[int, ...], what: str) -> tuple[float, ...]:
    try:
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}: expected numbers, got {text!r}") from None
    if len(v) not in n:
        raise argparse.ArgumentTypeError(f"{what}: expected {' or '.join(map(str, n))} "
                                         f"comma-separated numbers, got {text!r}")
    return v


def _ladder(text: str) -> tuple[float, ...]:
    """"1-8" (whole steps) or "1,2,3.5"."""
    try:
        if "-" in text and "," not in text:
            a, b = (float(x) for x in text.split("-"))
            return tuple(float(x) for x in range(round(a), round(b) + 1))
        v = tuple(float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected e.g. 1-8 or 1,2,4, got {text!r}") from None
    if not v or min(v) <= 0:
        raise argparse.ArgumentTypeError(f"speeds must be > 0, got {text!r}")
    return v


def _band(text: str) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW:HIGH metres, got {text!r}") from None
    return a, b


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plan-calibration", help="write the calibration flight plan (.plan)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--box", required=True,
                   help="LAT_S,LON_W,LAT_N,LON_E (deg) or NxE metres centred on --home")
    p.add_argument("--home", help="LAT,LON[,AMSL_M] (default: the box's centre)")
    p.add_argument("--out", required=True, help=".plan file to write")
    p.add_argument("--waypoints", help="also write this QGC WPL 110 file (default: next to "
                                        "--out with .waypoints)")
    p.add_argument("--alt", type=float, default=20.0, help="leg altitude above home (m)")
    p.add_argument("--climb-band", type=_band, default=(15.0, 60.0), metavar="LOW:HIGH",
                   help="heights above home for the climbs and descents (m)")
    p.add_argument("--speeds", type=_ladder, default=tuple(float(v) for v in range(1, 9)),
                   help="horizontal speed ladder, m/s (default 1-8)")
    p.add_argument("--vertical-speeds", type=_ladder,
                   default=tuple(float(v) for v in range(1, 6)),
                   help="climb/descent speed ladder, m/s (default 1-5)")
    p.add_argument("--no-climbs", action="store_true",
                   help="leave out the climbs and descents (e.g. a second pass of the fast "
                        "legs only: --speeds 5-8 --no-climbs)")
    p.add_argument("--course-step", type=float, default=30.0, metavar="DEG")
    p.add_argument("--const", type=float, default=9.0, metavar="S",
                   help="time at constant speed per leg (s)")
    p.add_argument("--accel", type=float, default=2.5, metavar="M_S2",
                   help="the autopilot's horizontal acceleration (m/s²)")
    p.add_argument("--firmware", choices=("px4", "ardupilot"), default="px4")
    p.add_argument("--no-trim-rotation", action="store_true",
                   help="leave out the 450° turn after takeoff (the offset trim's; mark it "
                        "with windd trim start / finish)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from windd.mission.items import pattern_items
    from windd.mission.pattern import PatternSpec, plan_pattern
    from windd.mission.qgc_plan import plan_json, write_plan
    from windd.mission.wpl import wpl_text

    try:
        home, box_n, box_e = _box(args.box, args.home)
        spec = PatternSpec(box_n_m=box_n, box_e_m=box_e, altitude_m=args.alt,
                           climb_band_m=args.climb_band, speeds_m_s=args.speeds,
                           course_step_deg=args.course_step,
                           vertical_speeds_m_s=() if args.no_climbs else args.vertical_speeds,
                           const_s=args.const,
                           accel_m_s2=args.accel)
    except (argparse.ArgumentTypeError, ValueError) as exc:
        print(f"windd plan-calibration: {exc}", file=sys.stderr)
        return EX_USAGE
    pattern = plan_pattern(spec)
    items = pattern_items(pattern, home, args.firmware)
    if not args.no_trim_rotation:
        from windd.mission.trim_rotation import rotation_items

        items[1:1] = rotation_items(home, spec.altitude_m, args.firmware)
    corners = [home.to_global(n, e) for n, e in ((box_n[0], box_e[0]), (box_n[0], box_e[1]),
                                                   (box_n[1], box_e[1]), (box_n[1], box_e[0]))]
    doc = plan_json(items, home, args.firmware, cruise_speed_m_s=max(spec.speeds_m_s),
                    hover_speed_m_s=max(spec.speeds_m_s), fence=corners)
    out = write_plan(args.out, doc)
    wp = Path(args.waypoints) if args.waypoints else out.with_suffix(".waypoints")
    wp.write_text(wpl_text(items, home), encoding="utf-8")
    legs = sum(g.kind == "leg" for g in pattern.legs)
    t = pattern.duration_s()
    print(f"wrote {out} and {wp}: {len(items)} mission items, {legs} legs at "
          f"{', '.join(f'{v:g}' for v in spec.speeds_m_s)} m/s every {spec.course_step_deg:g}° "
          f"of course, "
          + (f"climbs/descents at {', '.join(f'{v:g}' for v in spec.vertical_speeds_m_s)} m/s"
             if spec.vertical_speeds_m_s else "no climbs/descents")
          + f"; estimated flight time {t / 60:.1f} min (+ takeoff and return)")
    for n in pattern.notes:
        print(f"note: {n}")
    vmax = max(spec.vertical_speeds_m_s, default=0.0)
    if args.firmware == "px4":
        climbs = (f"PX4 flies climbs/descents at MPC_Z_V_AUTO_UP/DN; set them (and "
                  f"MPC_Z_VEL_MAX_UP/DN) to {vmax:g} m/s for each climb/descent level, and "
                  if vmax else "PX4: set ")
        print(f"note: {climbs}MPC_XY_VEL_MAX ≥ {max(spec.speeds_m_s):g} m/s")
    else:
        climbs = f"WPNAV_SPEED_UP/DN ≥ {vmax * 100:g} cm/s, " if vmax else ""
        print(f"note: ArduPilot: set WP_YAW_BEHAVIOR = 0 (keep the CONDITION_YAW heading), "
              f"{climbs}WPNAV_ACCEL = {args.accel * 100:g}")
    return 0


def _box(box: str, home_text: str | None
         ) -> tuple[Home, tuple[float, float], tuple[float, float]]:

    home = None
    if home_text:
        h = _floats(home_text, (2, 3), "--home")
        home = Home(h[0], h[1], h[2] if len(h) == 3 else 0.0)
    if "x" in box.lower() and "," not in box:
        if home is None:
            raise ValueError("--box NxE (metres) needs --home LAT,LON")
        try:
            n, e = (float(x) for x in box.lower().split("x"))
        except ValueError:
            raise ValueError(f"--box: expected NxE metres, got {box!r}") from None
        return home, (-n / 2, n / 2), (-e / 2, e / 2)
    lat_s, lon_w, lat_n, lon_e = _floats(box, (4,), "--box")
    if not (lat_s < lat_n and lon_w < lon_e):
        raise ValueError("--box: need LAT_S < LAT_N and LON_W < LON_E")
    if home is None:
        home = Home((lat_s + lat_n) / 2, (lon_w + lon_e) / 2, 0.0)
    s, w = home.to_local(lat_s, lon_w)
    n, e = home.to_local(lat_n, lon_e)
    return home, (s, n), (w, e)
