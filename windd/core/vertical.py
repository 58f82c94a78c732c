"""Vertical force → vertical relative airspeed: a polynomial in f̂_z, chosen by cross-validation.

The paper fits V_v = Σ_{k=1..K} c_k f̂_z^k. Two deliberate departures, both physical:

* an intercept c_0: the observer's z force carries a bias (the paper measured −1.87 N from
  thrust-curve error), which without c_0 would read as a steady vertical wind;
* optional terms in the horizontal force magnitude f_h = |f̂_h| (degree J, no constant):
  edgewise inflow raises rotor thrust (translational lift), so f̂_z moves with horizontal
  airspeed even when the vertical airflow is zero — tunnel data (A_r,z = 0 at every
  horizontal speed) teaches the model to cancel it. J = 0 recovers the paper's form.
  J up to 4 by cross-validation: a calibration flown outdoors in a steady wind spans a wider
  range of f_h (airspeeds 0–12 m/s for the default plan in 4 m/s wind) than a 0–8 m/s
  tunnel sweep, and a quadratic in f_h fitted over that range misses the shape near hover.
  Beyond the largest f_h of the calibration (``fh_max``) the f_h terms are held at their
  value there: translational lift saturates (V²/(V² + v_h²) → 1), a polynomial does not.

A polynomial never extrapolates: outside the calibrated f_z interval (``fz_lo``, ``fz_hi``)
the model holds its edge value (the estimator flags such a force as EXTRAPOLATED); a
degree-5 polynomial a few newtons beyond its data reads tens of m/s.

Target: A_r,z (m/s, NED: positive = air moving down past the vehicle, as when it climbs), or
with a body-axis model (:data:`~windd.core.modes.VerticalAxis`) the airflow along the
body's z axis, r_z · A_r, from the force along it; in a tunnel that target is the tilt's
share of the horizontal airflow, not zero, and the f_h terms carry it with translational
lift. The polynomial is the same either way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

from windd.core.tps import kfold_indices


def _design(fz: np.ndarray, fh: np.ndarray, degree: int, h_degree: int) -> np.ndarray:
    cols = [P.polyvander(fz, degree)]
    if h_degree > 0:
        cols.append(P.polyvander(fh, h_degree)[:, 1:])
    return np.hstack(cols)


@dataclass(frozen=True)
class VerticalModel:
    """V_v = Σ_{k=0..K} a_k f_z^k + Σ_{j=1..J} b_j min(f_h, f_h,max)^j (m/s; forces in N)."""

    fz_coeffs: tuple[float, ...]
    fh_coeffs: tuple[float, ...] = ()
    fh_max: float = math.inf
    """Largest f_h (N) of the calibration; the f_h terms are constant beyond it."""
    fz_lo: float = -math.inf
    fz_hi: float = math.inf
    """Calibrated f_z interval (N); f_z is held at its edges beyond it."""

    @property
    def degree(self) -> int:
        """K, the degree in f_z."""
        return len(self.fz_coeffs) - 1

    def eval1(self, fz: float, fh: float) -> float:
        """One value (m/s)."""
        fz = min(max(fz, self.fz_lo), self.fz_hi)
        acc = 0.0
        for c in reversed(self.fz_coeffs):
            acc = acc * fz + c
        h = 0.0
        fh = min(fh, self.fh_max)
        for c in reversed(self.fh_coeffs):
            h = (h + c) * fh
        return acc + h

    def __call__(self, fz: np.ndarray, fh: np.ndarray) -> np.ndarray:
        """Values (N,) for forces (N,), (N,)."""
        out = P.polyval(np.clip(np.asarray(fz, float), self.fz_lo, self.fz_hi),
                        self.fz_coeffs)
        if self.fh_coeffs:
            fh = np.minimum(np.asarray(fh, float), self.fh_max)
            out = out + P.polyval(fh, (0.0, *self.fh_coeffs))
        return out


def fit_vertical(fz: np.ndarray, fh: np.ndarray, target: np.ndarray, degree: int,
                 h_degree: int = 0, weights: np.ndarray | None = None, clamp: bool = True
                 ) -> VerticalModel:
    """(Weighted) least-squares fit of the given degrees (f_h,max = the largest f_h given;
    with ``clamp`` f_z is held within the data's interval, else it is free — as the
    cross-validation scores the polynomial's shape)."""
    fh = np.asarray(fh, float)
    a = _design(np.asarray(fz, float), fh, degree, h_degree)
    y = np.asarray(target, float)
    if weights is not None:
        sw = np.sqrt(np.asarray(weights, float))
        a, y = a * sw[:, None], y * sw
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    fz = np.asarray(fz, float)
    return VerticalModel(tuple(float(c) for c in coef[: degree + 1]),
                         tuple(float(c) for c in coef[degree + 1 :]),
                         float(fh.max()) if h_degree > 0 and len(fh) else math.inf,
                         float(fz.min()) if clamp and len(fz) else -math.inf,
                         float(fz.max()) if clamp and len(fz) else math.inf)


def vertical_cv_residuals(fz: np.ndarray, fh: np.ndarray, target: np.ndarray, degree: int,
                          h_degree: int, tests: list[np.ndarray],
                          weights: np.ndarray | None = None) -> np.ndarray:
    """Held-out residuals (prediction − target, m/s) of every point, each from the fold of
    ``tests`` that leaves it out (NaN where a fold had too few points to fit)."""
    fz, fh, target = (np.asarray(x, float) for x in (fz, fh, target))
    out = np.full_like(target, np.nan)
    idx = np.arange(len(fz))
    for test in tests:
        train = np.setdiff1d(idx, test)
        if len(train) <= degree + 1 + h_degree:
            continue
        w = None if weights is None else np.asarray(weights, float)[train]
        model = fit_vertical(fz[train], fh[train], target[train], degree, h_degree, w,
                             clamp=False)
        out[test] = model(fz[test], fh[test]) - target[test]
    return out


def _rms(r: np.ndarray, weights: np.ndarray | None) -> float:
    ok = np.isfinite(r)
    if not ok.any():
        return math.inf
    w = np.ones(len(r)) if weights is None else np.asarray(weights, float)
    return math.sqrt(float((w[ok] * r[ok] ** 2).sum() / w[ok].sum()))


def vertical_cv_error(fz: np.ndarray, fh: np.ndarray, target: np.ndarray, degree: int,
                      h_degree: int, folds: int = 5, seed: int = 0,
                      tests: list[np.ndarray] | None = None,
                      weights: np.ndarray | None = None) -> float:
    """Cross-validated (weighted) RMS error (m/s) of a vertical model of the given degrees;
    folds ``tests``, else ``folds``-fold."""
    tests = tests if tests is not None else kfold_indices(len(fz), folds, seed)
    return _rms(vertical_cv_residuals(fz, fh, target, degree, h_degree, tests, weights),
                weights)


def choose_vertical(fz: np.ndarray, fh: np.ndarray, target: np.ndarray,
                    degrees: tuple[int, ...] = (1, 2, 3, 4, 5),
                    h_degrees: tuple[int, ...] = (0, 1, 2, 3, 4), folds: int = 5,
                    seed: int = 0, tests: list[np.ndarray] | None = None,
                    weights: np.ndarray | None = None
                    ) -> tuple[tuple[int, int], dict[tuple[int, int], float]]:
    """(K, J) with the lowest CV error (ties → the simpler model), and every score."""
    fz, fh, target = (np.asarray(x, float) for x in (fz, fh, target))
    tests = tests if tests is not None else kfold_indices(len(fz), folds, seed)
    need = min(len(fz) - len(t) for t in tests)
    scores = {
        (k, j): vertical_cv_error(fz, fh, target, k, j, tests=tests, weights=weights)
        for k in degrees for j in h_degrees if k + 1 + j < need
    }
    best = min(scores, key=lambda kj: (round(scores[kj], 12), kj[0] + kj[1]))
    return best, scores
