"""Direction of the relative airflow from the force direction: offset and angular correction.

Used by the ``hybrid`` horizontal form (:mod:`windd.core.wind_model`): the speed comes from
the vector TPS, the direction from the observer force in the heading frame C after two
corrections, each an airframe property that a calibration can learn and that carries over
to later flights:

* the zero-airspeed force ``offset`` f₀ (N, in C): accelerometer offset, airframe
  asymmetry — a force fixed in the body that is there with no airflow at all, so the
  direction of the *aerodynamic* force is that of f − f₀;
* the angular correction δ(β, V) (rad) between that direction β and the direction of A_r:
  an anisotropic airframe's drag is not parallel to the flow (arms, fuselage, payload give a
  side force), by an angle that depends on the flow's direction in the body and, through the
  mix of linear rotor drag and quadratic body drag, on the airspeed V.

δ is a truncated Fourier series in β scaled by the share of the anisotropic drag:

    δ(β, V) = g(V) Σ_{k=2..K} (a_k cos kβ + b_k sin kβ),    g(V) = V / (V + V_c)

Rotor drag (induced drag, H-force) is linear in airspeed and, for a symmetric rotor layout,
isotropic; the body drag of arms, fuselage and payload is quadratic and carries the
anisotropy. With |f| = a V + b V² the two are equal at V_c = a / b, so g grows from 0 at rest
(where the direction of the force is that of the isotropic rotor drag, and a calibration's
low-speed points mostly show the flight's own force-offset drift) to 1 at high airspeed,
and extrapolates beyond the calibrated speeds with the physics' own asymptote. One profile
for all speeds also averages the flight-specific drifts of single speed levels out.

There is deliberately **no k = 0 and no k = 1 term**, because both are what a calibration
flight's own errors look like, and those are not airframe properties — the next flight has
others:

* k = 0, a rotation of the whole map by the same angle at every β, is the flight's heading
  (compass) error: it rotates the truth A_r in C;
* k = 1 is a force-offset error: an offset Δf fixed in the body (the accelerometer's drift
  during the flight, its turn-on offset) turns the force direction by |Δf| sin(β − φ)/|f|,
  a first harmonic in β. Fitted, it would carry the calibration's drift into every flight
  (with the simulator's three calibration seeds its fitted amplitude was 0.6–2.1° with
  random phase, while the 4-fold term agreed to ±0.2°).

A full heading sweep (tunnel yaw steps, pattern legs) keeps both out of the k ≥ 2 terms.
Drag anisotropy itself has no first harmonic to first order: 4-fold symmetry (arms) gives
k = 4, fore/aft asymmetry times it k = 3 and 5, a 2-fold frame (H-frame, long fuselage)
k = 2. The order K is cross-validated.

Fit: weighted least squares of the angle residual r = ∠A_r − β with weights V² (that is
the linearised squared vector error |A_r − V e^{i(β+δ)}|², so calm points whose direction
means nothing get no weight), ridge-regularised, order and ridge chosen by CV among the
orders the calibration's flow directions resolve (:func:`max_resolved_order`: a 10° yaw
sweep resolves K ≈ 17, a 45° one K ≤ 3, so the 4-fold term needs steps below 40°). f₀:
the intercept of a least-squares drag law f = f₀ + c V² + K₁ A_r + K₂ |A_r| A_r (c a
2-vector: the mean force of a fore/aft-asymmetric body; K₁, K₂ 2×2: linear rotor drag and
quadratic body drag), which needs no calm points in the calibration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

FIRST_HARMONIC = 2
"""Lowest harmonic of δ (module doc: k = 0 is a heading error, k = 1 a force-offset error)."""
HARMONIC_ORDERS = (0, 2, 3, 4, 5, 6, 8)
"""Candidate orders K (harmonics 2..K; 0 = no correction) tried by cross-validation."""
RIDGES = (1e-4, 1e-3, 1e-2, 1e-1)
"""Candidate ridge penalties (relative to the mean weight) tried by cross-validation."""


@dataclass(frozen=True)
class DirectionModel:
    """Zero-airspeed force ``offset`` f₀ (N, in C), crossover airspeed ``v_c`` (m/s; 0:
    g ≡ 1), order K and ``coeffs`` (2(K − 1),): a_2, b_2, a_3, b_3, … (rad); K = 0: none."""

    offset: tuple[float, float]
    v_c: float
    order: int
    coeffs: tuple[float, ...]

    def correction1(self, beta: float, speed: float) -> float:
        """δ (rad) at force direction ``beta`` (rad, in C) and airspeed ``speed`` (m/s)."""
        if self.order == 0:
            return 0.0
        s = 0.0
        c = self.coeffs
        for i, k in enumerate(range(FIRST_HARMONIC, self.order + 1)):
            s += c[2 * i] * math.cos(k * beta) + c[2 * i + 1] * math.sin(k * beta)
        return _share1(speed, self.v_c) * s

    def correction(self, beta: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """δ (M,) rad at force directions (M,) rad and airspeeds (M,) m/s."""
        beta = np.asarray(beta, float)
        if self.order == 0:
            return np.zeros_like(beta)
        return _design(beta, np.asarray(speed, float), self.v_c, self.order) @ np.asarray(
            self.coeffs, float)

    def direction1(self, fx: float, fy: float, speed: float) -> float:
        """Direction (rad, in C) of A_r for force (fx, fy) N in C at airspeed ``speed``."""
        beta = math.atan2(fy - self.offset[1], fx - self.offset[0])
        return beta + self.correction1(beta, speed)

    def direction(self, f_xy: np.ndarray, speed: np.ndarray) -> np.ndarray:
        """Directions (M,) rad in C of A_r for forces (M, 2) N in C at airspeeds (M,)."""
        f_xy = np.asarray(f_xy, float)
        beta = np.arctan2(f_xy[:, 1] - self.offset[1], f_xy[:, 0] - self.offset[0])
        return beta + self.correction(beta, speed)

    def to_meta(self) -> dict:
        """JSON-able form (read back by :meth:`from_meta`)."""
        return {"offset_n": list(self.offset), "v_c_m_s": self.v_c, "order": self.order,
                "coeffs_rad": list(self.coeffs)}

    @classmethod
    def from_meta(cls, d: dict) -> DirectionModel:
        """Inverse of :meth:`to_meta`; ``ValueError`` when the shapes or values disagree."""
        order = int(d["order"])
        coeffs = tuple(float(x) for x in d["coeffs_rad"])
        off = tuple(float(x) for x in d["offset_n"])
        v_c = float(d["v_c_m_s"])
        if (order < 0 or len(off) != 2 or len(coeffs) != _n_coeffs(order)
                or not (v_c >= 0 and math.isfinite(v_c))
                or not all(math.isfinite(x) for x in (*off, *coeffs))):
            raise ValueError("direction model: inconsistent order, offset, v_c or coefficients")
        return cls((off[0], off[1]), v_c, order, coeffs)


def _n_coeffs(order: int) -> int:
    return 2 * max(order - FIRST_HARMONIC + 1, 0)


def _share1(speed: float, v_c: float) -> float:
    """g(V) = V / (V + V_c) for V ≥ 0 (1 when V_c = 0)."""
    speed = max(speed, 0.0)
    return 1.0 if v_c <= 0.0 else speed / (speed + v_c)


def _design(beta: np.ndarray, speed: np.ndarray, v_c: float, order: int) -> np.ndarray:
    """Design matrix (M, 2(K − 1)) of δ: columns g(V) cos kβ, g(V) sin kβ, k = 2..K."""
    sp = np.maximum(speed, 0.0)
    g = np.ones_like(sp) if v_c <= 0.0 else sp / (sp + v_c)
    cols = []
    for k in range(FIRST_HARMONIC, order + 1):
        cols += [g * np.cos(k * beta), g * np.sin(k * beta)]
    return np.stack(cols, axis=1) if cols else np.zeros((len(beta), 0))


def zero_airspeed_offset(f_xy: np.ndarray, ar_xy: np.ndarray) -> tuple[float, float]:
    """f₀ (N, in C): intercept of f = f₀ + c V² + K₁ A + K₂ |A| A fitted by least squares
    to horizontal forces (N, 2) N and relative airspeeds (N, 2) m/s (module doc)."""
    a = np.asarray(ar_xy, float)
    v = np.hypot(a[:, 0], a[:, 1])[:, None]
    x = np.c_[np.ones(len(a)), v * v, a, v * a]
    sol, *_ = np.linalg.lstsq(x, np.asarray(f_xy, float), rcond=None)
    return float(sol[0, 0]), float(sol[0, 1])


def crossover_speed(f_xy: np.ndarray, ar_xy: np.ndarray, offset: tuple[float, float]
                    ) -> float:
    """V_c (m/s) where linear and quadratic drag are equal: |f − f₀| = a V + b V², a, b ≥ 0
    (non-negative least squares). Returns 0 (share g ≡ 1) when the data show no quadratic
    term, and 0 too when they show no linear one (V_c = a/b = 0)."""
    g = np.asarray(f_xy, float) - np.asarray(offset)
    a, b = drag_terms(np.hypot(g[:, 0], g[:, 1]), np.hypot(ar_xy[:, 0], ar_xy[:, 1]))
    return float(a / b) if b > 1e-9 else 0.0


def drag_terms(force_n: np.ndarray, speed_m_s: np.ndarray) -> tuple[float, float]:
    """(a, b) ≥ 0 of |f| = a V + b V² fitted by non-negative least squares to force
    magnitudes (M,) N against airspeeds (M,) m/s: rotor drag (linear) and body drag
    (quadratic)."""
    from scipy.optimize import nnls

    v = np.asarray(speed_m_s, float)
    (a, b), _ = nnls(np.c_[v, v * v], np.asarray(force_n, float))
    return float(a), float(b)


def max_resolved_order(direction: np.ndarray, speed: np.ndarray) -> int:
    """Highest harmonic the calibration's flow directions resolve (Nyquist): with the
    largest gap Δ between neighbouring true A_r directions in C (rad; points faster than a
    quarter of the fastest) the sweep samples the circle at least every Δ, which tells
    harmonics up to (n − 1) // 2 apart, n = ⌊2π / Δ⌋; higher ones alias onto lower ones —
    with a 45° yaw sweep (n = 8) cos 8β is 1 at every point, a k = 0 term in disguise, and
    sin 4β is 0 at every point."""
    fast = np.asarray(speed) > 0.25 * float(np.max(speed, initial=0.0))
    if fast.sum() < 2:
        return 0
    th = np.sort(np.asarray(direction, float)[fast] % (2 * np.pi))
    gaps = np.diff(np.r_[th, th[0] + 2 * np.pi])
    n = int(2 * np.pi // max(float(gaps.max()), 1e-9))
    return max((n - 1) // 2, 0)


def _wrap(x: np.ndarray) -> np.ndarray:
    return (x + np.pi) % (2 * np.pi) - np.pi


def _solve(x: np.ndarray, r: np.ndarray, w: np.ndarray, ridge: float) -> np.ndarray:
    if x.shape[1] == 0:
        return np.zeros(0)
    xw = x * w[:, None]
    a = x.T @ xw
    a[np.diag_indices_from(a)] += ridge * float(w.sum())
    return np.linalg.solve(a, xw.T @ r)


def fit_direction(f_xy: np.ndarray, ar_xy: np.ndarray, speed_hat: np.ndarray,
                  folds: int = 5, seed: int = 0, groups: np.ndarray | None = None,
                  orders: tuple[int, ...] = HARMONIC_ORDERS,
                  ridges: tuple[float, ...] = RIDGES,
                  tests: list[np.ndarray] | None = None) -> tuple[DirectionModel, dict]:
    """Fit f₀, V_c and δ on training forces (N, 2) N in C, true A_r (N, 2) m/s in C and
    the speed the estimator will see at those forces ``speed_hat`` (N,) m/s. ``groups``
    (N,) labels the calibration's conditions (e.g. speed levels): with three or more, the CV
    leaves out one group at a time, so a pattern seen in one condition only (a drift of
    the force offset during one speed level) does not pass for an airframe property;
    otherwise ``folds``-fold; ``tests`` (test index sets) overrides both. Returns the model
    and ``{"cv_scores": [[K, ridge, weighted
    RMS rad], …], "order", "ridge", "cv_direction": (N,) held-out direction (rad, in C) of
    A_r at each training point}``."""
    from windd.core.tps import cv_folds

    f_xy, ar_xy = np.asarray(f_xy, float), np.asarray(ar_xy, float)
    off = zero_airspeed_offset(f_xy, ar_xy)
    v_c = crossover_speed(f_xy, ar_xy, off)
    beta = np.arctan2(f_xy[:, 1] - off[1], f_xy[:, 0] - off[0])
    v = np.hypot(ar_xy[:, 0], ar_xy[:, 1])
    r = _wrap(np.arctan2(ar_xy[:, 1], ar_xy[:, 0]) - beta)
    w = v**2
    sh = np.asarray(speed_hat, float)
    k_max = max_resolved_order(np.arctan2(ar_xy[:, 1], ar_xy[:, 0]), v)
    orders = tuple(k for k in orders if k <= k_max) or (0,)
    tests = tests if tests is not None else cv_folds(len(v), folds, seed, groups)
    idx = np.arange(len(v))
    scores: dict[tuple[int, float], float] = {}
    for order in orders:
        x = _design(beta, sh, v_c, order)
        for ridge in (ridges if order else ridges[:1]):
            sq = 0.0
            for test in tests:
                train = np.setdiff1d(idx, test)
                c = _solve(x[train], r[train], w[train], ridge)
                sq += float((w[test] * _wrap(r[test] - x[test] @ c) ** 2).sum())
            scores[(order, ridge)] = math.sqrt(sq / max(float(w.sum()), 1e-300))
    order, ridge = min(scores, key=lambda k: (scores[k], k[0], -k[1]))
    x = _design(beta, sh, v_c, order)
    held_out = beta.copy()
    for test in tests:
        train = np.setdiff1d(idx, test)
        held_out[test] += x[test] @ _solve(x[train], r[train], w[train], ridge)
    c = _solve(x, r, w, ridge)
    info = {"cv_scores": [[k, lam, s] for (k, lam), s in scores.items()],
            "order": order, "ridge": ridge, "cv_direction": held_out}
    return DirectionModel(off, v_c, order, tuple(float(x) for x in c)), info
