"""Thin-plate-spline regression of horizontal force → horizontal relative airspeed.

Fitting is ``scipy.interpolate.RBFInterpolator(kernel="thin_plate_spline", smoothing=λ)``:
minimise Σ (V_i − Z(m_i, n_i))² + λ J(Z) with a degree-1 polynomial tail (the paper's eq.
for Z). Inputs are the observer force in the heading frame C, (m, n) = (f̂_x^C, f̂_y^C) in N.
Outputs have D columns: D = 1 for the paper's scalar form (|A_r^C|, m/s) and D = 2 for the
vector form (A_r,x^C, A_r,y^C).

Evaluation deliberately does not call the interpolator: its ``__call__`` costs ~10 µs for one
point and reaches ~460 k points/s in batch on this machine, while the same sum evaluated in
cache-sized blocks from the fitted coefficients reaches ~1.3 M points/s (tools/bench_core.py).
The coefficients are read from the fitted object and the evaluation is pinned to
``RBFInterpolator.__call__`` to 1e-10 by tests; should a SciPy release rename those
attributes, evaluation falls back to ``__call__`` (slower, same numbers).

A model file stores those coefficients too, so a daemon loading a model builds its maps with
:meth:`TpsMap.from_coefficients` — no refit and no ``scipy.interpolate`` import (≈ 0.45 s of
a ≈ 0.8 s start-up; a restarted daemon estimates sooner). SciPy is imported where a fit or
the reference evaluation needs it.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_TINY = 1e-300  # floor of d²: φ(√_TINY) ≈ −3e-298, i.e. φ(0) = 0 without a branch
_PARALLEL_MIN = 50_000  # points from which evaluation is split over two threads
_BLOCK = 256  # rows per evaluation block: keeps the (block × N) kernel in L2 cache


class TpsMap:
    """A fitted TPS (m, n) → R^D. ``centers`` (N, 2) N, ``values`` (N, D), smoothing λ ≥ 0."""

    __slots__ = (
        "_aug_c",
        "_fast",
        "_interp",
        "_scale",
        "_shift",
        "_sq",
        "_tail_list",
        "_w",
        "_wt",
        "centers",
        "smoothing",
        "values",
    )

    def __init__(self, centers: np.ndarray, values: np.ndarray, smoothing: float):
        from scipy.interpolate import RBFInterpolator

        self._setup(centers, values, smoothing)
        self._interp = RBFInterpolator(
            self.centers, self.values, kernel="thin_plate_spline", smoothing=self.smoothing
        )
        try:
            coeffs = np.asarray(self._interp._coeffs, dtype=float)
            shift = np.asarray(self._interp._shift, dtype=float)
            scale = np.asarray(self._interp._scale, dtype=float)
            powers = np.asarray(self._interp.powers)
            ok = (
                float(self._interp.epsilon) == 1.0
                and powers.tolist() == [[0, 0], [1, 0], [0, 1]]
            )
        except AttributeError:
            ok = False
        if ok:
            self._use(coeffs, shift, scale)

    def _setup(self, centers: np.ndarray, values: np.ndarray, smoothing: float) -> None:
        self.centers = np.ascontiguousarray(centers, dtype=float)
        values = np.asarray(values, dtype=float)
        self.values = values.reshape(len(values), -1)
        self.smoothing = float(smoothing)
        self._interp = None
        self._fast = False

    def _use(self, coeffs: np.ndarray, shift: np.ndarray, scale: np.ndarray) -> bool:
        n = len(self.centers)
        if (coeffs.shape != (n + 3, self.values.shape[1]) or shift.shape != (2,)
                or scale.shape != (2,) or not np.isfinite(coeffs).all()):
            return False
        self._w = coeffs[:n].copy()                      # (N, D) kernel weights
        self._wt = coeffs[n:].copy()                   # (3, D) tail on scaled inputs
        self._shift, self._scale = shift.copy(), scale.copy()
        self._sq = (self.centers**2).sum(axis=1)
        self._aug_c = np.vstack([-2.0 * self.centers.T, np.ones(n), self._sq])  # (4, N)
        self._tail_list = self._wt.T.tolist()
        self._fast = True
        return True

    @classmethod
    def from_coefficients(cls, centers: np.ndarray, values: np.ndarray, smoothing: float,
                          coeffs: np.ndarray, shift: np.ndarray, scale: np.ndarray) -> TpsMap:
        """The map a fit of (centers, values, smoothing) gave, from its stored coefficients
        (:meth:`coefficients`): ``coeffs`` (N + 3, D), ``shift``, ``scale`` (2,). Raises
        ``ValueError`` when they do not fit the centers and values."""
        self = cls.__new__(cls)
        self._setup(centers, values, smoothing)
        if not self._use(np.asarray(coeffs, float), np.asarray(shift, float),
                         np.asarray(scale, float)):
            raise ValueError(f"TPS coefficients of shape {np.shape(coeffs)} do not fit "
                             f"{len(self.centers)} centres × {self.values.shape[1]} outputs")
        return self

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(coeffs (N + 3, D), shift (2,), scale (2,)) of the fitted sum, or None when this
        SciPy does not expose them (then a model file refits on load)."""
        if not self._fast:
            return None
        return np.vstack([self._w, self._wt]), self._shift, self._scale

    def _scipy(self):  # the fitted RBFInterpolator, built on first need
        if self._interp is None:
            from scipy.interpolate import RBFInterpolator

            self._interp = RBFInterpolator(self.centers, self.values,
                                           kernel="thin_plate_spline",
                                           smoothing=self.smoothing)
        return self._interp

    @property
    def dim(self) -> int:
        """Number of output columns D."""
        return self.values.shape[1]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Evaluate at ``points`` (M, 2) → (M, D)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if not self._fast:
            return self._scipy()(points)
        out = np.empty((len(points), self.dim))
        if len(points) < _PARALLEL_MIN:
            self._eval_into(points, out)
            return out
        # Blocks are independent, and NumPy releases the GIL in the products and the log,
        # so two halves on two threads give the same numbers in about half the time.
        half = (len(points) // 2 // _BLOCK + 1) * _BLOCK
        with ThreadPoolExecutor(2) as pool:
            jobs = [pool.submit(self._eval_into, points[a:b], out[a:b])
                    for a, b in ((0, half), (half, len(points)))]
            for j in jobs:
                j.result()
        return out

    def _eval_into(self, points: np.ndarray, out: np.ndarray) -> None:
        # d² = |p|² + |c|² − 2 p·c as one product: [p, |p|², 1] @ [−2cᵀ; 1; |c|²].
        aug_c = self._aug_c
        aug_p = np.empty((max(min(_BLOCK, len(points)), 1), 4))
        aug_p[:, 3] = 1.0
        for s in range(0, len(points), _BLOCK):
            p = points[s : s + _BLOCK]
            a = aug_p[: len(p)]
            a[:, :2] = p
            a[:, 2] = (p * p).sum(axis=1)
            d2 = a @ aug_c
            np.maximum(d2, _TINY, out=d2)
            out[s : s + len(p)] = self._kernel_sum(d2) + self._tail(p)

    def eval1(self, m: float, n: float) -> tuple[float, ...]:
        """Evaluate at one point; same numbers as :meth:`__call__` on a (1, 2) array."""
        if not self._fast:
            return tuple(float(x) for x in self._scipy()(np.array([[m, n]]))[0])
        # d² by the batch path's expansion (one small product instead of five array operations).
        d2 = np.array((m, n, m * m + n * n, 1.0)) @ self._aug_c
        np.maximum(d2, _TINY, out=d2)
        k = self._kernel_sum(d2).tolist()
        sx = (m - self._shift[0]) / self._scale[0]
        sy = (n - self._shift[1]) / self._scale[1]
        t = self._tail_list
        return tuple(k[j] + t[j][0] + t[j][1] * sx + t[j][2] * sy for j in range(len(k)))

    def _kernel_sum(self, d2: np.ndarray) -> np.ndarray:
        # φ(r) = r² log r = ½ d² log d² with d² = r², floored at _TINY so that φ(0) → 0.
        k = np.log(d2)
        k *= d2
        return 0.5 * (k @ self._w)

    def _tail(self, p: np.ndarray) -> np.ndarray:
        s = (p - self._shift) / self._scale
        return self._wt[0] + s @ self._wt[1:]

    def reference(self, points: np.ndarray) -> np.ndarray:
        """SciPy's own evaluation, for tests: ``RBFInterpolator.__call__``."""
        return self._scipy()(np.asarray(points, dtype=float).reshape(-1, 2))


def kfold_indices(n: int, folds: int, seed: int = 0) -> list[np.ndarray]:
    """Deterministic shuffled K-fold split of ``range(n)`` into ``folds`` test index sets."""
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(order[i::folds]) for i in range(folds)]


MIN_CV_GROUPS = 3
"""Fewest distinct labels for which ``groups`` gives leave-one-group-out folds."""


def cv_folds(n: int, folds: int, seed: int = 0, groups: np.ndarray | None = None
             ) -> list[np.ndarray]:
    """Test index sets of a cross-validation over ``range(n)``: one per label of ``groups``
    (N,) — leave one group out — when given with at least :data:`MIN_CV_GROUPS` labels,
    else :func:`kfold_indices`."""
    if groups is not None:
        g = np.asarray(groups)
        if len(g) != n:
            raise ValueError(f"groups has {len(g)} labels for {n} points")
        labels = np.unique(g)
        if len(labels) >= MIN_CV_GROUPS:
            return [np.flatnonzero(g == lab) for lab in labels]
    return kfold_indices(n, folds, seed)


def tps_cv_error(
    centers: np.ndarray, values: np.ndarray, smoothing: float, folds: int = 5, seed: int = 0,
    groups: np.ndarray | None = None,
) -> float:
    """Cross-validated RMS error (over all output columns) of a TPS with λ (folds as
    :func:`cv_folds`)."""
    values = np.asarray(values, float).reshape(len(centers), -1)
    pred = tps_cv_predictions(centers, values, smoothing, folds, seed, groups)
    return math.sqrt(float(((pred - values) ** 2).sum()) / values.size)


DEFAULT_LAMBDAS = tuple(float(x) for x in np.logspace(-6, 4, 21))
"""The λ grid searched by cross-validation (units of the squared target)."""


def choose_smoothing(
    centers: np.ndarray,
    values: np.ndarray,
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS,
    folds: int = 5,
    seed: int = 0,
    groups: np.ndarray | None = None,
) -> tuple[float, dict[float, float]]:
    """λ with the lowest CV error (folds as :func:`cv_folds`), and the CV error of every λ
    tried."""
    scores = {lam: tps_cv_error(centers, values, lam, folds, seed, groups) for lam in lambdas}
    best = min(scores, key=lambda lam: (scores[lam], -lam))
    return best, scores


def tps_cv_predictions(
    centers: np.ndarray, values: np.ndarray, smoothing: float, folds: int = 5, seed: int = 0,
    groups: np.ndarray | None = None,
) -> np.ndarray:
    """Held-out predictions (N, D) for every training point (each from the fold leaving it
    out; folds as :func:`cv_folds`)."""
    from scipy.interpolate import RBFInterpolator

    values = np.asarray(values, float).reshape(len(centers), -1)
    out = np.empty_like(values)
    for test in cv_folds(len(centers), folds, seed, groups):
        train = np.setdiff1d(np.arange(len(centers)), test)
        interp = RBFInterpolator(
            centers[train], values[train], kernel="thin_plate_spline", smoothing=smoothing
        )
        out[test] = interp(centers[test])
    return out
