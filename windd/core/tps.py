"""Thin-plate-spline regression of the force → the relative airspeed, in d input dimensions.

The model is the one of ``scipy.interpolate.RBFInterpolator(kernel="thin_plate_spline",
smoothing=λ)``: Z(x) = Σ_i c_i φ(|x − x_i|) + a₀ + Σ_k a_k (x_k − shift_k) / scale_k with
φ(r) = r² log r, minimising Σ w_i (V_i − Z(x_i))² + λ J(Z) — per-point smoothing λ / w_i.
Inputs are the observer force in the map frame (N; d = 2: the paper's (m, n)) and, where a
calibration resolves it, a scaled load factor (d = 3, :mod:`windd.core.wind_model`). Outputs
have D columns (the scalar form: |A_r|; the vector form: both horizontal components, m/s).

The linear system is built and solved here with ``numpy.linalg.solve`` (LAPACK gesv, the
routine RBFInterpolator calls) instead of by RBFInterpolator itself, deliberately:

* a model file stores exactly what was solved — centres, values, per-point smoothing,
  shift, scale and coefficients — with a meaning this module defines, not one read from
  SciPy's private attributes; tests pin the numbers to RBFInterpolator's to 1e-9;
* cross-validation over a λ grid builds each fold's kernel matrix once and solves it for
  every λ (RBFInterpolator would rebuild it per λ), and no ``scipy.interpolate`` import is
  needed to fit or load a model (≈ 0.45 s of the daemon's start-up);
* evaluation from the coefficients, in cache-sized blocks, reaches ~1.3 M points/s against
  RBFInterpolator's ~460 k (tools/bench_core.py), and one point costs ~3 µs.

More points than ``max_centres`` (time-resolved calibrations: thousands of ticks) are first
reduced to the means of the occupied cells of a grid over the scaled inputs
(:func:`reduce_points`), each weighted by the points it stands for, which keeps a fit of a
2-hour sweep plus a dozen flights to a few hundred centres.
"""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np

_TINY = 1e-300  # floor of d²: φ(√_TINY) ≈ −3e-298, i.e. φ(0) = 0 without a branch
_PARALLEL_MIN = 50_000  # points from which evaluation is split over two threads
_BLOCK = 256  # rows per evaluation block: keeps the (block × N) kernel in L2 cache
MAX_CENTRES = 600
"""Default cap on the number of TPS centres (:func:`reduce_points` above it)."""


def _kernel(d2: np.ndarray) -> np.ndarray:
    """φ(r) = r² log r = ½ d² log d² for squared distances ``d2`` (floored: φ(0) = 0)."""
    d2 = np.maximum(d2, _TINY)
    k = np.log(d2)
    k *= d2
    k *= 0.5
    return k


def _shift_scale(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """RBFInterpolator's polynomial scaling: centre of the data's box and half its width
    (1 where a dimension has no extent)."""
    lo, hi = x.min(axis=0), x.max(axis=0)
    shift = (lo + hi) / 2
    scale = (hi - lo) / 2
    scale[scale == 0.0] = 1.0
    return shift, scale


def _sq_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared distances (M, N) between rows of ``a`` (M, d) and ``b`` (N, d)."""
    d2 = (a * a).sum(axis=1)[:, None] + (b * b).sum(axis=1)[None, :] - 2.0 * a @ b.T
    return np.maximum(d2, 0.0)


def _system(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Kernel matrix (N, N), polynomial matrix (N, d + 1), shift and scale of centres x."""
    shift, scale = _shift_scale(x)
    k = _kernel(_sq_dist(x, x))
    p = np.hstack([np.ones((len(x), 1)), (x - shift) / scale])
    return k, p, shift, scale


def _solve(k: np.ndarray, p: np.ndarray, values: np.ndarray, smoothing: np.ndarray
           ) -> np.ndarray:
    """Coefficients (N + d + 1, D) of [[K + diag(λ_i), P], [Pᵀ, 0]] c = [V; 0]."""
    n, m = p.shape
    a = np.zeros((n + m, n + m))
    a[:n, :n] = k
    a[np.arange(n), np.arange(n)] += smoothing
    a[:n, n:] = p
    a[n:, :n] = p.T
    rhs = np.zeros((n + m, values.shape[1]))
    rhs[:n] = values
    try:
        return np.linalg.solve(a, rhs)
    except np.linalg.LinAlgError:
        raise ValueError("the TPS system is singular: the centres do not span the input "
                         "dimensions (add data or raise λ)") from None


def reduce_points(x: np.ndarray, values: np.ndarray, max_centres: int,
                  weights: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At most ``max_centres`` weighted means of (x (N, d), values (N, D)): the occupied
    cells of the coarsest-enough regular grid over x scaled to its box. Returns centres
    (M, d), mean values (M, D) and summed weights (M,); the input itself when N ≤ the cap.
    Deterministic (cells in lexicographic order)."""
    x = np.asarray(x, float)
    values = np.asarray(values, float).reshape(len(x), -1)
    w = np.ones(len(x)) if weights is None else np.asarray(weights, float)
    if len(x) <= max_centres:
        return x, values, w
    lo = x.min(axis=0)
    span = np.maximum(x.max(axis=0) - lo, 1e-12)
    u = (x - lo) / span

    def cells(n_per_dim: int) -> tuple[np.ndarray, np.ndarray]:
        idx = np.minimum((u * n_per_dim).astype(np.int64), n_per_dim - 1)
        return np.unique(idx, axis=0, return_inverse=True)

    lo_n, hi_n = 1, max(2, int(max_centres ** (1 / x.shape[1])) * 8)
    while hi_n - lo_n > 1:  # the finest grid whose occupied cells stay within the cap
        mid = (lo_n + hi_n) // 2
        if len(cells(mid)[0]) <= max_centres:
            lo_n = mid
        else:
            hi_n = mid
    _, inv = cells(lo_n)
    inv = inv.ravel()
    m = int(inv.max()) + 1
    sw = np.bincount(inv, weights=w, minlength=m)
    cx = np.stack([np.bincount(inv, weights=w * x[:, j], minlength=m) for j in
                   range(x.shape[1])], axis=1) / sw[:, None]
    cv = np.stack([np.bincount(inv, weights=w * values[:, j], minlength=m) for j in
                   range(values.shape[1])], axis=1) / sw[:, None]
    return cx, cv, sw


class TpsMap:
    """A fitted TPS R^d → R^D: ``centers`` (N, d), ``values`` (N, D), smoothing λ ≥ 0 and
    per-centre ``weights`` (N,) (effective smoothing λ / w_i)."""

    __slots__ = ("_aug_c", "_tail_list", "_w", "_wt", "centers", "scale", "shift",
                 "smoothing", "values", "weights")

    def __init__(self, centers: np.ndarray, values: np.ndarray, smoothing: float,
                 weights: np.ndarray | None = None, max_centres: int | None = None):
        x = np.asarray(centers, float)
        x = x.reshape(len(x), -1)
        v = np.asarray(values, float).reshape(len(x), -1)
        if max_centres is not None:
            x, v, weights = reduce_points(x, v, max_centres, weights)
        self._setup(x, v, smoothing, weights)
        k, p, shift, scale = _system(self.centers)
        self._use(_solve(k, p, self.values, self.smoothing / self.weights), shift, scale)

    def _setup(self, centers: np.ndarray, values: np.ndarray, smoothing: float,
               weights: np.ndarray | None) -> None:
        self.centers = np.ascontiguousarray(centers, dtype=float)
        self.values = np.asarray(values, float).reshape(len(self.centers), -1)
        self.smoothing = float(smoothing)
        w = np.ones(len(self.centers)) if weights is None else np.asarray(weights, float)
        if w.shape != (len(self.centers),) or not (np.isfinite(w).all() and (w > 0).all()):
            raise ValueError(f"TPS weights must be {len(self.centers)} positive numbers")
        self.weights = w

    def _use(self, coeffs: np.ndarray, shift: np.ndarray, scale: np.ndarray) -> None:
        n = len(self.centers)
        self._w = coeffs[:n].copy()                       # (N, D) kernel weights
        self._wt = coeffs[n:].copy()                      # (d + 1, D) tail on scaled inputs
        self.shift, self.scale = shift.copy(), scale.copy()
        sq = (self.centers**2).sum(axis=1)
        self._aug_c = np.vstack([-2.0 * self.centers.T, np.ones(n), sq])  # (d + 2, N)
        self._tail_list = self._wt.T.tolist()

    @classmethod
    def from_coefficients(cls, centers: np.ndarray, values: np.ndarray, smoothing: float,
                          coeffs: np.ndarray, shift: np.ndarray, scale: np.ndarray,
                          weights: np.ndarray | None = None) -> TpsMap:
        """The map with stored coefficients (:meth:`coefficients`): ``coeffs`` (N + d + 1,
        D), ``shift``, ``scale`` (d,). Raises ``ValueError`` when the shapes do not fit."""
        self = cls.__new__(cls)
        x = np.asarray(centers, float)
        self._setup(x.reshape(len(x), -1), values, smoothing, weights)
        n, d = self.centers.shape
        coeffs, shift, scale = (np.asarray(a, float) for a in (coeffs, shift, scale))
        if (coeffs.shape != (n + d + 1, self.values.shape[1]) or shift.shape != (d,)
                or scale.shape != (d,) or not np.isfinite(coeffs).all()):
            raise ValueError(f"TPS coefficients of shape {coeffs.shape} do not fit {n} "
                             f"centres × {d} inputs × {self.values.shape[1]} outputs")
        self._use(coeffs, shift, scale)
        return self

    def coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(coeffs (N + d + 1, D), shift (d,), scale (d,)) of the solved system."""
        return np.vstack([self._w, self._wt]), self.shift, self.scale

    @property
    def dim(self) -> int:
        """Number of output columns D."""
        return self.values.shape[1]

    @property
    def ndim_in(self) -> int:
        """Number of input dimensions d."""
        return self.centers.shape[1]

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Evaluate at ``points`` (M, d) → (M, D)."""
        points = np.asarray(points, dtype=float).reshape(-1, self.ndim_in)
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
        d = self.ndim_in
        aug_c = self._aug_c
        aug_p = np.empty((max(min(_BLOCK, len(points)), 1), d + 2))
        aug_p[:, d + 1] = 1.0
        for s in range(0, len(points), _BLOCK):
            p = points[s : s + _BLOCK]
            a = aug_p[: len(p)]
            a[:, :d] = p
            a[:, d] = (p * p).sum(axis=1)
            out[s : s + len(p)] = _kernel(a @ aug_c) @ self._w + self._tail(p)

    def eval1(self, *x: float) -> tuple[float, ...]:
        """Evaluate at one point (d floats); same numbers as :meth:`__call__`."""
        # d² by the batch path's expansion (one small product instead of five operations).
        d2 = np.array((*x, sum(v * v for v in x), 1.0)) @ self._aug_c
        np.maximum(d2, _TINY, out=d2)
        k = np.log(d2)
        k *= d2
        ks = (0.5 * (k @ self._w)).tolist()
        s = [(v - self.shift[i]) / self.scale[i] for i, v in enumerate(x)]
        out = []
        for j, t in enumerate(self._tail_list):
            acc = ks[j] + t[0]
            for i, si in enumerate(s):
                acc += t[i + 1] * si
            out.append(acc)
        return tuple(out)

    def _tail(self, p: np.ndarray) -> np.ndarray:
        s = (p - self.shift) / self.scale
        return self._wt[0] + s @ self._wt[1:]

    def reference(self, points: np.ndarray) -> np.ndarray:
        """SciPy's own fit and evaluation of the same data, for tests
        (``RBFInterpolator.__call__``)."""
        from scipy.interpolate import RBFInterpolator

        interp = RBFInterpolator(self.centers, self.values, kernel="thin_plate_spline",
                                 smoothing=self.smoothing / self.weights)
        return interp(np.asarray(points, dtype=float).reshape(-1, self.ndim_in))


# -- cross-validation ----------------------------------------------------------------------
def kfold_indices(n: int, folds: int, seed: int = 0) -> list[np.ndarray]:
    """Deterministic shuffled K-fold split of ``range(n)`` into ``folds`` test index sets."""
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(order[i::folds]) for i in range(folds)]


MIN_CV_GROUPS = 3
"""Fewest distinct labels for which ``groups`` gives grouped folds."""


def cv_folds(n: int, folds: int, seed: int = 0, groups: np.ndarray | None = None,
             grouped_kfold: bool = False) -> list[np.ndarray]:
    """Test index sets of a cross-validation over ``range(n)``.

    With ``groups`` (N,) of at least :data:`MIN_CV_GROUPS` labels: leave one label out at a
    time, or — ``grouped_kfold`` with more labels than ``folds`` — the labels shuffled
    (``seed``) into ``folds`` folds, whole labels only (contiguous blocks of a flight stay
    together, so a held-out point has no near-copy of itself in training). Else
    :func:`kfold_indices`."""
    if groups is not None:
        g = np.asarray(groups)
        if len(g) != n:
            raise ValueError(f"groups has {len(g)} labels for {n} points")
        labels, inv = np.unique(g, return_inverse=True)
        if len(labels) >= MIN_CV_GROUPS:
            if not grouped_kfold or len(labels) <= folds:
                return [np.flatnonzero(inv == k) for k in range(len(labels))]
            order = np.random.default_rng(seed).permutation(len(labels))
            fold_of = np.empty(len(labels), int)
            fold_of[order] = np.arange(len(labels)) % folds
            return [np.flatnonzero(fold_of[inv] == k) for k in range(folds)]
    return kfold_indices(n, folds, seed)


def cv_predictions(x: np.ndarray, values: np.ndarray, lambdas: tuple[float, ...],
                   tests: list[np.ndarray], weights: np.ndarray | None = None,
                   max_centres: int | None = MAX_CENTRES) -> dict[float, np.ndarray]:
    """Held-out predictions (N, D) of every training point for every λ: for each test set
    of ``tests`` the TPS is fitted on the other points (reduced to ``max_centres``) and
    evaluated at the held-out ones. Each fold's kernel matrix is built once for all λ."""
    x = np.asarray(x, float).reshape(len(x), -1)
    values = np.asarray(values, float).reshape(len(x), -1)
    w = np.ones(len(x)) if weights is None else np.asarray(weights, float)
    out = {lam: np.full_like(values, np.nan) for lam in lambdas}
    idx = np.arange(len(x))
    for test in tests:
        train = np.setdiff1d(idx, test)
        if len(train) <= x.shape[1] + 1:
            continue
        cx, cv, cw = (x[train], values[train], w[train]) if max_centres is None else \
            reduce_points(x[train], values[train], max_centres, w[train])
        k, p, shift, scale = _system(cx)
        kt = _kernel(_sq_dist(x[test], cx))
        pt = np.hstack([np.ones((len(test), 1)), (x[test] - shift) / scale])
        for lam in lambdas:
            c = _solve(k, p, cv, lam / cw)
            out[lam][test] = kt @ c[: len(cx)] + pt @ c[len(cx):]
    return out


def _rms(pred: np.ndarray, values: np.ndarray, weights: np.ndarray | None) -> float:
    sq = ((pred - values) ** 2).sum(axis=1)
    ok = np.isfinite(sq)
    if not ok.any():
        return math.inf
    w = np.ones(len(sq)) if weights is None else np.asarray(weights, float)
    return math.sqrt(float((w[ok] * sq[ok]).sum() / (w[ok].sum() * values.shape[1])))


def tps_cv_error(centers: np.ndarray, values: np.ndarray, smoothing: float, folds: int = 5,
                 seed: int = 0, groups: np.ndarray | None = None) -> float:
    """Cross-validated RMS error (over all output columns) of a TPS with λ (folds as
    :func:`cv_folds`)."""
    values = np.asarray(values, float).reshape(len(centers), -1)
    pred = tps_cv_predictions(centers, values, smoothing, folds, seed, groups)
    return _rms(pred, values, None)


DEFAULT_LAMBDAS = tuple(float(x) for x in np.logspace(-6, 4, 21))
"""The λ grid searched by cross-validation (units of the squared target)."""


def choose_smoothing(
    centers: np.ndarray,
    values: np.ndarray,
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS,
    folds: int = 5,
    seed: int = 0,
    groups: np.ndarray | None = None,
    tests: list[np.ndarray] | None = None,
    weights: np.ndarray | None = None,
    max_centres: int | None = MAX_CENTRES,
) -> tuple[float, dict[float, float]]:
    """λ with the lowest (weighted) CV error, and the CV error of every λ tried. Folds:
    ``tests`` when given, else :func:`cv_folds` of ``folds``, ``seed`` and ``groups``."""
    values = np.asarray(values, float).reshape(len(centers), -1)
    tests = tests if tests is not None else cv_folds(len(centers), folds, seed, groups)
    preds = cv_predictions(centers, values, lambdas, tests, weights, max_centres)
    scores = {lam: _rms(preds[lam], values, weights) for lam in lambdas}
    best = min(scores, key=lambda lam: (scores[lam], -lam))
    return best, scores


def tps_cv_predictions(
    centers: np.ndarray, values: np.ndarray, smoothing: float, folds: int = 5, seed: int = 0,
    groups: np.ndarray | None = None, tests: list[np.ndarray] | None = None,
    weights: np.ndarray | None = None, max_centres: int | None = MAX_CENTRES,
) -> np.ndarray:
    """Held-out predictions (N, D) for every training point (each from the fold leaving it
    out; folds as :func:`choose_smoothing`)."""
    values = np.asarray(values, float).reshape(len(centers), -1)
    tests = tests if tests is not None else cv_folds(len(centers), folds, seed, groups)
    return cv_predictions(centers, values, (smoothing,), tests, weights, max_centres)[smoothing]
