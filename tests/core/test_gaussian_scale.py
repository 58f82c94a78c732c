"""The σ tables' Gaussian scale: a Gaussian's RMS is left alone, heavy tails shrink it so
that ±1σ and ±2σ cover the held-out errors as a Gaussian's σ would."""

import numpy as np
import pytest

from windd.core.uncertainty import SigmaTable, coverage_ratios, gaussian_scale, scaled


def _shares(r: np.ndarray, k: float) -> tuple[float, float]:
    return float((r <= k).mean()), float((r <= 2 * k).mean())


def test_a_gaussian_keeps_its_rms() -> None:
    e = np.random.default_rng(0).normal(size=200_000)
    assert gaussian_scale(np.abs(e)) == pytest.approx(1.0, abs=0.01)


def test_heavy_tails_are_covered_like_a_gaussian_after_scaling() -> None:
    t = np.random.default_rng(1).standard_t(3, size=200_000)
    r = np.abs(t) / np.sqrt(np.mean(t * t))
    one, _ = _shares(r, 1.0)
    assert one > 0.76                       # the RMS over-covers at ±1σ
    k = gaussian_scale(r)
    assert k < 0.95
    one_k, two_k = _shares(r, k)
    assert abs(one_k - 0.6827) < abs(one - 0.6827)
    assert 0.60 <= one_k <= 0.76 and 0.90 <= two_k <= 0.98


def test_no_errors_no_scaling_and_a_table_scales_every_bin() -> None:
    assert gaussian_scale(np.array([np.nan])) == 1.0
    t = scaled(SigmaTable((0.0, 5.0), (0.2, 0.4)), 0.5)
    assert t.sigmas == (0.1, 0.2) and t.speeds == (0.0, 5.0)


def test_a_term_kappa_does_not_scale_is_left_as_it_is() -> None:
    """σ² = κ²t² + l (the lag term l): κ is found for the table's part alone."""
    rng = np.random.default_rng(2)
    lag = rng.uniform(0.0, 0.4, 200_000) ** 2
    e = rng.normal(size=200_000) * np.sqrt(0.2**2 + lag)
    k = gaussian_scale(*coverage_ratios(e, np.full(len(e), 0.1), lag))
    assert k == pytest.approx(2.0, abs=0.03)
    sd = np.sqrt((k * 0.1) ** 2 + lag)
    assert float((np.abs(e) <= sd).mean()) == pytest.approx(0.6827, abs=0.01)
    assert float((np.abs(e) <= 2 * sd).mean()) == pytest.approx(0.9545, abs=0.01)
