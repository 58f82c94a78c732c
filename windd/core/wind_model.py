"""Stage II: the force-to-wind map — predict, and flatten to arrays for a model file.

Inputs are the observer force in the map frame (x, y: the body's x-y plane or the heading
frame C, :data:`~windd.core.estimates.FRAMES`; z: NED vertical or along the body's z
axis, ``vertical_axis``), N, and the filtered load factor n = −a_z/g₀; outputs the relative
air velocity A_r in the map frame (x, y) and along the vertical model's axis (z), m/s.
Horizontal: a TPS in the paper's scalar form (|A_r| from (m, n), direction = force
direction), the vector form ((m, n) → (A_r,x, A_r,y), which also learns the direction bias
of an anisotropic airframe and the observer's force bias) and the ``hybrid`` form (speed =
|vector TPS|, direction = the force's after removing the zero-airspeed offset and a learned
angular correction, :mod:`windd.core.direction`); ``form`` says which the estimator uses.

Load: rotor drag grows with thrust, so in manoeuvres (a vertical figure eight changes the
thrust by ±30 %) the same airflow gives another force. Where a calibration spans the load
factor, the TPS gets a third input ``load_scale`` × (n − 1) (N), n held within the
calibrated ``load_range`` (never extrapolated). The estimate is flagged beyond the load
factors the calibration flights flew through (``load_flown``): a time-resolved point
averages its ticks, which shaves the peaks of an oscillating load (±0.3 in a figure eight)
off ``load_range``, and a tick the calibration itself flew is not an extrapolation.
Vertical: :mod:`windd.core.vertical`. σ and the calibrated range:
:mod:`windd.core.uncertainty`. σ_h is per horizontal axis (E|e_h|² = 2 σ_h²). Fitting:
:mod:`windd.core.model_fit`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from windd.core.direction import DirectionModel
from windd.core.modes import (
    DEFAULT_FRAME,
    DEFAULT_VERTICAL_AXIS,
    FORMS,
    FRAMES,
    Form,
    Frame,
    VerticalAxis,
    check_vertical_axis,
)
from windd.core.tps import TpsMap
from windd.core.uncertainty import CalibratedRange, SigmaTable
from windd.core.vertical import VerticalModel

SCHEMA_VERSION = 4
"""4: the vertical model's axis (``vertical_axis``; a reader that does not know it would
take a body-axis model for an NED one); 3: the map frame (``frame``), the load input,
per-point weights and the solved TPS (centres, values, weights, coefficients) stored as
such; 2: the hybrid form; versions 1 to 3 are still read (1 and 2: heading frame, no load;
version 1 fits its direction model on load)."""
READABLE_SCHEMA_VERSIONS = (1, 2, 3, 4)
CV_MODES = ("random", "levels", "blocks")
"""How :func:`~windd.core.model_fit.fit_wind_model` cross-validates."""
LOAD_FAR_SIGMA_FACTOR = 2.0
"""σ_h's growth for a load beyond the calibrated loads by more than their span, where the
first-order hold of :meth:`WindModel.load_hold_sigma1` no longer reaches: a guess beyond the
data, as a force at twice its calibrated range."""
TPS_CHECK_M_S = 1e-6
"""A stored TPS must agree with its rebuild from the stored centres to this (m/s)."""


@dataclass(frozen=True)
class CalibrationTable:
    """Training points: ``f_c`` (N, 3) the maps' force inputs (N), ``ar_c`` (N, 3) their
    true lag-matched A_r (m/s), both in the map frame (x, y) and along the vertical model's
    axis (z: NED or the body's z axis); optional:
    ``noise_h``/``noise_v`` (N,) SD (m/s, per axis) of the streaming estimate around each
    point, ``group`` (N,) labels (speed level) for reports and levels-CV, ``load`` (N,)
    filtered load factor, ``weight`` (N,) seconds of flight each point stands for, ``block``
    (N,) contiguous-block labels for blocks-CV."""

    f_c: np.ndarray
    ar_c: np.ndarray
    noise_h: np.ndarray | None = None
    noise_v: np.ndarray | None = None
    group: np.ndarray | None = None
    load: np.ndarray | None = None
    weight: np.ndarray | None = None
    block: np.ndarray | None = None

    def __post_init__(self) -> None:
        f, a = np.asarray(self.f_c, float), np.asarray(self.ar_c, float)
        if f.ndim != 2 or f.shape[1] != 3 or a.shape != f.shape:
            raise ValueError(f"f_c and ar_c must both be (N, 3); got {f.shape} and {a.shape}")
        if len(f) < 10:
            raise ValueError(f"need at least 10 calibration points, got {len(f)}")
        if not (np.isfinite(f).all() and np.isfinite(a).all()):
            raise ValueError("calibration points contain NaN or Inf")
        for name in ("noise_h", "noise_v", "group", "load", "weight", "block"):
            x = getattr(self, name)
            if x is not None and np.shape(x) != (len(f),):
                raise ValueError(f"{name} must have one value per point ({len(f)}), "
                                 f"got shape {np.shape(x)}")
        if self.load is not None and not np.isfinite(self.load).all():
            raise ValueError("calibration load factors contain NaN or Inf")
        if self.weight is not None and not (np.isfinite(self.weight).all()
                                            and (np.asarray(self.weight) > 0).all()):
            raise ValueError("calibration weights must be positive numbers")

    def loads(self) -> np.ndarray:
        """(N,) load factors (1 where the table has none)."""
        return np.ones(len(self.f_c)) if self.load is None else np.asarray(self.load, float)


LOAD_SLOPE_SPAN = 0.1
"""The load slope of a held load is the map's change over this share of its load span."""
SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class WindModel:
    """A fitted force-to-wind map for one vehicle."""

    vehicle: str
    form: Form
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
    frame: Frame = DEFAULT_FRAME
    """Map frame the model was calibrated in (:data:`~windd.core.modes.FRAMES`)."""
    vertical_axis: VerticalAxis = DEFAULT_VERTICAL_AXIS
    """What the vertical model reads and gives (:data:`~windd.core.modes.VerticalAxis`):
    the NED vertical force and airflow, or those along the body's z axis."""
    load_scale: float = 0.0
    """N per unit load factor of the TPS's third input; 0 = the map ignores the load."""
    load_range: tuple[float, float] = (1.0, 1.0)
    """Calibrated load factors; the TPS holds the load at these edges."""
    load_flown: tuple[float, float] | None = None
    """Load factors of the calibration's own ticks (their range before the points'
    averaging; never narrower than ``load_range``); beyond them the estimate is flagged
    EXTRAPOLATED. None: ``load_range``."""

    def sigma_h_table(self, form: str | None = None) -> SigmaTable:
        """The σ_h table of ``form`` (default the model's)."""
        form = form or self.form
        if form == "hybrid" and self.sigma_h_hybrid is not None:
            return self.sigma_h_hybrid
        return self.sigma_h_scalar if form == "scalar" else self.sigma_h_vector

    def tps_inputs(self, f_xy: np.ndarray, load: np.ndarray | None = None) -> np.ndarray:
        """The TPS's input coordinates (M, d) for horizontal forces (M, 2) N and load
        factors (M,) (None: 1)."""
        return tps_inputs(f_xy, load, self.warp_f0, self.load_scale, self.load_range)

    def predict1(self, fx: float, fy: float, fz: float, form: str | None = None,
                 load: float = 1.0) -> tuple[float, float, float]:
        """A_r (m/s; map frame x, y, and z along the vertical model's axis) for one force
        (N) and load factor."""
        fh = math.hypot(fx, fy)
        wx, wy = fx, fy
        if self.warp_f0 > 0.0:
            k = math.sqrt(self.warp_f0 / (fh + self.warp_f0))
            wx, wy = fx * k, fy * k
        if self.load_scale > 0.0:
            lo, hi = self.load_range
            x: tuple[float, ...] = (wx, wy, self.load_scale * (min(max(load, lo), hi) - 1.0))
        else:
            x = (wx, wy)
        form = form or self.form
        if form == "vector":
            ax, ay = self.vector.eval1(*x)
        elif form == "hybrid":
            ax, ay = self.vector.eval1(*x)
            speed = math.hypot(ax, ay)
            th = self._direction().direction1(fx, fy, speed)
            ax, ay = speed * math.cos(th), speed * math.sin(th)
        else:
            speed = max(self.scalar.eval1(*x)[0], 0.0)
            th = math.atan2(fy, fx)
            ax, ay = speed * math.cos(th), speed * math.sin(th)
        return ax, ay, self.vertical.eval1(fz, fh)

    def predict(self, f_c: np.ndarray, form: str | None = None,
                load: np.ndarray | None = None) -> np.ndarray:
        """A_r (N, 3) for forces (N, 3) and load factors (N,) (None: 1)."""
        f_c = np.asarray(f_c, float)
        out = np.empty_like(f_c)
        x = self.tps_inputs(f_c[:, :2], load)
        form = form or self.form
        if form == "vector":
            out[:, :2] = self.vector(x)
        elif form == "hybrid":
            a = self.vector(x)
            speed = np.hypot(a[:, 0], a[:, 1])
            th = self._direction().direction(f_c[:, :2], speed)
            out[:, 0], out[:, 1] = speed * np.cos(th), speed * np.sin(th)
        else:
            speed = np.maximum(self.scalar(x)[:, 0], 0.0)
            th = np.arctan2(f_c[:, 1], f_c[:, 0])
            out[:, 0], out[:, 1] = speed * np.cos(th), speed * np.sin(th)
        out[:, 2] = self.vertical(f_c[:, 2], np.hypot(f_c[:, 0], f_c[:, 1]))
        return out

    def extrapolation1(self, fx: float, fy: float, fz: float, load: float
                       ) -> tuple[float, float, bool]:
        """For one (offset-corrected) force (N) and load factor: how much σ_h and σ_v grow
        (≥ 1), and whether the estimate is flagged EXTRAPOLATED. Each map's σ grows for its
        own inputs beyond the range — the horizontal map reads (f_x, f_y, n), the vertical
        one (f_z, |f_h|) — by the distance beyond in units of the calibrated span
        (:meth:`~windd.core.uncertainty.CalibratedRange.growth_h1`, ``growth_z1``; σ_v by
        the larger), and σ_h by :data:`LOAD_FAR_SIGMA_FACTOR` for a load too far for
        :meth:`load_hold_sigma1`; any input beyond its range, or a load beyond
        :attr:`load_limits`, sets the flag."""
        gh = self.range.growth_h1(fx, fy)
        grow_h = max(gh, LOAD_FAR_SIGMA_FACTOR) if self.load_far1(load) else gh
        grow_v = max(gh, self.range.growth_z1(fz))
        return grow_h, grow_v, grow_h > 1.0 or grow_v > 1.0 or self.load_outside1(load)

    def extrapolation(self, f_c: np.ndarray, load: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`extrapolation1` for forces (N, 3) and load factors (N,) (None: the forces
        alone)."""
        f_c = np.asarray(f_c, float)
        gh = self.range.growth_h(f_c)
        grow_v = np.maximum(gh, self.range.growth_z(f_c))
        if load is None:
            return gh, grow_v, grow_v > 1.0
        grow_h = np.where(self.load_far(load), np.maximum(gh, LOAD_FAR_SIGMA_FACTOR), gh)
        return grow_h, grow_v, (grow_h > 1.0) | (grow_v > 1.0) | self.load_outside(load)

    def outside(self, f_c: np.ndarray, load: np.ndarray | None = None) -> np.ndarray:
        """Extrapolation flags (N,) for forces (N, 3) and load factors (N,) (None: the
        forces alone)."""
        return self.extrapolation(f_c, load)[2]

    def load_outside1(self, load: float) -> bool:
        """True when a map that reads the load gets one beyond :attr:`load_limits`."""
        return self._load_beyond1(load, *self.load_limits)

    def load_outside(self, load: np.ndarray) -> np.ndarray:
        """:meth:`load_outside1` for load factors (N,)."""
        return self._load_beyond(load, *self.load_limits)

    def load_far1(self, load: float) -> bool:
        """True when a map that reads the load gets one beyond ``load_range`` by more than
        the range's own width: too far for the first-order hold of
        :meth:`load_hold_sigma1`: σ_h grows by :data:`LOAD_FAR_SIGMA_FACTOR`."""
        lo, hi = self.load_range
        return self._load_beyond1(load, 2 * lo - hi, 2 * hi - lo)

    def load_far(self, load: np.ndarray) -> np.ndarray:
        """:meth:`load_far1` for load factors (N,)."""
        lo, hi = self.load_range
        return self._load_beyond(load, 2 * lo - hi, 2 * hi - lo)

    def _load_beyond1(self, load: float, lo: float, hi: float) -> bool:
        return self.load_scale > 0.0 and not (lo <= load <= hi)

    def _load_beyond(self, load: np.ndarray, lo: float, hi: float) -> np.ndarray:
        n = np.asarray(load, float)
        if self.load_scale <= 0.0:
            return np.zeros(n.shape, bool)
        return ~((n >= lo) & (n <= hi))

    def load_hold_sigma1(self, fx: float, fy: float, fz: float, form: str | None,
                         load: float) -> float:
        """σ per horizontal axis (m/s) that holding the load at the edge of ``load_range``
        adds (0 within it, and for a map that ignores the load): the load dependence left
        out, to first order the map's load slope at the edge times the distance beyond it,
        |∂A_h/∂n| |n − n_edge| / √2. The slope is the map's change over
        :data:`LOAD_SLOPE_SPAN` of its load span, inward from the edge."""
        lo, hi = self.load_range
        if self.load_scale <= 0.0 or hi <= lo or lo <= load <= hi:
            return 0.0
        edge = hi if load > hi else lo
        step = LOAD_SLOPE_SPAN * (hi - lo) * (1.0 if load > hi else -1.0)
        a = self.predict1(fx, fy, fz, form, edge)
        b = self.predict1(fx, fy, fz, form, edge - step)
        return math.hypot(a[0] - b[0], a[1] - b[1]) / abs(step) * abs(load - edge) / SQRT2

    def load_hold_sigma(self, f_c: np.ndarray, load: np.ndarray | None,
                        form: str | None = None) -> np.ndarray:
        """:meth:`load_hold_sigma1` for forces (N, 3) and load factors (N,) (None: 0)."""
        f_c = np.asarray(f_c, float)
        out = np.zeros(len(f_c))
        lo, hi = self.load_range
        if load is None or self.load_scale <= 0.0 or hi <= lo:
            return out
        n = np.asarray(load, float)
        above, below = n > hi, n < lo
        sel = above | below
        if not sel.any():
            return out
        edge = np.where(above[sel], hi, lo)
        step = LOAD_SLOPE_SPAN * (hi - lo) * np.where(above[sel], 1.0, -1.0)
        a = self.predict(f_c[sel], form, edge)
        b = self.predict(f_c[sel], form, edge - step)
        out[sel] = (np.hypot(a[:, 0] - b[:, 0], a[:, 1] - b[:, 1]) / np.abs(step)
                    * np.abs(n[sel] - edge) / SQRT2)
        return out

    @property
    def load_limits(self) -> tuple[float, float]:
        """Load factors beyond which the estimate is flagged (``load_flown`` with
        ``load_range``)."""
        a, b = self.load_range
        if self.load_flown is None:
            return a, b
        return min(a, self.load_flown[0]), max(b, self.load_flown[1])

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
        for name in ("noise_h", "noise_v", "group", "load", "weight", "block"):
            if getattr(t, name) is not None:
                arrays[name] = np.asarray(getattr(t, name), float)
        for name, tps in (("scalar", self.scalar), ("vector", self.vector)):
            c, shift, scale = tps.coefficients()
            arrays[f"tps_{name}_centres"] = tps.centers
            arrays[f"tps_{name}_values"] = tps.values
            arrays[f"tps_{name}_weights"] = tps.weights
            arrays[f"tps_{name}_coeffs"] = c
            arrays[f"tps_{name}_shift_scale"] = np.vstack([shift, scale])
        meta = dict(self.meta)
        meta.update(
            schema_version=SCHEMA_VERSION,
            vehicle=self.vehicle,
            form=self.form,
            frame=self.frame,
            vertical_axis=self.vertical_axis,
            load_scale=self.load_scale,
            load_range=list(self.load_range),
            load_flown=None if self.load_flown is None else list(self.load_flown),
            lambda_scalar=self.scalar.smoothing,
            lambda_vector=self.vector.smoothing,
            vertical_fz_coeffs=list(self.vertical.fz_coeffs),
            vertical_fh_coeffs=list(self.vertical.fh_coeffs),
            vertical_fh_max=_finite_or_none(self.vertical.fh_max),
            vertical_fz_range=[_finite_or_none(self.vertical.fz_lo),
                               _finite_or_none(self.vertical.fz_hi)],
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
    """Rebuild a :class:`WindModel`: each TPS is solved again from its stored centres,
    values, weights and λ and checked against the stored coefficients
    (:data:`TPS_CHECK_M_S`).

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
            **{k: arrays.get(k) for k in ("noise_h", "noise_v", "group", "load", "weight",
                                          "block")},
        )
        ar = table.ar_c
        f0 = float(meta.get("warp_f0", 0.0))
        frame = str(meta.get("frame", DEFAULT_FRAME))
        load_scale = float(meta.get("load_scale", 0.0))
        lr = meta.get("load_range", [1.0, 1.0])
        load_range = (float(lr[0]), float(lr[1]))
        lf = meta.get("load_flown")
        load_flown = None if lf is None else (float(lf[0]), float(lf[1]))
        x = tps_inputs(table.f_c[:, :2], table.load, f0, load_scale, load_range)
        speed = np.hypot(ar[:, 0], ar[:, 1])
        vector = _tps(arrays, "vector", x, ar[:, :2], float(meta["lambda_vector"]))
        if "direction" in meta:
            direction = DirectionModel.from_meta(meta["direction"])
        else:  # version 1: fit it from the stored training points (deterministic)
            from windd.core.model_fit import fit_direction_model

            direction = fit_direction_model(table, vector, x)[0]
        sig_hy = meta.get("sigma_h_hybrid", meta["sigma_h_vector"])
        fz_rng = meta.get("vertical_fz_range", [None, None])
        model = WindModel(
            vehicle=str(meta["vehicle"]),
            form=_form(meta["form"]),
            scalar=_tps(arrays, "scalar", x, speed, float(meta["lambda_scalar"])),
            vector=vector,
            vertical=VerticalModel(tuple(float(x) for x in meta["vertical_fz_coeffs"]),
                                   tuple(float(x) for x in meta["vertical_fh_coeffs"]),
                                   _bound(meta.get("vertical_fh_max"), math.inf),
                                   _bound(fz_rng[0], -math.inf), _bound(fz_rng[1], math.inf)),
            sigma_h_scalar=SigmaTable(*map(_floats, meta["sigma_h_scalar"])),
            sigma_h_vector=SigmaTable(*map(_floats, meta["sigma_h_vector"])),
            sigma_v=SigmaTable(*map(_floats, meta["sigma_v"])),
            range=CalibratedRange(_floats(meta["range_fh_max"]), *map(float, meta["range_fz"])),
            table=table,
            meta={k: v for k, v in meta.items()},
            warp_f0=f0,
            direction=direction,
            sigma_h_hybrid=SigmaTable(*map(_floats, sig_hy)),
            frame=_frame(frame),
            vertical_axis=vertical_axis_of(meta),
            load_scale=load_scale,
            load_range=load_range,
            load_flown=load_flown,
        )
        if "direction" not in meta:  # as fit_wind_model sets it: the map's own zero
            from windd.core.trim import zero_airspeed_force

            z = zero_airspeed_force(model)
            model = dataclasses.replace(model, direction=dataclasses.replace(
                direction, offset=(float(z[0]), float(z[1]))))
        return model
    except KeyError as exc:
        raise ValueError(f"model is missing {exc.args[0]!r}") from None


def _tps(arrays: dict[str, np.ndarray], name: str, x: np.ndarray, values: np.ndarray,
         lam: float) -> TpsMap:
    """The map solved again from the stored centres (older files: the training points) and
    checked against the stored coefficients where the file has them."""
    centres = arrays.get(f"tps_{name}_centres")
    if centres is not None:
        tps = TpsMap(centres, arrays[f"tps_{name}_values"], lam,
                     arrays.get(f"tps_{name}_weights"))
    else:
        tps = TpsMap(x, values, lam)
    coeffs, ss = arrays.get(f"tps_{name}_coeffs"), arrays.get(f"tps_{name}_shift_scale")
    if coeffs is not None and ss is not None:
        try:
            stored = TpsMap.from_coefficients(tps.centers, tps.values, lam, coeffs, ss[0],
                                              ss[1], tps.weights)
        except (ValueError, IndexError):
            raise ValueError(f"the stored {name} TPS does not fit its centres") from None
        gap = float(np.abs(stored(tps.centers) - tps(tps.centers)).max(initial=0.0))
        if not gap <= TPS_CHECK_M_S:
            raise ValueError(f"the stored {name} TPS differs from its rebuild by {gap:.3g} "
                             f"m/s (more than {TPS_CHECK_M_S:g}): the file was altered or "
                             f"written by an incompatible windd")
    return tps


def tps_inputs(f_xy: np.ndarray, load: np.ndarray | None, f0: float, load_scale: float,
               load_range: tuple[float, float]) -> np.ndarray:
    """The TPS's input coordinates (M, d): the warped horizontal force (M, 2) N
    (:func:`warp_force`) and, when ``load_scale`` > 0, ``load_scale`` × (n − 1) with the
    load factor n (M,) (None: 1) held within ``load_range``."""
    w = warp_force(f_xy, f0)
    if load_scale <= 0.0:
        return w
    n = np.ones(len(w)) if load is None else np.asarray(load, float)
    return np.column_stack([w, load_scale * (np.clip(n, *load_range) - 1.0)])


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
    from windd.core.direction import drag_terms

    a, b = drag_terms(np.hypot(f_c[:, 0], f_c[:, 1]), np.hypot(ar_c[:, 0], ar_c[:, 1]))
    return float(2 * a * a / b) if b > 1e-9 and a > 0 else 0.0


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _bound(x: Any, default: float) -> float:
    """A stored bound (absent/null: ``default``, i.e. none)."""
    return default if x is None else float(x)


def _floats(xs: Any) -> tuple[float, ...]:
    return tuple(float(x) for x in xs)


def _form(form: str) -> str:
    if form not in FORMS:
        raise ValueError(f"form must be one of {FORMS}, got {form!r}")
    return form


def vertical_axis_of(meta: dict[str, Any]) -> VerticalAxis:
    """A model file's vertical axis (``ned`` where it records none); the body axis needs
    the body frame."""
    axis = str(meta.get("vertical_axis", DEFAULT_VERTICAL_AXIS))
    check_vertical_axis(str(meta.get("frame", DEFAULT_FRAME)), axis)
    return axis  # type: ignore[return-value]


def _frame(frame: str) -> str:
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    return frame
