"""WindEstimator end to end on noise-free synthetic flights (tests/core/synthetic.py)."""

import dataclasses
import math

import numpy as np
import pytest

from windd import synthetic
from windd.core.estimator import EstimateFlag, ModelMismatchError, WindEstimator
from windd.core.frames import angle_diff_deg
from windd.core.model_fit import fit_wind_model
from windd.core.telemetry import SampleBatch, SampleFlag
from windd.core.wind_model import WindModel


@pytest.fixture(scope="module")
def model() -> WindModel:
    return fit_wind_model(synthetic.tunnel_table(yaw_step_deg=10.0), "synthetic")


def _settled(out, seconds: float = 15.0) -> np.ndarray:
    t = (out.time_us - out.time_us[0]) / 1e6
    return out.valid & (t > seconds)


@pytest.mark.parametrize("form", ["vector", "scalar"])
@pytest.mark.parametrize("speed,heading_deg,yaw_deg", [
    (0.0, 0.0, 0.0), (2.0, 45.0, 10.0), (5.0, 200.0, 200.0), (7.5, 300.0, 90.0),
    (3.0, 90.0, 270.0)])
def test_constant_velocity_in_still_air_reports_zero_wind(model: WindModel, form: str,
                                                          speed: float, heading_deg: float,
                                                          yaw_deg: float) -> None:
    """A_w = A_r + v, so a vehicle moving at v in still air reports zero wind."""
    n = 2000
    h = math.radians(heading_deg)
    vel = np.tile([speed * math.cos(h), speed * math.sin(h), 0.0], (n, 1))
    yaw = np.full(n, math.radians(yaw_deg))
    batch, _ = synthetic.flight(vel, yaw, np.zeros(3))
    out = WindEstimator(synthetic.params(form=form), model).run_batch(batch)
    sel = _settled(out)
    assert sel.sum() > 500
    tol = 0.05 if form == "vector" else 0.15
    assert np.abs(out.wind_n[sel]).max() < tol


@pytest.mark.parametrize("form", ["vector", "scalar", "hybrid"])
@pytest.mark.parametrize("wind_speed,from_deg,yaw_deg", [
    (1.0, 0.0, 0.0), (4.0, 135.0, 30.0), (8.0, 250.0, 250.0), (6.0, 10.0, 180.0)])
def test_hover_in_tunnel_wind_reports_the_tunnel_wind(model: WindModel, form: str,
                                                      wind_speed: float, from_deg: float,
                                                      yaw_deg: float) -> None:
    n = 1500
    a = math.radians(from_deg)
    wind = np.array([-wind_speed * math.cos(a), -wind_speed * math.sin(a), 0.0])
    batch, _ = synthetic.flight(np.zeros((n, 3)), np.full(n, math.radians(yaw_deg)), wind)
    est = WindEstimator(synthetic.params(form=form), model)
    out = est.run_batch(batch)
    sel = _settled(out)
    err = out.wind_n[sel] - wind
    assert np.abs(err).max() < {"vector": 0.05, "hybrid": 0.1, "scalar": 0.2}[form]
    for i in range(len(batch)):
        last = est.step(batch.row(i))
    assert last.valid
    assert abs(angle_diff_deg(last.dir_from_deg, from_deg)) < 1.0


def test_lag_matching_removes_acceleration_error(model: WindModel) -> None:
    """Accelerating in still air: lag-matched wind stays near zero; the paper's form does not."""
    n = 3000
    t = np.arange(n) * synthetic.DT
    vel = np.c_[4.0 * np.sin(2 * np.pi * t / 10.0), 3.0 * np.sin(2 * np.pi * t / 7.0), np.zeros(n)]
    batch, _ = synthetic.flight(vel, np.zeros(n), np.zeros(3))
    lag = WindEstimator(synthetic.params(lag_matching=True), model).run_batch(batch)
    raw = WindEstimator(synthetic.params(lag_matching=False), model).run_batch(batch)
    sel = _settled(lag, 10.0)
    rms = lambda o: float(np.sqrt(np.mean(np.sum(o.wind_n[sel, :2] ** 2, axis=1))))  # noqa: E731
    assert rms(lag) < 0.5 * rms(raw)
    assert rms(lag) < 0.3


def _messy_batch(n: int = 10_000) -> SampleBatch:
    rng = np.random.default_rng(7)
    t = np.arange(n) * synthetic.DT
    vel = np.c_[3 * np.sin(t / 5), 2 * np.cos(t / 3), 0.5 * np.sin(t / 2)]
    yaw = 0.3 * t
    wind = np.c_[2 + np.sin(t / 20), -3 + np.cos(t / 15), 0.2 * np.sin(t / 9)]
    b, _ = synthetic.flight(vel, yaw, wind)
    accel = b.accel_b + rng.normal(scale=0.2, size=b.accel_b.shape)
    rpm = b.thrust + rng.normal(scale=15, size=b.thrust.shape)
    flags = b.flags.copy()
    time_us = b.time_us.copy()
    flags[2000:2010] = int(SampleFlag.STALE_IMU)          # a short dropout: state held
    flags[4000:4100] = int(SampleFlag.NO_THRUST)          # a 2 s gap: reset
    flags[6000] = int(SampleFlag.REBOOT)                  # a reboot
    time_us[6000:] -= time_us[6000] - 1_000_000           # ... and the clock restarts
    accel[7000] = np.nan                                  # poison that must not enter
    rpm[7500] = np.inf
    return SampleBatch(time_us, b.q, accel, b.vel_n, rpm, flags)


@pytest.mark.parametrize("lag_matching,form,horizontal_input", [
    (True, "vector", "full"), (False, "vector", "full"), (True, "scalar", "full"),
    (False, "scalar", "full"), (True, "vector", "thrust-free"), (True, "hybrid", "full"),
    (False, "hybrid", "full")])
def test_streaming_equals_batch_over_1e4_samples(model: WindModel, lag_matching: bool,
                                                 form: str, horizontal_input: str) -> None:
    b = _messy_batch()
    if horizontal_input != "full":
        model = dataclasses.replace(model, meta={**model.meta,
                                                 "horizontal_input": horizontal_input})
    est = WindEstimator(synthetic.params(lag_matching=lag_matching, form=form,
                                         horizontal_input=horizontal_input), model)
    out = est.run_batch(b)
    stream = [est.step(b.row(i)) for i in range(len(b))]
    for name in ("wind_n", "air_rel_n", "force_c"):
        s = np.array([getattr(e, name) for e in stream])
        assert np.array_equal(np.isnan(s), np.isnan(getattr(out, name)))
        assert np.nanmax(np.abs(s - getattr(out, name))) < 1e-9
    for name in ("sigma_h", "sigma_v"):
        s = np.array([getattr(e, name) for e in stream])
        assert np.array_equal(np.isnan(s), np.isnan(getattr(out, name)))
        assert np.nanmax(np.abs(s - getattr(out, name))) < 1e-9
    assert [int(e.flags) for e in stream] == out.flags.tolist()
    assert [e.valid for e in stream] == out.valid.tolist()
    # The dropout, the gap, the reboot and the poison each show in the flags.
    assert not out.valid[2000:2010].any() and out.valid[2011]
    assert out.flags[4100] & EstimateFlag.RESET and not out.valid[4100]
    assert out.flags[6001] & EstimateFlag.RESET
    assert not out.valid[7000] and not out.valid[7500] and out.valid[7001]
    assert np.isfinite(out.wind_n[out.valid]).all()


def test_no_model_still_reports_the_observer_force() -> None:
    n = 300
    b, f_e = synthetic.flight(np.zeros((n, 3)), np.zeros(n), np.array([3.0, 0, 0]))
    out = WindEstimator(synthetic.params(), None).run_batch(b)
    assert not out.valid.any()
    assert (out.flags & EstimateFlag.NO_MODEL).all()
    assert np.allclose(out.force_c[-1], f_e[-1], atol=1e-6)


def test_extrapolation_is_flagged_and_sigma_grows(model: WindModel) -> None:
    n = 1500
    inside, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), np.array([6.0, 0, 0]))
    outside, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), np.array([14.0, 0, 0]))
    est = WindEstimator(synthetic.params(), model)
    a, b = est.run_batch(inside), est.run_batch(outside)
    assert not (a.flags[-1] & EstimateFlag.EXTRAPOLATED)
    assert b.flags[-1] & EstimateFlag.EXTRAPOLATED
    assert b.valid[-1] and b.sigma_h[-1] > a.sigma_h[-1]


def test_model_calibrated_with_other_horizontal_input_is_refused(model: WindModel) -> None:
    with pytest.raises(ModelMismatchError, match="calibrated with horizontal_input 'full'"):
        WindEstimator(synthetic.params(horizontal_input="thrust-free"), model)
