"""Round trip plan → simulator: the pattern scenarios fly the mission of windd
plan-calibration, and the simulated vehicle flies its legs at the planned speeds, courses
and yaws (checked on the written truth.csv and flight.tlog, first part of the flight)."""

import math

import numpy as np
import pytest

from windd.cli import main
from windd.core import frames
from windd.logs import read_log
from windd.sim.mission import mission_builder
from windd.sim.scenarios import SCENARIOS, pattern_mission

DURATION_S = 150.0


def _planned_legs():
    """(t0, t1, velocity (3,), yaw rad) of every constant-speed piece in scenario time."""
    items, home = pattern_mission()
    traj = mission_builder(items, home).build()
    out, t = [], 0.0
    for seg in traj.segments:
        if type(seg).__name__ == "Move":
            mid = traj.setpoint(t + seg.duration / 2)
            v = np.array(mid[3:6])
            ta = np.linalg.norm(v) / seg.amax
            if seg.duration - 2 * ta > 4.0:
                out.append((t + ta + 1.5, t + seg.duration - ta - 0.5, v, mid[9]))
        t += seg.duration
    return out


@pytest.fixture(scope="module", params=["pattern-still-air", "pattern-steady-wind"])
def flown(request, tmp_path_factory):
    d = tmp_path_factory.mktemp(request.param)
    assert main(["sim", request.param, "--out", str(d), "--duration", str(DURATION_S),
                 "--seed", "1"]) == 0
    return request.param, d


def test_scenarios_fly_the_plan(flown) -> None:
    name, d = flown
    assert SCENARIOS[name].duration_s > 25 * 60
    with open(d / "truth.csv") as fh:
        head = fh.readline().strip().split(",")
    tr = np.loadtxt(d / "truth.csv", delimiter=",", skiprows=1)
    t = tr[:, 0] - tr[0, 0]
    vel = tr[:, [head.index(c) for c in ("vel_n", "vel_e", "vel_d")]]
    wind = tr[:, [head.index(c) for c in ("wind_n", "wind_e")]]
    log = read_log(d / "flight.tlog", "rpm", rotors=4)
    t_att = (log.att_t - log.att_t[0]) / 1e6 + (log.att_t[0] / 1e6 - tr[0, 0])
    yaw = frames.yaw_of_dcm_batch(frames.quat_to_dcm_batch(np.asarray(log.att_q, float)))
    legs = [g for g in _planned_legs() if g[1] < DURATION_S]
    assert len(legs) >= 6
    for t0, t1, v, psi in legs:
        m = (t >= t0) & (t <= t1)
        got = vel[m].mean(axis=0)
        assert np.linalg.norm(got - v) < 0.15, (t0, got, v)
        ma = (t_att >= t0) & (t_att <= t1)
        dy = math.degrees(math.atan2(np.sin(yaw[ma] - psi).mean(), np.cos(yaw[ma] - psi).mean()))
        assert abs(dy) < 3.0, (t0, dy)
    mean_wind = float(np.hypot(*wind[t > 5].mean(axis=0)))
    if name == "pattern-steady-wind":
        assert 3.0 < mean_wind < 5.5
    else:
        assert mean_wind < 1e-6


def test_fast_pass_flies_only_the_fast_legs_without_climbs() -> None:
    from windd.mission.pattern import plan_pattern
    from windd.sim.scenarios import FAST_PASS

    legs = plan_pattern(FAST_PASS).legs
    assert {g.speed_m_s for g in legs if g.kind == "leg"} == {5.0, 6.0, 7.0, 8.0}
    assert not [g for g in legs if g.kind in ("climb", "descent")]
    fast, full = SCENARIOS["pattern-steady-wind-fast"], SCENARIOS["pattern-steady-wind"]
    assert 12 * 60 < fast.duration_s < 0.6 * full.duration_s
    setup = fast.build(3)
    assert setup.anemometer_p is not None and setup.wind.knots_speed == (4.0,)
