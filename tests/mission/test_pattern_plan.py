"""The calibration pattern and its flight plan: coverage of the body's flow directions,
the box, QGroundControl's .plan structure, the WPL 110 text, round trips."""

import json
import math

import numpy as np
import pytest

from windd.cli import main
from windd.mission.items import (
    MAV_CMD_CONDITION_YAW,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_WAYPOINT,
    Home,
    pattern_items,
)
from windd.mission.pattern import PatternSpec, plan_pattern
from windd.mission.qgc_plan import plan_json, read_plan, write_plan
from windd.mission.wpl import read_wpl, wpl_text
from windd.sim.mission import mission_builder

HOME = Home(47.397742, 8.545594, 488.0)
NAV_KEYS = {"AMSLAltAboveTerrain", "Altitude", "AltitudeMode", "autoContinue", "command",
            "doJumpId", "frame", "params", "type"}
DO_KEYS = {"autoContinue", "command", "doJumpId", "frame", "params", "type"}


def test_still_air_flow_reaches_the_body_from_every_sector_at_every_speed() -> None:
    p = plan_pattern()
    for v in p.spec.speeds_m_s:
        legs = [g for g in p.legs if g.kind == "leg" and g.speed_m_s == v]
        rel = sorted(round((g.course_deg - g.yaw_deg) % 360.0) for g in legs)
        assert rel == list(range(0, 360, 30)), v
        assert len({g.yaw_deg for g in legs}) == 6  # the nose turns between lines


def test_each_line_meets_the_body_from_another_side_at_every_speed() -> None:
    """In a wind the fastest airflow comes from the upwind legs, on the same line at every
    speed: the nose must be at a different yaw on that line at each speed, or the map gets
    its highest airspeeds from one sector only."""
    p = plan_pattern()
    for c in {g.course_deg for g in p.legs if g.kind == "leg"}:
        yaws = [g.yaw_deg for g in p.legs if g.kind == "leg" and g.course_deg == c]
        assert len(set(yaws)) == len(p.spec.speeds_m_s) == len(yaws), c


def test_legs_stay_in_the_box_and_shrink_to_fit() -> None:
    spec = PatternSpec(box_n_m=(-30.0, 40.0), box_e_m=(-25.0, 60.0))
    p = plan_pattern(spec)
    for g in p.legs:
        for x in (g.start, g.end):
            assert spec.box_n_m[0] + spec.margin_m - 1e-6 <= x[0] <= spec.box_n_m[1] - 5 + 1e-6
            assert spec.box_e_m[0] + spec.margin_m - 1e-6 <= x[1] <= spec.box_e_m[1] - 5 + 1e-6
    assert any("box allows" in n for n in p.notes)


def test_time_estimate_is_the_flown_mission_time() -> None:
    p = plan_pattern()
    traj = mission_builder(pattern_items(p, HOME), HOME).build()
    # the simulator's mission adds only the return to launch and its hold
    assert abs(traj.duration - p.duration_s()) < 60.0
    assert 20 * 60 < p.duration_s() < 45 * 60


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_plan_has_qgroundcontrols_structure(tmp_path, firmware) -> None:
    items = pattern_items(plan_pattern(), HOME, firmware)
    path = write_plan(tmp_path / "c.plan", plan_json(items, HOME, firmware))
    doc = json.loads(path.read_text())
    assert set(doc) == {"fileType", "geoFence", "groundStation", "mission", "rallyPoints",
                        "version"}
    assert (doc["fileType"], doc["version"], doc["groundStation"]) == ("Plan", 1,
                                                                       "QGroundControl")
    assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2
    m = doc["mission"]
    assert set(m) == {"cruiseSpeed", "firmwareType", "globalPlanAltitudeMode", "hoverSpeed",
                      "items", "plannedHomePosition", "vehicleType", "version"}
    assert m["version"] == 2 and m["vehicleType"] == 2
    assert m["firmwareType"] == {"px4": 12, "ardupilot": 3}[firmware]
    assert m["plannedHomePosition"] == [HOME.lat_deg, HOME.lon_deg, HOME.amsl_m]
    for k, it in enumerate(m["items"]):
        assert it["type"] == "SimpleItem" and it["doJumpId"] == k + 1
        assert len(it["params"]) == 7
        if it["frame"] == 3:
            assert set(it) == NAV_KEYS and it["AltitudeMode"] == 1
            assert it["Altitude"] == it["params"][6] and it["AMSLAltAboveTerrain"] is None
        else:
            assert set(it) == DO_KEYS and it["frame"] == 2
    cmds = [it["command"] for it in m["items"]]
    assert cmds[0] == 22 and cmds[-1] == 20
    assert (MAV_CMD_CONDITION_YAW in cmds) == (firmware == "ardupilot")
    speeds = {it["params"][1] for it in m["items"]
              if it["command"] == MAV_CMD_DO_CHANGE_SPEED and it["params"][0] == 1}
    assert set(plan_pattern().spec.speeds_m_s) <= speeds
    back, home = read_plan(path)
    assert home == HOME and len(back) == len(items)
    for a, b in zip(items, back, strict=True):
        assert (a.command, a.frame) == (b.command, b.frame)
        assert np.allclose(np.r_[a.params, a.x, a.y, a.z], np.r_[b.params, b.x, b.y, b.z],
                           equal_nan=True)


def test_waypoints_file_round_trip(tmp_path) -> None:
    items = pattern_items(plan_pattern(), HOME)
    p = tmp_path / "c.waypoints"
    p.write_text(wpl_text(items, HOME))
    lines = p.read_text().splitlines()
    assert lines[0] == "QGC WPL 110" and all(len(x.split("\t")) == 12 for x in lines[1:])
    back, home = read_wpl(p)
    assert home == HOME and [b.command for b in back] == [a.command for a in items]


def test_local_geodetic_round_trip() -> None:
    for n, e in ((0.0, 0.0), (45.0, -30.0), (-120.0, 250.0)):
        lat, lon = HOME.to_global(n, e)
        assert np.allclose(HOME.to_local(lat, lon), (n, e), atol=1e-6)


def test_mission_trajectory_flies_the_planned_legs() -> None:
    """Kinematic round trip: plan → mission items → the simulator's trajectory; in the middle
    of every planned leg the setpoint moves at the planned speed and course, nose at the
    planned yaw."""
    p = plan_pattern()
    items = pattern_items(p, HOME)
    traj = mission_builder(items, HOME).build()
    t, k = 0.0, 0
    legs = list(p.legs)
    starts = []
    for seg in traj.segments:
        starts.append((t, seg))
        t += seg.duration
    moves = [(t0, s) for t0, s in starts if type(s).__name__ == "Move"]
    planned = [g for g in legs if g.length_m > 1e-3]
    assert len(moves) == len(planned) + 1  # + the return to launch
    for (t0, seg), g in zip(moves, planned, strict=False):
        sp = traj.setpoint(t0 + seg.duration / 2)
        v = np.array(sp[3:6])
        assert abs((math.degrees(sp[9]) - g.yaw_deg + 180) % 360 - 180) < 1e-6
        if g.kind == "transit":
            continue
        assert abs(np.linalg.norm(v) - g.speed_m_s) < 1e-6
        if g.course_deg is not None:
            assert abs((math.degrees(math.atan2(v[1], v[0])) - g.course_deg + 180) % 360
                       - 180) < 1e-6
        k += 1
    assert k == sum(g.kind in ("leg", "climb", "descent") for g in planned)


def test_cli_writes_plan_and_waypoints(tmp_path, capsys) -> None:
    out = tmp_path / "cal.plan"
    assert main(["plan-calibration", "--box", "47.3970,8.5449,47.3985,8.5463", "--out",
                 str(out), "--firmware", "ardupilot"]) == 0
    text = capsys.readouterr().out
    assert "estimated flight time" in text and "WP_YAW_BEHAVIOR" in text
    items, _home = read_plan(out)
    wpl = read_wpl(out.with_suffix(".waypoints"))[0]
    assert [(a.command, a.frame) for a in wpl] == [(b.command, b.frame) for b in items]
    assert np.allclose([(*a.params, a.x, a.y, a.z) for a in wpl],
                       [(*b.params, b.x, b.y, b.z) for b in items], equal_nan=True)
    wps = [it for it in items if it.command == MAV_CMD_NAV_WAYPOINT]
    lat = [it.x for it in wps]
    lon = [it.y for it in wps]
    assert min(lat) > 47.3970 and max(lat) < 47.3985 and min(lon) > 8.5449 and max(lon) < 8.5463
    assert main(["plan-calibration", "--box", "100x100", "--out", str(out)]) == 2


def test_cli_fast_pass_without_climbs(tmp_path, capsys) -> None:
    out = tmp_path / "fast.plan"
    assert main(["plan-calibration", "--box", "100x100", "--home", "47.397742,8.545594,488",
                 "--out", str(out), "--speeds", "5-8", "--no-climbs"]) == 0
    text = capsys.readouterr().out
    assert "at 5, 6, 7, 8 m/s" in text and "no climbs/descents" in text
    assert "MPC_Z_V_AUTO" not in text and "MPC_XY_VEL_MAX ≥ 8 m/s" in text
    items, _home = read_plan(out)
    alts = {round(it.z, 3) for it in items if it.command == MAV_CMD_NAV_WAYPOINT}
    assert alts == {20.0}   # legs and transits only: no climb band
