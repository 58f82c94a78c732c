"""σ beyond the calibrated range grows with the distance beyond, continuously from the flag's
threshold: 1 + the distance in units of the calibrated span, capped, NaN-safe, the same
one force at a time and in arrays."""

import math

import numpy as np
import pytest

from windd.core.uncertainty import MAX_SIGMA_GROWTH, SECTORS, CalibratedRange


def _range(limit: float = 2.0) -> CalibratedRange:
    return CalibratedRange(tuple([limit] * SECTORS), fz_min=-1.0, fz_max=3.0, margin=0.05)


def test_inside_the_range_and_its_margin_sigma_does_not_grow() -> None:
    r = _range()
    for f in ((0.0, 0.0), (1.0, 1.0), (2.0 * 1.05, 0.0)):
        assert r.growth_h1(*f) == 1.0 and not r.outside_h(np.array([f]))[0]
    assert r.growth_z1(3.0 + 0.05 * 4.0) == 1.0 and r.growth_z1(-1.0) == 1.0


def test_beyond_it_sigma_grows_by_the_distance_in_calibrated_spans() -> None:
    r = _range()
    edge = 2.0 * 1.05
    assert r.growth_h1(edge * 1.001, 0.0) == pytest.approx(1.001)   # continuous at the edge
    assert r.growth_h1(0.0, -2 * edge) == pytest.approx(2.0)        # twice the force: doubled
    assert r.outside_h(np.array([[0.0, -2 * edge]]))[0]
    hi = 3.0 + 0.05 * 4.0
    assert r.growth_z1(hi + 4.0) == pytest.approx(2.0)              # one span beyond
    assert r.growth_z1(-1.2 - 2.0) == pytest.approx(1.5)
    assert r.growth_h1(100.0, 0.0) == MAX_SIGMA_GROWTH
    assert r.growth_z1(1e6) == MAX_SIGMA_GROWTH


def test_a_direction_no_calibration_force_had_gets_the_cap_and_nan_none() -> None:
    lim = [2.0] * SECTORS
    lim[0:3] = [0.0, 0.0, 0.0]          # sector 1 and both neighbours empty
    r = CalibratedRange(tuple(lim), fz_min=0.0, fz_max=0.0)
    ang = -math.pi + 1.5 * 2 * math.pi / SECTORS
    f = (0.5 * math.cos(ang), 0.5 * math.sin(ang))
    assert r.growth_h1(*f) == MAX_SIGMA_GROWTH
    assert r.growth_h1(0.0, 0.0) == 1.0
    assert r.growth_z1(0.1) == MAX_SIGMA_GROWTH and r.growth_z1(0.0) == 1.0
    assert r.growth_h1(math.nan, 0.0) == 1.0 and r.growth_z1(math.nan) == 1.0


def test_the_arrays_agree_with_one_force_at_a_time() -> None:
    rng = np.random.default_rng(3)
    r = CalibratedRange(tuple(rng.uniform(0.5, 3.0, SECTORS)), fz_min=-1.0, fz_max=2.0)
    f = rng.normal(0.0, 2.5, (2000, 3))
    f[::97] = np.nan
    np.testing.assert_allclose(r.growth_h(f), [r.growth_h1(*x[:2]) for x in f], rtol=1e-12)
    np.testing.assert_allclose(r.growth_z(f), [r.growth_z1(x[2]) for x in f], rtol=1e-12)
    assert (r.outside_h(f) == (r.growth_h(f) > 1.0)).all()
    assert 0.1 < r.outside_h(f).mean() < 0.9
