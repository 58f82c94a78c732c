"""Calibration points: steady averages for a sweep of holds, decimated ticks for a dynamic
flight, block labels, and what a log gave and why ticks were dropped."""

from pathlib import Path

import numpy as np
import pytest

from tests.evaluation import synth
from windd import synthetic
from windd.calib.dataset import prepare_log
from windd.calib.points import PointParams, choose_mode, log_points
from windd.config import load_vehicle

RATE = 50.0


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("points")
    b, wind = synth.tunnel_sweep(seed=2)
    n = 3000
    t = np.arange(n) * 0.02
    vel = np.c_[2 * np.sin(t / 2), 2 * np.cos(t / 3), 0.5 * np.sin(t)]
    dyn, _ = synthetic.flight(vel, 0.5 * np.sin(t), np.zeros(3))
    truth = synth.write_truth(d / "tunnel_truth.csv", b.time_us, wind)
    # a truth that stops 20 s before the dynamic log does: those ticks are dropped
    short = synth.write_truth(d / "dyn_truth.csv", dyn.time_us[:-1000], np.zeros((n - 1000, 3)))
    return {"tunnel": synth.write_log(d / "tunnel.csv", synth.noisy(b, 2)),
            "tunnel_truth": truth,
            "dyn": synth.write_log(d / "dyn.csv", synth.noisy(dyn, 4)), "dyn_truth": short}


def test_a_sweep_of_holds_is_averaged_and_a_dynamic_flight_is_taken_tick_by_tick(logs) -> None:
    v = load_vehicle(synth.VEHICLE)
    p = PointParams()
    tunnel = prepare_log(logs["tunnel"], logs["tunnel_truth"], v)
    dyn = prepare_log(logs["dyn"], logs["dyn_truth"], v)
    assert choose_mode(tunnel, p) == "steady" and choose_mode(dyn, p) == "time"
    assert choose_mode(tunnel, PointParams("time")) == "time"
    assert choose_mode(dyn, p, unknown_wind=True) == "steady"
    pts, s = log_points(tunnel, 0, "steady", p, RATE)
    assert len(pts) == len(tunnel.segments) == s.points >= 30
    assert len(np.unique(pts.block)) == len(pts)            # a hold is its own block
    assert np.allclose(pts.weight, [len(g) / RATE for g in tunnel.segments])
    tp, ts = log_points(dyn, 1, "time", p, RATE)
    usable = int(dyn.usable.sum())
    assert len(tp) == -(-usable // round(p.decimate_s * RATE))
    assert (tp.log_index == 1).all() and (tp.kind == "time").all()
    span = float(np.ptp(tp.t0_s))                       # ≈ 38 s of usable flight
    assert len(np.unique(tp.block)) == int(span // p.block_s) + 1 == 2
    assert ts.dropped_s["truth missing"] == pytest.approx(20.0, abs=1.5)
    assert ts.dropped_s["warming up"] == pytest.approx(v.filter.warmup_s, abs=0.1)
    assert "time" in ts.describe() and "truth missing" in ts.describe()


def test_the_smoothing_window_averages_force_and_target_alike(logs) -> None:
    v = load_vehicle(synth.VEHICLE)
    dyn = prepare_log(logs["dyn"], logs["dyn_truth"], v)
    raw, _ = log_points(dyn, 0, "time", PointParams(smooth_s=0.0), RATE)
    sm, _ = log_points(dyn, 0, "time", PointParams(smooth_s=2.0), RATE)
    assert np.array_equal(raw.t0_s, sm.t0_s)
    # the window removes tick noise: the smoothed forces vary less from point to point
    assert np.diff(sm.f_c[:, 0]).std() < 0.7 * np.diff(raw.f_c[:, 0]).std()
    with pytest.raises(ValueError, match="points mode"):
        PointParams("hold")
