"""The lag term of σ (windd.core.lag_sigma): streaming equals batch, it stays small in steady
air, and in changing air it reads the estimate's actual lag error."""

import dataclasses
import math

import numpy as np
import pytest

from windd import synthetic
from windd.core import frames
from windd.core.dynamic_filter import FilterSchedule
from windd.core.estimator import WindEstimator
from windd.core.lag_sigma import LagSigma, lag_variance_batch
from windd.core.model_fit import fit_wind_model
from windd.core.telemetry import SampleFlag
from windd.core.wind_model import WindModel

from .test_body_frame import BODY, _rotating_flight
from .test_body_frame import model as body_model  # noqa: F401  (the fixture)
from .test_estimator import _messy_batch


def _with_lag(model: WindModel) -> WindModel:
    return dataclasses.replace(model, meta={**model.meta, "sigma_lag": True})


@pytest.fixture(scope="module")
def heading_model() -> WindModel:
    return _with_lag(fit_wind_model(synthetic.tunnel_table(yaw_step_deg=10.0), "synthetic"))


def _agree(est: WindEstimator, b) -> None:
    out = est.run_batch(b)
    stream = [est.step(b.row(i)) for i in range(len(b))]
    for name in ("sigma_h", "sigma_v"):
        s = np.array([getattr(e, name) for e in stream])
        assert np.array_equal(np.isnan(s), np.isnan(getattr(out, name)))
        assert np.nanmax(np.abs(s - getattr(out, name))) < 1e-9
    assert [int(e.flags) for e in stream] == out.flags.tolist()


def test_lag_variance_streaming_equals_batch_with_held_ticks() -> None:
    rng = np.random.default_rng(4)
    n = 3000
    y = np.cumsum(rng.normal(scale=0.05, size=(n, 3)), axis=0)
    speed = 5 + 4 * np.sin(np.arange(n) / 300)
    moved = rng.random(n) > 0.1
    moved[:7] = False
    sched = FilterSchedule()
    var_h, var_v = lag_variance_batch(y, speed, moved, sched, 0.5, 0.02)
    ls = LagSigma(sched, 0.5, 0.02)
    for k in range(n):
        if moved[k]:
            h, v = ls.step(tuple(y[k]), float(speed[k]))
            assert h == pytest.approx(var_h[k], abs=1e-12)
            assert v == pytest.approx(var_v[k], abs=1e-12)
    assert not var_h[:7].any() and var_h[-1] > 0


def test_estimator_sigma_streaming_equals_batch_heading_frame(heading_model: WindModel
                                                              ) -> None:
    _agree(WindEstimator(synthetic.params(), heading_model), _messy_batch())


def test_estimator_sigma_streaming_equals_batch_body_frame_through_tilt_and_gaps(
        body_model: WindModel) -> None:  # noqa: F811
    dcm, vel, wind = _rotating_flight(5000, seed=3)
    b, _ = synthetic.flight(vel, frames.yaw_of_dcm_batch(dcm), wind)
    q = b.q.copy()
    q[2500:2561] = frames.euler_to_quat_batch(np.full(61, math.radians(70)), np.zeros(61),
                                              np.zeros(61)).reshape(-1, 4)
    t = b.time_us.copy()
    t[4000:] += 2_000_000
    flags = b.flags.copy()
    flags[4500] = int(SampleFlag.REBOOT)
    b = dataclasses.replace(b, q=q, time_us=t, flags=flags)
    _agree(WindEstimator(BODY, _with_lag(body_model)), b)


def test_steady_wind_adds_nothing_and_a_changing_wind_reads_the_lag_error(
        heading_model: WindModel) -> None:
    n = 6000
    t = np.arange(n) * synthetic.DT
    steady, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), np.array([4.0, 1.0, 0.0]))
    # a wind swinging ±3 m/s over 25 s: the estimate lags it by τ_e ≈ 2 s
    w = np.c_[4 + 3 * np.sin(2 * np.pi * t / 25), np.ones(n), np.zeros(n)]
    gusty, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), w)
    plain = dataclasses.replace(heading_model, meta={**heading_model.meta, "sigma_lag": False})
    sel = slice(1500, None)
    on, off = (WindEstimator(synthetic.params(), m) for m in (heading_model, plain))
    a, b = on.run_batch(steady), off.run_batch(steady)
    assert np.nanmax(a.sigma_h[sel] - b.sigma_h[sel]) < 0.01
    g = on.run_batch(gusty)
    err = g.wind_n[sel, :2] - w[sel, :2]
    rms_err = float(np.sqrt(np.nanmean(np.sum(err**2, axis=1))))
    rms_lag = float(np.sqrt(np.nanmean(2 * g.lag_var[sel, 0])))
    assert rms_err > 0.3                        # the estimate does lag
    assert 0.6 * rms_err < rms_lag < 1.3 * rms_err
    assert np.nanmean(g.sigma_h[sel]) > np.nanmean(off.run_batch(gusty).sigma_h[sel]) + 0.1
