"""tools/sigma_coverage.py: what an honest σ covers, per definition."""

import numpy as np
import sigma_coverage as sc

RNG = np.random.default_rng(7)
N = 200_000


def test_errors_along_one_axis_are_covered_as_a_gaussian_is() -> None:
    sigma = np.full(N, 0.3)
    err = np.c_[RNG.normal(0.0, 0.3 * np.sqrt(2.0), N), np.zeros(N)]  # E|e|² = 2σ²
    one, two = sc.horizontal_coverage(err, sigma)
    assert abs(one - 0.683) < 0.01 and abs(two - 0.954) < 0.01


def test_isotropic_errors_are_covered_63_and_98_percent() -> None:
    sigma = np.full(N, 0.2)
    one, two = sc.horizontal_coverage(RNG.normal(0.0, 0.2, (N, 2)), sigma)
    assert abs(one - (1 - np.exp(-1))) < 0.01 and abs(two - (1 - np.exp(-4))) < 0.01


def test_a_sigma_twice_too_large_covers_too_much() -> None:
    err = RNG.normal(0.0, 0.1, (N, 2))
    one, _ = sc.horizontal_coverage(err, np.full(N, 0.2))
    assert one > 0.95


def test_coverage_leaves_out_ticks_without_a_finite_sigma_or_outside_the_mask() -> None:
    truth = np.zeros((6, 3))
    wind = np.array([[0.1, 0, 0.1], [0.1, 0, 0.1], [5.0, 0, 5.0], [5.0, 0, 5.0],
                     [5.0, 0, 5.0], [np.nan, 0, 0]])
    sigma = np.array([1.0, 1.0, np.nan, 0.0, 1.0, 1.0])
    mask = np.array([True, True, True, True, False, True])
    c = sc.coverage(wind, truth, sigma, sigma, mask)
    assert c["n_h"] == 2 and c["n_v"] == 2
    assert c["sigma_cover_1"] == 1.0 and c["sigma_cover_v_2"] == 1.0
    assert set(sc.COVERAGE_KEYS) <= set(c)


def test_no_errors_give_nan() -> None:
    assert all(np.isnan(x) for x in sc.horizontal_coverage(np.zeros((0, 2)), np.zeros(0)))
    assert all(np.isnan(x) for x in sc.vertical_coverage(np.zeros(0), np.zeros(0)))
