"""The baselines' still-air trim (windd.baselines.trim): a hover measures each map's input
offset in the frame a body-fixed offset is constant in, and the trimmed map undoes it."""

import math

import numpy as np
import pytest

from tests.baselines.test_pipeline import P, maps  # noqa: F401 - the fitted maps fixture
from windd import synthetic
from windd.baselines import BaselineEstimator
from windd.baselines.trim import TrimmedMap, baseline_trim
from windd.core.telemetry import SampleBatch

OFFSET_MS2 = np.array([0.06, -0.05, 0.0])  # accelerometer offset, FRD
TOL = {"force": 0.02, "accel": 0.003, "tilt": 1e-4}  # N, m/s², unit vector: 5 % of offset


def _flight(offset: np.ndarray) -> tuple[SampleBatch, np.ndarray]:
    """20 s of still-air hover at yaw 0.7 rad, then 4 m/s wind from the side (yaw turned
    by 180° halfway), with ``offset`` on the accelerometer."""
    n_still, n_wind = 1000, 1500
    a = math.radians(200.0)
    wind = np.zeros((n_still + n_wind, 3))
    wind[n_still:] = [4.0 * math.cos(a), 4.0 * math.sin(a), 0.0]
    yaw = np.full(n_still + n_wind, 0.7)
    yaw[n_still:] = a + math.pi / 2
    yaw[n_still + n_wind // 2:] += math.pi
    b, _ = synthetic.flight(np.zeros((len(yaw), 3)), yaw, wind)
    return SampleBatch(b.time_us, b.q, b.accel_b + offset, b.vel_n, b.thrust, b.flags), wind


def test_zero_trim_is_the_map_itself(maps) -> None:  # noqa: F811
    b, _ = _flight(np.zeros(3))
    for m in maps:
        a = BaselineEstimator(P, m).run(b).wind_n
        t = BaselineEstimator(P, TrimmedMap(m, (0.0, 0.0, 0.0))).run(b).wind_n
        np.testing.assert_array_equal(a, t)


def test_trim_measures_the_offset_and_the_trimmed_map_removes_it(maps) -> None:  # noqa: F811
    clean, _ = _flight(np.zeros(3))
    b, wind = _flight(OFFSET_MS2)
    t0 = int(b.time_us[0])
    window = (t0 + 3_000_000, t0 + 19_000_000)
    expect = {"force": P.mass_kg * OFFSET_MS2, "accel": OFFSET_MS2, "tilt": np.zeros(3)}
    for m in maps:
        est = BaselineEstimator(P, m)
        trim = baseline_trim(est, b, *window) - baseline_trim(est, clean, *window)
        assert np.abs(trim[:2] - expect[m.front_end][:2]).max() < TOL[m.front_end], (m.name,
                                                                                   trim)
        full = baseline_trim(est, b, *window)
        out = BaselineEstimator(P, TrimmedMap(m, tuple(full))).run(b)
        raw = est.run(b)
        t = (out.time_us - t0) / 1e6
        sel = out.valid & (t > 28) & (np.abs(t - 35) > 6)  # windy, away from the turn

        def err(w: np.ndarray, sel: np.ndarray = sel) -> float:
            return float(np.sqrt(np.mean(np.hypot(*(w[sel, :2] - wind[sel, :2]).T) ** 2)))
        assert err(out.wind_n) < 0.25, m.name
        if m.front_end != "tilt":   # the accelerometer offset moves the force maps only
            assert err(out.wind_n) < err(raw.wind_n) - 0.05, m.name
        assert TrimmedMap(m, tuple(full)).to_dict()["trim"] == pytest.approx(list(full))


def test_a_window_without_ticks_is_an_error(maps) -> None:  # noqa: F811
    b, _ = _flight(np.zeros(3))
    with pytest.raises(ValueError, match="no usable ticks"):
        baseline_trim(BaselineEstimator(P, maps[0]), b, 0, 1000)
