"""The operator's trim: a still-air hover or a 360° turn in wind measures the force offset,
bounded and refused when the hover was not one; the estimator then subtracts it."""

import math

import numpy as np
import pytest

from windd import synthetic
from windd.core.estimator import WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.core.telemetry import SampleBatch
from windd.core.trim import TrimCollector, TrimParams, zero_airspeed_force

DT = 0.02


@pytest.fixture(scope="module")
def model():
    return fit_wind_model(synthetic.tunnel_table(), "synthetic", "vector")


def _hover(trim: TrimCollector, model, f0, seconds=20.0, speed=0.0, sd=0.08, seed=0):
    rng = np.random.default_rng(seed)
    trim.start(0)
    n = int(seconds * 50)
    for k in range(n):
        trim.push(k * 20_000, tuple(f0 + rng.normal(scale=sd, size=3)),
                  (speed if k == n // 2 else 0.0, 0.0, 0.0), 0.3)
    return trim.finish(n * 20_000, model, DT)


def test_zero_airspeed_force_reads_zero(model) -> None:
    z = zero_airspeed_force(model)
    assert np.abs(model.predict1(*z)).max() < 1e-3
    assert model.direction.offset == pytest.approx(tuple(z[:2]), abs=1e-9)


def test_still_air_trim_recovers_a_new_offset_and_the_estimator_reads_calm(model) -> None:
    z = zero_airspeed_force(model)
    delta = np.array([0.3, -0.4, 0.9])
    r = _hover(TrimCollector(), model, z + delta)
    assert r.accepted and r.kind == "still-air", r.reason
    assert np.abs(np.subtract(r.trim_n, delta)).max() < 0.03
    assert 0 < max(r.sd_n) < 0.03
    assert np.hypot(*model.predict1(*(z + delta))[:2]) > 0.3
    corrected = z + delta - np.asarray(r.trim_n)
    assert np.abs(model.predict1(*corrected)).max() < 0.1


@pytest.mark.parametrize("kw, why", [
    ({"seconds": 8.0}, "too short"),
    ({"speed": 0.8}, "not a hover"),
    ({"sd": 1.0}, "not steady"),
])
def test_refusals(model, kw, why) -> None:
    r = _hover(TrimCollector(), model, zero_airspeed_force(model) + 0.2, **kw)
    assert not r.accepted and why in r.reason and r.trim_n == (0.0, 0.0, 0.0)


def test_bound(model) -> None:
    r = _hover(TrimCollector(TrimParams(bound_n=(0.5, 0.5, 2.0))), model,
               zero_airspeed_force(model) + np.array([0.8, 0.0, 0.0]))
    assert not r.accepted and "beyond the bound" in r.reason and "recalibrate" in r.reason
    assert r.as_dict()["measured_n"][0] == pytest.approx(r.measured_n[0])


def test_the_default_bound_grows_with_the_vehicles_prior(model) -> None:
    assert TrimParams().bounds(None) == (1.0, 1.0, 2.5)
    assert TrimParams().bounds((0.1, 0.1, 0.3)) == (1.0, 1.0, 2.5)       # 1.5 mg, 6.5 kg
    assert TrimParams().bounds((1.0, 1.0, 1.6)) == pytest.approx((5.0, 5.0, 8.0))  # 25 kg
    assert TrimParams(bound_n=(0.5, 0.5, 2.0)).bounds((1.0, 1.0, 1.6)) == (0.5, 0.5, 2.0)
    big = zero_airspeed_force(model) + np.array([1.8, 0.0, 0.0])
    assert not _hover(TrimCollector(), model, big).accepted
    heavy = _hover(TrimCollector(prior_sd_n=(1.0, 1.0, 1.6)), model, big)
    assert heavy.accepted and heavy.trim_n[0] == pytest.approx(1.8, abs=0.03), heavy.reason


def _turning_hover(wind: np.ndarray, offset_m_s2: tuple[float, float], seconds: float,
                   turn_deg: float, seed: int = 0) -> SampleBatch:
    """A hover that turns its heading steadily through ``turn_deg`` in a steady wind, with
    an accelerometer reading ``offset_m_s2`` more along body x, y (another flight's)."""
    n = int(seconds / DT)
    yaw = np.radians(np.linspace(0.0, turn_deg, n)) - math.pi
    yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
    b, _ = synthetic.flight(np.zeros((n, 3)), yaw, wind)
    rng = np.random.default_rng(seed)
    acc = b.accel_b + np.array([*offset_m_s2, 0.0]) + rng.normal(0, 0.05, (n, 3))
    return SampleBatch(b.time_us, b.q, acc, b.vel_n, b.thrust, b.flags)


def _trim_over(b: SampleBatch, model) -> tuple[WindEstimator, object]:
    """The estimator over ``b`` with a trim marked from its 150th tick to its end."""
    est = WindEstimator(synthetic.params(), model)
    for i in range(len(b)):
        if i == 150:
            est.trim_start(int(b.time_us[i]))
        est.step(b.row(i))
    return est, est.trim_finish(int(b.time_us[-1]) + 20_000)


def test_a_360_degree_turn_in_wind_measures_the_offset_a_still_air_trim_cannot(model) -> None:
    wind = np.array([2.5, -1.5, 0.0])
    off = (0.04, -0.03)                      # m/s²: 0.26 N and −0.20 N on the 6.5 kg vehicle
    b = _turning_hover(wind, off, 50.0, 460.0)
    est, r = _trim_over(b, model)
    assert r.accepted and r.kind == "rotation", r.reason
    assert r.heading_range_deg > 360
    # the calibration's own flights had none of this offset: it is all the trim's
    expect = np.array(off) * synthetic.MASS
    assert np.abs(np.array(r.trim_n[:2]) - expect).max() < 0.04, (r.trim_n, expect)
    assert np.abs(np.array(r.wind_n) - wind[:2]).max() < 0.15
    assert max(r.sd_n) < 0.05
    assert est.offset_state().b == pytest.approx(r.trim_n[:2])
    # in 2.9 m/s the mean vertical force holds the airspeed's own: z is left untrimmed
    assert not r.vertical_trimmed and r.trim_n[2] == 0.0 and math.isnan(r.sd_n[2])
    assert math.isfinite(est.step(b.row(len(b) - 1)).sigma_v)
    # a still-air trim of the same hover would read the wind as offset: it refuses
    still = TrimCollector(TrimParams(rotation_min_deg=3600))
    e2 = WindEstimator(synthetic.params(), model)
    still.start(int(b.time_us[150]))
    for i in range(len(b)):
        e = e2.step(b.row(i))
        still.push(int(b.time_us[i]), e.force_c, tuple(b.vel_n[i]), 0.0)
    r2 = still.finish(int(b.time_us[-1]), model, DT)
    assert r2.kind == "still-air"
    assert not r2.accepted or np.abs(np.array(r2.trim_n[:2]) - expect).max() > 0.3


def test_a_trim_is_kept_through_resets_and_cleared_on_request(model) -> None:
    est = WindEstimator(synthetic.params(), model)
    est.set_offset((0.2, -0.1, 0.3), (0.01, 0.01))
    est.reset()
    assert est.offset_state().b == pytest.approx((0.2, -0.1))
    est.clear_offset()
    assert est.offset_state().b == (0.0, 0.0)


@pytest.mark.parametrize(("wind", "vertical"), [((2.5, -1.5, 0.0), False),
                                                ((0.4, 0.3, 0.0), True)])
def test_one_full_turn_is_a_rotation_trim_and_z_is_trimmed_only_in_light_wind(
        model, wind, vertical) -> None:
    """An operator's one full turn (its measured heading range a little under 360°) is a
    rotation trim; its vertical part is measured only when the wind it found is light."""
    # the mark keeps the last 34 s (after 3 s unmarked and 3 s of settling): 357° of turn
    b = _turning_hover(np.array(wind), (0.04, -0.03), 40.0, 357.0 * 40.0 / 34.0)
    _, r = _trim_over(b, model)
    assert r.accepted and r.kind == "rotation", r.reason
    assert 300 < r.heading_range_deg < 360
    assert r.vertical_trimmed is vertical and r.as_dict()["vertical_trimmed"] is vertical
    assert math.isfinite(r.sd_n[2]) is vertical
