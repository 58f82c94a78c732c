"""The offset-trim rotation mission: both firmwares' items turn the heading through at least
360° in a hover at home, and ``windd plan-trim`` writes them as a QGC .plan."""

import math

import numpy as np
import pytest

from windd.cli import main
from windd.mission.items import MAV_CMD_CONDITION_YAW, MAV_CMD_NAV_WAYPOINT, Home
from windd.mission.qgc_plan import read_plan
from windd.mission.trim_rotation import rotation_items
from windd.sim.mission import mission_builder

HOME = Home(47.397742, 8.545594, 488.0)


@pytest.mark.parametrize("firmware", ["px4", "ardupilot"])
def test_the_rotation_turns_at_least_360_degrees_in_place(firmware) -> None:
    items = rotation_items(HOME, 20.0, firmware)
    assert all(it.command in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_CONDITION_YAW) for it in items)
    traj = mission_builder(items, HOME).build()
    t = np.arange(0.0, traj.duration, 0.1)
    sp = np.array([traj.setpoint(x) for x in t])
    assert np.abs(sp[:, :3] - sp[0, :3]).max() < 1e-6           # at home, at 20 m
    # the controller turns the short way to each new heading: the steps add up
    steps = np.diff(np.unwrap(sp[:, 9]))
    assert np.degrees(np.abs(steps.sum())) >= 360.0
    assert np.all(np.sign(steps[np.abs(steps) > 1e-9]) == 1)   # one way round
    assert 20.0 <= traj.duration <= 60.0


def test_plan_trim_writes_a_plan_that_reads_back(tmp_path, capsys) -> None:
    out = tmp_path / "trim.plan"
    assert main(["plan-trim", "--home", "47.397742,8.545594,488", "--out", str(out),
                 "--firmware", "ardupilot"]) == 0
    items, home = read_plan(out)
    assert home.lat_deg == pytest.approx(47.397742)
    yaws = [it for it in items if it.command == MAV_CMD_CONDITION_YAW]
    assert sum(it.params[0] for it in yaws) >= 360 and all(it.params[3] == 1 for it in yaws)
    assert (tmp_path / "trim.waypoints").exists()
    assert "450° turn" in capsys.readouterr().out
    assert main(["plan-trim", "--home", "47.39", "--out", str(out)]) == 2
    assert math.isfinite(items[-1].params[0])
