"""Stage II: the force-to-wind map — fit, predict, and flatten to arrays for a model file.

Inputs are observer forces in the heading frame C (N); outputs the relative air velocity
A_r in C (m/s). Horizontal: a TPS in the paper's scalar form (|A_r^C| from (m, n), direction
= force direction) and in the vector form ((m, n) → (A_r,x^C, A_r,y^C), which also learns
the direction bias of an anisotropic airframe and the observer's force bias) and the
``hybrid`` form (speed = |vector TPS|, direction = the force's after removing the
zero-airspeed offset and a learned body-frame angular correction, :mod:`windd.core.direction`);
``form`` says which the estimator uses. Vertical: :mod:`windd.core.vertical`. σ and the calibrated
range: :mod:`windd.core.uncertainty`. σ_h is per horizontal axis (E|e_h|² = 2 σ_h²).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from windd.core.direction import DirectionModel, drag_terms, fit_direction
from windd.core.tps import (
    DEFAULT_LAMBDAS,
    MIN_CV_GROUPS,
    TpsMap,
    choose_smoothing,
    tps_cv_predictions,
)
from windd.core.uncertainty import CalibratedRange, SigmaTable, calibrated_range, sigma_table
from windd.core.vertical import VerticalModel, choose_vertical, fit_vertical, vertical_cv_error

SCHEMA_VERSION = 2
"""2: adds the hybrid form (``direction`` and ``sigma_h_hybrid`` in the metadata); version 1
files are still read (their direction model is fitted from the stored training points)."""
READABLE_SCHEMA_VERSIONS = (1, 2)
FORMS = ("vector", "scalar", "hybrid")
CV_MODES = ("random", "levels")
"""How :func:`fit_wind_model` cross-validates the horizontal TPS's λ."""


@dataclass(frozen=True)
class CalibrationTable:
    """Training points: ``f_c`` (N, 3) observer force in C (N), ``ar_c`` (N, 3) true A_r in C
    (m/s); optional ``noise_h``/``noise_v`` (N,) SD (m/s, per axis) of the streaming estimate
    around each point's mean, and ``group`` (N,) labels (e.g. speed level) for reports."""

    f_c: np.ndarray
    ar_c: np.ndarray
    noise_h: np.ndarray | None = None
    noise_v: np.ndarray | None = None
    group: np.ndarray | None = None

    def __post_init__(self) -> None:
        f, a = np.asarray(self.f_c, float), np.asarray(self.ar_c, float)
        if f.ndim != 2 or f.shape[1] != 3 or a.shape != f.shape:
            raise ValueError(f"f_c and ar_c must both be (N, 3); got {f.shape} and {a.shape}")
        if len(f) < 10:
            raise ValueError(f"need at least 10 calibration points, got {len(f)}")
        if not (np.isfinite(f).all() and np.isfinite(a).all()):
            raise ValueError("calibration points contain NaN or Inf")


@dataclass(frozen=True)
class WindModel:
    """A fitted force-to-wind map for one vehicle."""

    vehicle: str
    form: str
    scalar: TpsMap
    vector: TpsMap
    vertical: VerticalModel
    sigma_h_scalar: SigmaTable
    sigma_h_vector: SigmaTable
    sigma_v: SigmaTable
    range: CalibratedRange
    table: CalibrationTable
    meta: dict[str, Any] = field(default_factory=dict)
    warp_f0: float = 0.0
    """Input warp of the horizontal TPS (N; 0 = none): see :func:`warp_force`."""
    direction: DirectionModel | None = None
    """Direction of the hybrid form (None: the hybrid form is not available)."""
    sigma_h_hybrid: SigmaTable | None = None

    def sigma_h_table(self, form: str | None = None) -> SigmaTable:
        """The σ_h table of ``form`` (default the model's)."""
        form = form or self.form
        if form == "hybrid" and self.sigma_h_hybrid is not None:
            return self.sigma_h_hybrid
        return self.sigma_h_scalar if form == "scalar" else self.sigma_h_vector

    def predict1(self, fx: float, fy: float, fz: float, form: str | None = None
                 ) -> tuple[float, float, float]:
        """A_r in C (m/s) for one heading-frame force (N)."""
        fh = math.hypot(fx, fy)
        wx, wy = fx, fy
        if self.warp_f0 > 0.0:
            k = math.sqrt(self.warp_f0 / (fh + self.warp_f0))
            wx, wy = fx * k, fy * k
        form = form or self.form
        if form == "vector":
            ax, ay = self.vector.eval1(wx, wy)
        elif form == "hybrid":
            ax, ay = self.vector.eval1(wx, wy)
            speed = math.hypot(ax, ay)
            th = self._direction().direction1(fx, fy, speed)
            ax, ay = speed * math.cos(th), speed * math.sin(th)
        else:
            speed = max(self.scalar.eval1(wx, wy)[0], 0.0)
            th = math.atan2(fy, fx)
            ax, ay = speed * math.cos(th), speed * math.sin(th)
        return ax, ay, self.vertical.eval1(fz, fh)

    def predict(self, f_c: np.ndarray, form: str | None = None) -> np.ndarray:
        """A_r in C (N, 3) for heading-frame forces (N, 3)."""
        f_c = np.asarray(f_c, float)
        out = np.empty_like(f_c)
        w = warp_force(f_c[:, :2], self.warp_f0)
        form = form or self.form
        if form == "vector":
            out[:, :2] = self.vector(w)
        elif form == "hybrid":
            a = self.vector(w)
            speed = np.hypot(a[:, 0], a[:, 1])
            th = self._direction().direction(f_c[:, :2], speed)
            out[:, 0], out[:, 1] = speed * np.cos(th), speed * np.sin(th)
        else:
            speed = np.maximum(self.scalar(w)[:, 0], 0.0)
            th = np.arctan2(f_c[:, 1], f_c[:, 0])
            out[:, 0], out[:, 1] = speed * np.cos(th), speed * np.sin(th)
        out[:, 2] = self.vertical(f_c[:, 2], np.hypot(f_c[:, 0], f_c[:, 1]))
        return out

    def _direction(self) -> DirectionModel:
        if self.direction is None:
            raise ValueError("this model has no direction model: the hybrid form is not "
                             "available (refit it with fit_wind_model)")
        return self.direction

    # -- flattening for the model file (I/O lives in windd.model_file) --------------------
    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Arrays and JSON-able metadata from which :func:`model_from_arrays` rebuilds it."""
        t = self.table
        arrays = {"f_c": t.f_c, "ar_c": t.ar_c}
        for name in ("noise_h", "noise_v", "group"):
            if getattr(t, name) is not None:
                arrays[name] = np.asarray(getattr(t, name), float)
        for name, tps in (("scalar", self.scalar), ("vector", self.vector)):
            c = tps.coefficients()
            if c is not None:  # the fitted sums: a loader needs no refit (windd.core.tps)
                arrays[f"tps_{name}_coeffs"] = c[0]
                arrays[f"tps_{name}_shift_scale"] = np.vstack([c[1], c[2]])
        meta = dict(self.meta)
        meta.update(
            schema_version=SCHEMA_VERSION,
            vehicle=self.vehicle,
            form=self.form,
            lambda_scalar=self.scalar.smoothing,
            lambda_vector=self.vector.smoothing,
            vertical_fz_coeffs=list(self.vertical.fz_coeffs),
            vertical_fh_coeffs=list(self.vertical.fh_coeffs),
            vertical_fh_max=(self.vertical.fh_max if math.isfinite(self.vertical.fh_max)
                             else None),
            sigma_h_scalar=[list(self.sigma_h_scalar.speeds), list(self.sigma_h_scalar.sigmas)],
            sigma_h_vector=[list(self.sigma_h_vector.speeds), list(self.sigma_h_vector.sigmas)],
            sigma_v=[list(self.sigma_v.speeds), list(self.sigma_v.sigmas)],
            range_fh_max=list(self.range.fh_max),
            range_fz=[self.range.fz_min, self.range.fz_max],
            warp_f0=self.warp_f0,
        )
        if self.direction is not None:
            meta["direction"] = self.direction.to_meta()
        if self.sigma_h_hybrid is not None:
            meta["sigma_h_hybrid"] = [list(self.sigma_h_hybrid.speeds),
                                      list(self.sigma_h_hybrid.sigmas)]
        return arrays, meta


def model_from_arrays(arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> WindModel:
    """Rebuild a :class:`WindModel` exactly (the TPS is refitted from its training data and λ).

    Raises ``ValueError`` naming what is missing or inconsistent.
    """
    if meta.get("schema_version") not in READABLE_SCHEMA_VERSIONS:
        raise ValueError(
            f"model schema version {meta.get('schema_version')!r} is not supported "
            f"(this windd reads versions {', '.join(map(str, READABLE_SCHEMA_VERSIONS))})"
        )
    try:
        table = CalibrationTable(
            f_c=np.asarray(arrays["f_c"], float),
            ar_c=np.asarray(arrays["ar_c"], float),
            noise_h=arrays.get("noise_h"),
            noise_v=arrays.get("noise_v"),
            group=arrays.get("group"),
        )
        ar = table.ar_c
        speed = np.hypot(ar[:, 0], ar[:, 1])
        f0 = float(meta.get("warp_f0", 0.0))
        mn = warp_force(table.f_c[:, :2], f0)
        vector = _tps(arrays, "vector", mn, ar[:, :2], float(meta["lambda_vector"]))
        if "direction" in meta:
            direction = DirectionModel.from_meta(meta["direction"])
        else:  # version 1: fit it from the stored training points (deterministic)
            direction = _fit_direction(table, vector, mn)[0]
        sig_hy = meta.get("sigma_h_hybrid", meta["sigma_h_vector"])
        return WindModel(
            vehicle=str(meta["vehicle"]),
            form=_form(meta["form"]),
            scalar=_tps(arrays, "scalar", mn, speed, float(meta["lambda_scalar"])),
            vector=vector,
            vertical=VerticalModel(tuple(float(x) for x in meta["vertical_fz_coeffs"]),
                                   tuple(float(x) for x in meta["vertical_fh_coeffs"]),
                                   _fh_max(meta.get("vertical_fh_max"))),
            sigma_h_scalar=SigmaTable(*map(_floats, meta["sigma_h_scalar"])),
            sigma_h_vector=SigmaTable(*map(_floats, meta["sigma_h_vector"])),
            sigma_v=SigmaTable(*map(_floats, meta["sigma_v"])),
            range=CalibratedRange(_floats(meta["range_fh_max"]), *map(float, meta["range_fz"])),
            table=table,
            meta={k: v for k, v in meta.items()},
            warp_f0=f0,
            direction=direction,
            sigma_h_hybrid=SigmaTable(*map(_floats, sig_hy)),
        )
    except KeyError as exc:
        raise ValueError(f"model is missing {exc.args[0]!r}") from None


def _tps(arrays: dict[str, np.ndarray], name: str, mn: np.ndarray, values: np.ndarray,
         lam: float) -> TpsMap:
    """The stored fitted map when the file has its coefficients, else a refit (same numbers:
    the fit is deterministic)."""
    coeffs, ss = arrays.get(f"tps_{name}_coeffs"), arrays.get(f"tps_{name}_shift_scale")
    if coeffs is not None and ss is not None and np.shape(ss) == (2, 2):
        return TpsMap.from_coefficients(mn, values, lam, coeffs, ss[0], ss[1])
    return TpsMap(mn, values, lam)


def warp_force(f_xy: np.ndarray, f0: float) -> np.ndarray:
    """The TPS's input coordinates: f · sqrt(f0 / (|f| + f0)) for horizontal forces (N, 2).

    Drag is linear in airspeed at low speed (rotor drag) and quadratic at high speed (body and
    barrel): with f0 the force where the two are equal, the warped force grows about linearly
    with airspeed in both regimes, so the TPS's linear tail extrapolates beyond the calibrated
    speeds the way the physics does (|A_r| ∝ sqrt|f|) instead of in proportion to |f|.
    f0 = 0 leaves the force as it is (the paper's (m, n)).
    """
    f_xy = np.asarray(f_xy, float)
    if f0 <= 0.0:
        return f_xy
    return f_xy * np.sqrt(f0 / (np.hypot(f_xy[:, 0], f_xy[:, 1]) + f0))[:, None]


def drag_crossover_force(f_c: np.ndarray, ar_c: np.ndarray) -> float:
    """f0 (N) from calibration points: fit |f_h| = a V + b V² (a, b ≥ 0) to the horizontal
    force magnitude against airspeed V; the linear and quadratic terms are equal at V = a/b,
    where the force is 2a²/b. Returns 0 when the data show no quadratic term."""
    a, b = drag_terms(np.hypot(f_c[:, 0], f_c[:, 1]), np.hypot(ar_c[:, 0], ar_c[:, 1]))
    return float(2 * a * a / b) if b > 1e-9 and a > 0 else 0.0


def _fh_max(x: Any) -> float:
    """The vertical model's f_h clamp from a model file (absent/null in older files: none)."""
    return math.inf if x is None else float(x)


def _floats(xs: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in xs)


def _form(form: str) -> str:
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    return form


def fit_wind_model(
    table: CalibrationTable,
    vehicle: str,
    form: str = "vector",
    lambdas: tuple[float, ...] = DEFAULT_LAMBDAS,
    folds: int = 5,
    seed: int = 0,
    force_bias_sd_n: tuple[float, float, float] = (0.0, 0.0, 0.0),
    warp: str | float = "auto",
    horizontal_input: str = "full",
    cv: str = "random",
) -> WindModel:
    """Fit both horizontal forms and the vertical model with cross-validated λ, K and J.

    ``form`` ("vector", "scalar" or "auto" = the lower CV error) is the one the estimator uses.
    σ tables come from each form's held-out residuals, the table's noise SDs, and the
    flight-to-flight repeatability of the observer's force offset ``force_bias_sd_n`` (N per
    NED axis: accelerometer offset, thrust-curve drift) carried through the map's local
    slope — a calibration flight learns its own offset, the next flight has another.
    ``warp``: the TPS input warp f0 (N), "auto" (from the data's drag curve, see
    :func:`drag_crossover_force`) or "off" (the paper's raw (m, n)). ``horizontal_input``
    records how the table's forces were measured (estimator parameter of the same name).
    ``cv``: how the horizontal TPS's λ is cross-validated — "random" (``folds``-fold) or
    "levels" (leave one of the table's ``group`` labels out at a time: the points of one
    speed level share that stretch of the calibration flight's force drift, which random
    folds let the map learn as structure; this picks smoother maps; with fewer than three
    labels it falls back to random folds and ``meta["cv"]`` says so). The held-out residuals
    behind σ come from the same folds.
    """
    if cv not in CV_MODES:
        raise ValueError(f"cv must be one of {', '.join(CV_MODES)}, got {cv!r}")
    if cv == "levels" and table.group is None:
        raise ValueError("cv='levels' needs the calibration table's group labels")
    groups = np.asarray(table.group) if cv == "levels" else None
    if groups is not None and len(np.unique(groups)) < MIN_CV_GROUPS:
        cv, groups = "random", None   # too few levels to leave one out: recorded as random
    f, ar = np.asarray(table.f_c, float), np.asarray(table.ar_c, float)
    if warp == "auto":
        f0 = drag_crossover_force(f, ar)
    elif warp == "off":
        f0 = 0.0
    else:
        f0 = float(warp)
    mn = warp_force(f[:, :2], f0)
    speed = np.hypot(ar[:, 0], ar[:, 1])

    lam_s, scores_s = choose_smoothing(mn, speed, lambdas, folds, seed, groups)
    lam_v, scores_v = choose_smoothing(mn, ar[:, :2], lambdas, folds, seed, groups)

    # Held-out horizontal vector errors of each form → σ_h per axis, binned by airspeed.
    cv_speed = np.maximum(tps_cv_predictions(mn, speed, lam_s, folds, seed, groups)[:, 0],
                          0.0)
    th = np.arctan2(mn[:, 1], mn[:, 0])
    err_s = np.hypot(cv_speed * np.cos(th) - ar[:, 0], cv_speed * np.sin(th) - ar[:, 1])
    cv_vec = tps_cv_predictions(mn, ar[:, :2], lam_v, folds, seed, groups)
    err_v = np.linalg.norm(cv_vec - ar[:, :2], axis=1)
    rms_s, rms_v = float(np.sqrt(np.mean(err_s**2))), float(np.sqrt(np.mean(err_v**2)))
    vector = TpsMap(mn, ar[:, :2], lam_v)
    direction, dir_info = _fit_direction(table, vector, mn, folds, seed)
    cv_sp = np.hypot(cv_vec[:, 0], cv_vec[:, 1])
    th_h = dir_info["cv_direction"]
    err_h = np.hypot(cv_sp * np.cos(th_h) - ar[:, 0], cv_sp * np.sin(th_h) - ar[:, 1])
    rms_h = float(np.sqrt(np.mean(err_h**2)))
    if form == "auto":
        form = "vector" if rms_v <= rms_s else "scalar"
    form = _form(form)

    fh = np.hypot(f[:, 0], f[:, 1])
    (k, j), scores_z = choose_vertical(f[:, 2], fh, ar[:, 2], folds=folds, seed=seed)
    vertical = fit_vertical(f[:, 2], fh, ar[:, 2], k, j)
    err_z = _vertical_cv_residuals(f[:, 2], fh, ar[:, 2], k, j, folds, seed)

    noise_h = None if table.noise_h is None else np.asarray(table.noise_h, float)
    noise_v = None if table.noise_v is None else np.asarray(table.noise_v, float)
    vz_speed = np.abs(ar[:, 2])
    scalar = TpsMap(mn, speed, lam_s)
    meta = {
        "cv_rms_h_scalar": rms_s / math.sqrt(2),
        "cv_rms_h_vector": rms_v / math.sqrt(2),
        "cv_rms_h_hybrid": rms_h / math.sqrt(2),
        "cv_direction_scores": dir_info["cv_scores"],
        "cv_rms_v": vertical_cv_error(f[:, 2], fh, ar[:, 2], k, j, folds, seed),
        "vertical_degree": k,
        "vertical_h_degree": j,
        "cv_lambda_scores_scalar": [[lam, s] for lam, s in scores_s.items()],
        "cv_lambda_scores_vector": [[lam, s] for lam, s in scores_v.items()],
        "cv_vertical_scores": [[kk, jj, s] for (kk, jj), s in scores_z.items()],
        "n_points": len(f),
        "force_bias_sd_n": [float(x) for x in force_bias_sd_n],
        "horizontal_input": horizontal_input,
        "cv": cv,
    }
    flat = SigmaTable((0.0,), (0.0,))
    model = WindModel(
        vehicle=vehicle, form=form, scalar=scalar, vector=vector, vertical=vertical,
        sigma_h_scalar=flat, sigma_h_vector=flat, sigma_v=flat, range=calibrated_range(f),
        table=CalibrationTable(f, ar, noise_h, noise_v, table.group), meta=meta, warp_f0=f0,
        direction=direction,
    )
    bias_s, bias_v, bias_h, bias_z = _bias_sigmas(model, f, force_bias_sd_n)
    return dataclasses.replace(
        model,
        sigma_h_scalar=sigma_table(speed, err_s / math.sqrt(2), _rss(noise_h, bias_s)),
        sigma_h_vector=sigma_table(speed, err_v / math.sqrt(2), _rss(noise_h, bias_v)),
        sigma_h_hybrid=sigma_table(speed, err_h / math.sqrt(2), _rss(noise_h, bias_h)),
        sigma_v=sigma_table(vz_speed, err_z, _rss(noise_v, bias_z)),
    )


def _rss(a: np.ndarray | None, b: np.ndarray) -> np.ndarray:
    return b if a is None else np.sqrt(np.asarray(a) ** 2 + b**2)


_DF = 0.05  # N, finite-difference step for the maps' local slopes


def _bias_sigmas(model: WindModel, f: np.ndarray, sd: tuple[float, float, float]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per-axis σ (m/s) at each training force of a force offset with SD ``sd`` (N):
    σ² = ½ Σ_j (∂A/∂f_j)² sd_j² horizontally (per axis), (∂V_v/∂f_z)² sd_z² vertically."""
    out = []
    for form in ("scalar", "vector", "hybrid"):
        var = np.zeros(len(f))
        for j in range(2):
            d = np.zeros(3)
            d[j] = _DF
            jac = (model.predict(f + d, form) - model.predict(f - d, form))[:, :2] / (2 * _DF)
            var += (jac**2).sum(axis=1) * sd[j] ** 2
        out.append(np.sqrt(var / 2.0))
    d = np.array([0.0, 0.0, _DF])
    dz = (model.predict(f + d)[:, 2] - model.predict(f - d)[:, 2]) / (2 * _DF)
    return out[0], out[1], out[2], np.abs(dz) * sd[2]


def _fit_direction(table: CalibrationTable, vector: TpsMap, mn: np.ndarray, folds: int = 5,
                   seed: int = 0) -> tuple[DirectionModel, dict]:
    """The hybrid form's direction model, fitted at the speeds the vector TPS gives at the
    training forces (those the estimator will feed it)."""
    a = vector(mn)
    return fit_direction(table.f_c[:, :2], table.ar_c[:, :2], np.hypot(a[:, 0], a[:, 1]),
                         folds, seed, table.group)


def _vertical_cv_residuals(fz: np.ndarray, fh: np.ndarray, target: np.ndarray, k: int, j: int,
                           folds: int, seed: int) -> np.ndarray:
    from windd.core.tps import kfold_indices

    out = np.empty_like(target)
    idx = np.arange(len(fz))
    for test in kfold_indices(len(fz), folds, seed):
        train = np.setdiff1d(idx, test)
        out[test] = fit_vertical(fz[train], fh[train], target[train], k, j)(fz[test], fh[test])
    return out - target
