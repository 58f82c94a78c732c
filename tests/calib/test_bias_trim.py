"""Online bias trim: a marked still-air hover re-estimates the zero-airspeed force offset,
bounded and refused when the hover was not one."""

import numpy as np
import pytest

from windd import synthetic
from windd.calib.bias_trim import BiasTrim, TrimParams, apply_trim, zero_airspeed_force
from windd.core.model_fit import fit_wind_model


@pytest.fixture(scope="module")
def model():
    return fit_wind_model(synthetic.tunnel_table(), "synthetic", "vector")


def _hover(trim: BiasTrim, f0, seconds=20.0, speed=0.0, sd=0.08, seed=0):
    rng = np.random.default_rng(seed)
    trim.start(0)
    n = int(seconds * 50)
    for k in range(n):
        trim.push(k * 20_000, tuple(f0 + rng.normal(scale=sd, size=3)),
                  (speed if k == n // 2 else 0.0, 0.0, 0.0))
    return trim.finish(n * 20_000)


def test_zero_airspeed_force_reads_zero(model) -> None:
    z = zero_airspeed_force(model)
    assert np.abs(model.predict1(*z)).max() < 1e-3


def test_trim_recovers_a_new_offset_and_the_trimmed_model_reads_calm(model) -> None:
    z = zero_airspeed_force(model)
    delta = np.array([0.3, -0.4, 0.9])
    r = _hover(BiasTrim(model), z + delta)
    assert r.accepted, r.reason
    assert np.abs(np.subtract(r.trim_n, delta)).max() < 0.03
    before = np.hypot(*model.predict1(*(z + delta))[:2])
    m2 = apply_trim(model, r.trim_n)
    after = np.abs(m2.predict1(*(z + delta))).max()
    assert before > 0.3 and after < 0.1
    # away from zero the trimmed map is the old map moved by the trim
    f = model.table.f_c[::7]
    assert np.abs(m2.predict(f + np.asarray(r.trim_n)) - model.predict(f))[:, :2].max() < 0.1


@pytest.mark.parametrize("kw, why", [
    ({"seconds": 8.0}, "too short"),
    ({"speed": 0.8}, "not a hover"),
    ({"sd": 1.0}, "not steady"),
])
def test_refusals(model, kw, why) -> None:
    r = _hover(BiasTrim(model), zero_airspeed_force(model) + 0.2, **kw)
    assert not r.accepted and why in r.reason and r.trim_n == (0.0, 0.0, 0.0)


def test_bound(model) -> None:
    r = _hover(BiasTrim(model, TrimParams(bound_n=(0.5, 0.5, 2.0))),
               zero_airspeed_force(model) + np.array([0.8, 0.0, 0.0]))
    assert not r.accepted and "beyond the bound" in r.reason and "recalibrate" in r.reason
    assert r.as_dict()["measured_n"][0] == pytest.approx(r.measured_n[0])


def test_trim_sets_the_hybrid_direction_offset_to_the_hover_force(model) -> None:
    """After a trim the direction model's zero-airspeed force is the measured hover force,
    not its own intercept moved by the trim (the two zeros of a calibration differ)."""
    z = zero_airspeed_force(model)
    hover = z + np.array([0.25, -0.15, 0.3])
    r = _hover(BiasTrim(model), hover, sd=0.0)
    m2 = apply_trim(model, r.trim_n)
    assert m2.direction is not None
    np.testing.assert_allclose(m2.direction.offset, hover[:2], atol=1e-6)
    assert m2.meta["direction"]["offset_n"] == list(m2.direction.offset)
