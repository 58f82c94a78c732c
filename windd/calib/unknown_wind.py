"""Calibration in an unknown steady wind: estimate the wind and the force-to-wind map together.

Each steady segment i gives a mean observer force f_i (heading frame C, N), a mean ground
velocity v_i (NED, m/s) and a yaw ψ_i. The target of the map is A_r,i = W_k(i) − v_i with
W_k the wind of the segment's window k (one per log, or one per ``window_s`` seconds of it;
``--truth unknown-steady[:WINDOW_S]``). Two stages:

1. **Parametric joint fit** (linear least squares, one shot): the horizontal map is taken as
   A_r^C = Φ(f) θ — a body-fixed offset (the observer's force bias seen as airspeed) plus a
   drag law linear in |f| at low and in √|f| at high airspeed, with a Fourier series in the
   force direction for an anisotropic, fore/aft-asymmetric airframe (:func:`_basis`) — so
   R(ψ_i) Φ(f_i) θ − W_k = −v_i is linear in (θ, W_1..W_K). The covariance of that fit gives
   each W_k's standard error.
2. **Refinement** by alternation: (a) choose the vector TPS's λ by cross-validation on the
   targets R(ψ)ᵀ(W − v) of the current W; (b) re-estimate all W_k as the winds that make
   those targets most predictable by that TPS (least leave-one-out residual, in closed form:
   :func:`smoother_wind`); until W moves less than ``tol_m_s``. Stage 1's map is only a
   parametric family and its lack of fit biases W by ~0.1–0.2 m/s on the simulator; the
   TPS is the map actually used. Climbs and descents are left out of the wind estimate
   (the wind changes with altitude) but get the window's wind as target.

Vertical wind is taken as zero (A_r,z = −v_z): a steady vertical wind cannot be told from
the observer's z-force bias (both are a constant in f_z, and yaw does not rotate z).

**When the pattern identifies the map** (checked per window before fitting, and again by the
standard errors after stage 1): the legs must run on at least two lines ≥ 60° apart, at least
one line flown both ways (opposite legs: A_r = W ∓ s·u, so the speed s separates the
vehicle's airspeed from W), and the nose must point in several directions (circular SD of the
yaw ≥ 20°) — with one yaw, a body-fixed force offset b and the wind are the same unknown.
One heading only (every leg on one course, or one line at one yaw) leaves the wind and the
airspeed confounded: the calibration is refused with what to add.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from windd.core import frames
from windd.core.tps import DEFAULT_LAMBDAS, TpsMap, choose_smoothing
from windd.pipeline.errors import InputDataError

UNKNOWN_STEADY = "unknown-steady"
MOVING_M_S = 0.5
"""A segment with a horizontal ground speed above this is a leg (below: a hover)."""
MIN_LINE_SPREAD_DEG = 60.0
MIN_YAW_SD_DEG = 20.0
MAX_WIND_SE_M_S = 0.3
"""A window whose wind has a larger standard error (stage 1) is refused."""
WARN_WIND_SE_M_S = 0.15
LEVEL_M_S = 0.3
"""Segments climbing or descending faster than this are left out of the wind estimate
(they change altitude, and the wind changes with it: shear)."""


TURBULENT_CV_M_S = 0.2
"""An unknown-steady map whose cross-validated residual per axis (m/s) exceeds this is
flagged (:func:`turbulence_warning`). In still air that residual is the observer's noise and
the calibration flight's own force drift (0.11–0.13 m/s on the simulator's M300-like); in a
turbulent wind each leg's target W − v also misses the mean turbulence of the air that leg
flew through, which a constant (or windowed) wind cannot hold. That error is random per leg,
so the map is off by about the residual over the square root of the legs near a given
airspeed — largest at the highest airspeeds, which only the fastest upwind legs reach."""


def turbulence_warning(cv_rms_m_s: float, airspeed_m_s: np.ndarray) -> str | None:
    """A warning (or None) for a map fitted to unknown-steady targets whose cross-validated
    residual per axis is ``cv_rms_m_s`` (m/s); ``airspeed_m_s`` (P,) the points' horizontal
    target airspeeds, to say how few legs carry the fastest part of the map."""
    if not cv_rms_m_s > TURBULENT_CV_M_S:
        return None
    sp = np.asarray(airspeed_m_s, float)
    top = float(sp.max()) if len(sp) else 0.0
    n_fast = int((sp >= 0.75 * top).sum())
    return (f"the map's cross-validated residual is {cv_rms_m_s:.2f} m/s per axis (above "
            f"{TURBULENT_CV_M_S:g}; in still air it is the observer's noise, ≈ 0.1): the legs' "
            f"targets carry the turbulence each leg flew through, and the map is uncertain by "
            f"about that residual over the square root of the legs near an airspeed — the "
            f"fastest quarter ({0.75 * top:.1f}–{top:.1f} m/s) rests on {n_fast} leg(s). "
            f"Calibrate in steadier air, fly the fast legs again (windd plan-calibration "
            f"--speeds 5-8 --no-climbs, then calibrate from both logs), or add a still-air "
            f"calibration (--truth still)")


class IdentifiabilityError(InputDataError):
    """The legs cannot separate the wind from the vehicle's airspeed; says what to add."""


def parse_unknown_steady(spec: str) -> float | bool | None:
    """``"unknown-steady"`` → None (one constant wind per log); ``"unknown-steady:120"`` →
    120.0 (piecewise constant over 120 s windows); anything else → False."""
    s = str(spec).strip().lower()
    if s == UNKNOWN_STEADY:
        return None
    if s.startswith(UNKNOWN_STEADY + ":"):
        try:
            w = float(s.split(":", 1)[1])
        except ValueError:
            raise ValueError(f"{spec!r}: the window after 'unknown-steady:' must be a number of "
                             f"seconds") from None
        if not w > 0:
            raise ValueError(f"{spec!r}: the window must be > 0 s")
        return w
    return False


@dataclass(frozen=True)
class SteadyWindFit:
    """The winds found: ``wind_n`` (K, 3) NED m/s per window (z = 0), ``wind_se`` (K,) the
    stage-1 standard error per horizontal axis (m/s), ``stage1_wind_n`` (K, 3), the
    residual RMS per axis of stage 1 and of the final map (m/s), iterations of stage 2 and
    warnings."""

    wind_n: np.ndarray
    wind_se: np.ndarray
    stage1_wind_n: np.ndarray
    rms_stage1_m_s: float
    rms_final_m_s: float
    iterations: int
    warnings: list[str] = field(default_factory=list)

    def targets_c(self, vel_n: np.ndarray, yaw: np.ndarray, window: np.ndarray) -> np.ndarray:
        """A_r in C (P, 3) = R(ψ)ᵀ(W_k − v) for points (vel_n (P, 3), yaw (P,) rad)."""
        return _targets(self.wind_n[window], vel_n, yaw)


def _targets(wind: np.ndarray, vel_n: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    ar = wind - vel_n
    out = np.empty_like(ar)
    out[:, :2] = frames.ned_to_heading_batch(ar[:, :2], yaw)
    out[:, 2] = -vel_n[:, 2]
    return out


def _deg_list(xs: list[float]) -> str:
    return ", ".join(f"{x:.0f}°" for x in xs)


def identifiability_problems(vel_n: np.ndarray, yaw: np.ndarray, window: np.ndarray,
                             names: list[str] | None = None) -> list[str]:
    """What keeps each window from identifying the wind (empty when nothing), each with a
    concrete suggestion; see the module doc for the rules."""
    vel_n, yaw, window = np.asarray(vel_n, float), np.asarray(yaw, float), np.asarray(window)
    out = []
    for k in np.unique(window):
        sel = window == k
        name = names[int(k)] if names else f"window {int(k)}"
        v = vel_n[sel]
        sp = np.hypot(v[:, 0], v[:, 1])
        mv = sp >= MOVING_M_S
        course = (np.round(np.degrees(np.arctan2(v[mv, 1], v[mv, 0])) / 30.0) * 30.0) % 360.0
        courses = sorted({float(c) for c in course})
        speeds = sorted({float(s) for s in np.round(sp[mv])})
        lines = sorted({c % 180.0 for c in courses})
        need = []
        if not courses:
            out.append(f"{name}: no straight legs (only hovers): the wind and the airspeed are "
                       f"the same unknown; fly legs on at least two lines 90° apart, each out "
                       f"and back, at several speeds (windd plan-calibration)")
            continue
        spread = max((_line_angle(a, b) for a in lines for b in lines), default=0.0)
        if spread < MIN_LINE_SPREAD_DEG:
            c0 = courses[0]
            need.append(f"legs on a line at least {MIN_LINE_SPREAD_DEG:.0f}° from the one "
                        f"flown, e.g. courses {(c0 + 90) % 360:.0f}° and {(c0 + 270) % 360:.0f}°")
        unpaired = [c for c in courses if (c + 180.0) % 360.0 not in courses]
        if len(unpaired) == len(courses):
            need.append("the opposite of every leg flown (courses "
                        + _deg_list([(c + 180.0) % 360.0 for c in unpaired])
                        + "), at the same speeds")
        ysd = _circ_sd_deg(yaw[sel])
        if ysd < MIN_YAW_SD_DEG:
            need.append(f"other nose headings (the yaw varied by {ysd:.0f}° SD only; a force "
                        f"offset fixed in the body cannot be told from the wind): hold a "
                        f"different yaw on each line, e.g. yaw = 2 × course (+ 150° per "
                        f"speed) as windd plan-calibration does")
        if len(speeds) < 2:
            need.append(f"a second speed (only {_speeds(speeds)} flown), e.g. "
                        f"{max(speeds[0] * 2, 2):.0f} m/s")
        if need:
            out.append(f"{name}: the legs (courses {_deg_list(courses)}, speeds "
                       f"{_speeds(speeds)}) cannot separate the wind from the airspeed; add "
                       + "; ".join(need))
    return out


def merge_unidentified(vel_n: np.ndarray, yaw: np.ndarray, window: np.ndarray,
                       group: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]]]:
    """Merge each window that alone cannot identify its wind (e.g. the climbs at the end of a
    pattern, or a window holding one line only) into its neighbour of the same ``group``
    (log; ``group`` (K,) per window), earlier first. Returns the new window index (P,),
    renumbered 0..K'−1, and the merges made as (window, into) in the original numbering."""
    window = np.asarray(window, int).copy()
    merges = []
    while True:
        alive = sorted(set(window.tolist()))
        bad = [k for k in alive if identifiability_problems(vel_n[window == k], yaw[window == k],
                                                            np.zeros((window == k).sum(), int))]
        done = True
        for k in bad:
            same = [j for j in alive if j != k and group[j] == group[k]]
            if not same:
                continue
            into = max((j for j in same if j < k), default=min(same))
            window[window == k] = into
            merges.append((k, into))
            done = False
            break
        if done:
            break
    _, renum = np.unique(window, return_inverse=True)
    return renum, merges


def _speeds(speeds: list[float]) -> str:
    return ", ".join(f"{s:g}" for s in speeds) + " m/s"


def _line_angle(a: float, b: float) -> float:
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def _circ_sd_deg(yaw: np.ndarray) -> float:
    if len(yaw) == 0:
        return 0.0
    r = math.hypot(float(np.cos(yaw).mean()), float(np.sin(yaw).mean()))
    return math.degrees(math.sqrt(max(-2.0 * math.log(max(r, 1e-12)), 0.0)))


HARMONICS = (-1, 0, 1, 2, 3)
"""Angular harmonics n of the parametric map (1: isotropic drag; 0 and 2: fore/aft
asymmetry; −1 and 3: two-fold anisotropy)."""
POWERS = (1.0, 0.5)
"""Radial powers p: |A_r| ∝ |f| (rotor drag, low speed) and ∝ √|f| (body drag)."""


def _basis(f_c: np.ndarray) -> np.ndarray:
    """(P, 2, Q): A_r^C = Φ θ. In complex form A = c₀ + Σ_{n,p} c_{n,p} rᵖ e^{inθ} with
    r, θ the polar form of the horizontal force and complex c (two real parameters each):
    a body-fixed offset c₀ plus a Fourier series in the force direction of a drag law."""
    f = f_c[:, :2]
    r = np.hypot(f[:, 0], f[:, 1])
    th = np.arctan2(f[:, 1], f[:, 0])
    zs = [np.ones(len(f), complex)]
    zs += [r**p * np.exp(1j * n * th) for n in HARMONICS for p in POWERS]
    phi = np.zeros((len(f), 2, 2 * len(zs)))
    for q, z in enumerate(zs):
        phi[:, 0, 2 * q], phi[:, 0, 2 * q + 1] = z.real, -z.imag
        phi[:, 1, 2 * q], phi[:, 1, 2 * q + 1] = z.imag, z.real
    return phi


def stage1(f_c: np.ndarray, vel_n: np.ndarray, yaw: np.ndarray, window: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, float]:
    """Parametric joint least squares: winds (K, 2), their standard errors (K,) per axis
    (inf where not identified), residual RMS per axis (m/s)."""
    p = len(f_c)
    k_n = int(window.max()) + 1
    phi = _basis(f_c)
    q = phi.shape[2]
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (P, 2, 2) C → NED
    a = np.zeros((2 * p, q + 2 * k_n))
    a[:, :q] = np.einsum("pij,pjk->pik", rot, phi).reshape(2 * p, q)
    for i in range(p):
        a[2 * i, q + 2 * window[i]] = -1.0
        a[2 * i + 1, q + 2 * window[i] + 1] = -1.0
    y = -vel_n[:, :2].reshape(-1)
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    sol, _, rank, sv = np.linalg.lstsq(a / scale, y, rcond=None)
    sol = sol / scale
    res = y - a @ sol
    dof = max(len(y) - a.shape[1], 1)
    s2 = float(res @ res) / dof
    wind = sol[q:].reshape(k_n, 2)
    if rank < a.shape[1] or sv[-1] < 1e-8 * sv[0]:
        return wind, np.full(k_n, np.inf), math.sqrt(s2)
    cov = np.linalg.inv((a / scale).T @ (a / scale)) * s2 / np.outer(scale, scale)
    se = np.sqrt(np.maximum(np.diag(cov)[q:], 0.0)).reshape(k_n, 2).max(axis=1)
    return wind, se, math.sqrt(float(res @ res) / len(y))


def smoother_wind(f_c: np.ndarray, vel_n: np.ndarray, yaw: np.ndarray, window: np.ndarray,
                  lam: float, n_windows: int) -> np.ndarray:
    """Winds (K, 2) that make the targets R(ψ)ᵀ(W − v) most predictable by the vector TPS
    with smoothing ``lam``: the TPS is a linear smoother S (P × P), so the leave-one-out
    residuals (I − S) y / (1 − S_ii) are linear in W and their sum of squares is minimised
    in closed form. The TPS's constant and linear tail absorb a body-fixed offset; only the
    part of W that rotates with the yaw is seen, which is why the nose must turn."""
    p = len(f_c)
    s = TpsMap(f_c[:, :2], np.eye(p), lam)(f_c[:, :2])
    loo = (np.eye(p) - s) / np.maximum(1.0 - np.diag(s), 1e-6)[:, None]
    c, sn = np.cos(yaw), np.sin(yaw)
    i = np.arange(p)
    mx, my = np.zeros((p, 2 * n_windows)), np.zeros((p, 2 * n_windows))
    mx[i, 2 * window], mx[i, 2 * window + 1] = c, sn
    my[i, 2 * window], my[i, 2 * window + 1] = -sn, c
    bx = -(c * vel_n[:, 0] + sn * vel_n[:, 1])
    by = -(-sn * vel_n[:, 0] + c * vel_n[:, 1])
    g = np.r_[loo @ mx, loo @ my]
    h = np.r_[loo @ bx, loo @ by]
    w, *_ = np.linalg.lstsq(g, -h, rcond=None)
    return w.reshape(n_windows, 2)


def fit_steady_wind(f_c: np.ndarray, vel_n: np.ndarray, yaw: np.ndarray, window: np.ndarray,
                    names: list[str] | None = None, lambdas: tuple[float, ...] = DEFAULT_LAMBDAS,
                    tol_m_s: float = 0.005, max_iter: int = 30, seed: int = 0) -> SteadyWindFit:
    """Winds per window and the refined targets (see the module doc). ``f_c`` (P, 3) N in C,
    ``vel_n`` (P, 3) m/s NED, ``yaw`` (P,) rad, ``window`` (P,) int 0..K−1.

    Raises :class:`IdentifiabilityError` with a suggestion when the legs cannot identify
    the wind (geometry) or a window's wind has a standard error > :data:`MAX_WIND_SE_M_S`.
    """
    f_c, vel_n = np.asarray(f_c, float), np.asarray(vel_n, float)
    yaw, window = np.asarray(yaw, float), np.asarray(window, int)
    problems = identifiability_problems(vel_n, yaw, window, names)
    if problems:
        raise IdentifiabilityError("unknown-steady calibration refused: " + " | ".join(problems))
    w2, se, rms1 = stage1(f_c, vel_n, yaw, window)
    bad = [k for k in range(len(se)) if not se[k] <= MAX_WIND_SE_M_S]
    label = (lambda k: names[k]) if names else (lambda k: f"window {k}")
    if bad:
        raise IdentifiabilityError(
            "unknown-steady calibration refused: the wind of "
            + ", ".join(f"{label(k)} (±{se[k]:.2f} m/s)" for k in bad)
            + f" is not determined to {MAX_WIND_SE_M_S} m/s; fly more legs in that window: "
            "every 30° of course, out and back, at 3 or more speeds, with the nose turned "
            "between lines (windd plan-calibration), or use longer windows")
    warnings = [f"{label(k)}: wind determined to ±{se[k]:.2f} m/s only (stage 1)"
                for k in range(len(se)) if se[k] > WARN_WIND_SE_M_S]
    wind = np.c_[w2, np.zeros(len(w2))]
    stage1_wind = wind.copy()
    level = np.abs(vel_n[:, 2]) < LEVEL_M_S
    lam = None
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007
        tgt = _targets(wind[window], vel_n, yaw)[:, :2]
        lam, _ = choose_smoothing(f_c[:, :2], tgt, lambdas, 5, seed)
        new = wind.copy()
        new[:, :2] = smoother_wind(f_c[level], vel_n[level], yaw[level], window[level], lam,
                                   len(wind))
        step = float(np.abs(new - wind).max())
        wind = new
        if step < tol_m_s:
            break
    tgt = _targets(wind[window], vel_n, yaw)[:, :2]
    pred = TpsMap(f_c[:, :2], tgt, lam)(f_c[:, :2])
    rms = float(np.sqrt(np.mean((pred - tgt) ** 2)))
    moved = float(np.abs(wind - stage1_wind).max())
    if moved > 2 * MAX_WIND_SE_M_S:
        warnings.append(f"the TPS refinement moved the wind by {moved:.2f} m/s from the "
                        f"parametric fit; check the pattern's coverage")
    return SteadyWindFit(wind, se, stage1_wind, rms1, rms, it, warnings)
