"""The σ tables' Gaussian scale: a Gaussian's RMS is left alone, heavy tails shrink it so
that ±1σ and ±2σ cover the held-out errors as a Gaussian's σ would."""

import numpy as np
import pytest

from windd.core.uncertainty import SigmaTable, gaussian_scale, scaled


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
