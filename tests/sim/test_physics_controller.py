"""The controller tracks every trajectory kind the scenarios use."""

from __future__ import annotations

import math

import numpy as np
import pytest

from windd.sim.record import fly
from windd.sim.scenarios import ROTATION_END_S


def _yaw_err(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.angle(np.exp(1j * (a - b))))


def _pos_err(rec) -> np.ndarray:
    return rec["true_pos_n"] - rec["setpoint"][:, :3]


@pytest.mark.parametrize("airframe", ["m300", "small"])
def test_hover_holds_position_and_heading(airframe: str) -> None:
    rec = fly("indoor-hover", airframe, rate_hz=20.0, duration_s=ROTATION_END_S + 40.0)
    late = rec["t_s"] > ROTATION_END_S + 5
    assert np.sqrt((_pos_err(rec)[late] ** 2).mean()) < 0.03
    assert np.abs(_yaw_err(rec["true_yaw"], rec["setpoint"][:, 9])[late]).max() < 0.5
    # the opening turn: a full circle of heading, in place
    turn = rec["t_s"] < ROTATION_END_S
    assert np.degrees(np.ptp(np.unwrap(rec["true_yaw"][turn]))) > 355.0
    assert np.sqrt((_pos_err(rec)[turn] ** 2).sum(axis=1)).max() < 0.1


def test_yaw_steps_in_the_tunnel() -> None:
    rec = fly("tunnel-sweep-short", rate_hz=20.0)
    err = np.abs(_yaw_err(rec["true_yaw"], rec["setpoint"][:, 9]))
    t = rec["t_s"]
    phase = (t - 10.0) % 86.0  # 6 s ramp + 8 yaw holds of 10 s per speed
    settled = (phase > 6.0) & ((phase - 6.0) % 10.0 > 5.0)
    assert err[settled].max() < 1.0
    assert err.max() < 50.0  # 45° steps, bounded overshoot
    assert np.sqrt((_pos_err(rec) ** 2).sum(axis=1).mean()) < 0.15  # holds station at 8 m/s


def test_climbs_and_descents_reach_the_commanded_speed() -> None:
    rec = fly("vertical-sweep", rate_hz=20.0)
    sp_v, sp_a = rec["setpoint"][:, 5], rec["setpoint"][:, 8]
    vd = rec["true_vel_n"][:, 2]
    for speed in (1.0, 3.0, 5.0):
        for sign in (-1.0, 1.0):
            sel = (np.abs(sp_v - sign * speed) < 1e-9) & (sp_a == 0.0)
            sel &= np.concatenate([np.zeros(40, bool), sel[:-40]])  # 2 s into the leg
            assert sel.sum() > 100
            assert vd[sel].mean() == pytest.approx(sign * speed, rel=0.03)


def test_figure_eight_tracking_and_heading() -> None:
    rec = fly("indoor-figure8", rate_hz=20.0)
    err = _pos_err(rec)
    assert np.sqrt((err[:, :2] ** 2).sum(axis=1).mean()) < 0.3
    speed = np.linalg.norm(rec["true_vel_n"][:, :2], axis=1)
    assert 0.8 < speed.max() < 2.5
    moving = speed > 0.5
    course = np.arctan2(rec["true_vel_n"][:, 1], rec["true_vel_n"][:, 0])
    assert np.median(np.abs(_yaw_err(rec["true_yaw"], course)[moving])) < 15.0
    assert np.ptp(np.unwrap(rec["true_yaw"])) > math.pi  # the heading keeps changing


def test_fast_translations_along_each_axis() -> None:
    rec = fly("indoor-translation", rate_hz=20.0)
    v = rec["true_vel_n"]
    assert np.abs(v[:, 0]).max() > 4.5 and np.abs(v[:, 1]).max() > 4.5
    assert np.abs(v[:, 2]).max() > 2.2
    assert np.sqrt((_pos_err(rec) ** 2).sum(axis=1).mean()) < 0.5
    assert np.abs(rec["acc_n"][:, :2]).max() > 2.5


def test_circles_in_wind() -> None:
    rec = fly("outdoor-circle", rate_hz=20.0)
    t = rec["t_s"]
    on = (t > ROTATION_END_S + 20) & (t < rec.vehicle.duration_s - 20)
    circle = next(s for s in rec.vehicle.setup.trajectory.segments
                  if type(s).__name__ == "Circle")
    c = np.array(circle.center[:2])
    radius = np.linalg.norm(rec["true_pos_n"][on, :2] - c, axis=1)
    assert radius.mean() == pytest.approx(5.0, abs=0.2)
    assert radius.std() < 0.3
    assert np.abs(rec["ar_n"][on, :2]).max() > 4.0  # airflow from every side


def test_random_free_legs() -> None:
    rec = fly("outdoor-free", seed=5, rate_hz=20.0)
    kinds = rec.vehicle.setup.trajectory.kinds()
    assert kinds.count("Move") >= 10
    assert np.sqrt((_pos_err(rec) ** 2).sum(axis=1).mean()) < 0.8
    anemo = np.array(rec.vehicle.setup.anemometer_p[:2])
    dist = np.linalg.norm(rec["true_pos_n"][:, :2] - anemo, axis=1)
    assert 4.0 < dist[rec["t_s"] > ROTATION_END_S + 20].mean() < 11.0
    assert np.ptp(np.linalg.norm(rec["true_vel_n"], axis=1)) > 2.0
    other = fly("outdoor-free", seed=6, rate_hz=20.0, duration_s=ROTATION_END_S + 30.0)
    k = len(other["t_s"]) - 1
    assert not np.allclose(other["setpoint"][-1, :3], rec["setpoint"][k, :3])
