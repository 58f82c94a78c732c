"""Online trim of the observer's zero-airspeed force bias (issue 8; off by default).

The observer's force at zero airspeed is not zero: accelerometer offset, thrust-curve error
and airframe asymmetry add a force fixed in the body, and it changes from flight to flight
(the simulator's and the paper's −0.2…−1.9 N). A calibration learns the offset of *its*
flights. When the operator marks a hover in still air (a MAVLink command or a CLI call to
the running daemon), :class:`BiasTrim` collects the observer force in the heading frame C
over the hover, checks that it really was a steady hover (ground speed, force steadiness,
duration) and returns the difference to the model's zero-airspeed force — bounded: a trim
larger than ``bound_n`` is refused (the airframe changed: recalibrate), never applied.
:func:`apply_trim` gives the model that reads the trimmed forces (the training forces moved
by the trim; the TPS is translation invariant, so λ and the fit are unchanged but for the
input warp). Pure: no clock, no I/O; the caller logs the :class:`TrimResult`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from windd.core.model_fit import fit_wind_model
from windd.core.tps import MAX_CENTRES
from windd.core.wind_model import WindModel


@dataclass(frozen=True)
class TrimParams:
    """Acceptance of a marked hover (units in the names)."""

    min_duration_s: float = 10.0
    max_speed_m_s: float = 0.3
    """Largest ground speed (horizontal and vertical) during the hover."""
    max_force_sd_n: float = 0.5
    """Largest SD of the observer force per axis over the hover."""
    bound_n: tuple[float, float, float] = (1.0, 1.0, 2.5)
    """Largest |trim| per axis (x, y in C; z) that is applied."""
    settle_s: float = 3.0
    """Discarded at the start of the mark (the observer settling after the last move)."""


@dataclass(frozen=True)
class TrimResult:
    """Outcome of one marked hover: ``accepted``; ``trim_n`` (3,) force to add to the
    model's training forces (C, N; zeros when refused); ``measured_n`` mean hover force;
    ``reason`` (empty when accepted); ``samples`` used; ``force_sd_n`` (3,)."""

    accepted: bool
    trim_n: tuple[float, float, float]
    measured_n: tuple[float, float, float]
    reason: str
    samples: int
    force_sd_n: tuple[float, float, float]

    def as_dict(self) -> dict:
        """For a structured log line."""
        return {"accepted": self.accepted, "trim_n": list(self.trim_n),
                "measured_n": list(self.measured_n), "reason": self.reason,
                "samples": self.samples, "force_sd_n": list(self.force_sd_n)}


def zero_airspeed_force(model: WindModel) -> np.ndarray:
    """The force (3,) in C (N) at which ``model`` reads zero relative airspeed: the
    horizontal root of the map started from its lowest-airspeed training points, and the
    vertical root of the polynomial."""
    t = model.table
    sp = np.linalg.norm(t.ar_c, axis=1)
    near = t.f_c[np.argsort(sp)[: max(3, len(sp) // 20)]].mean(axis=0)

    def resid(x: np.ndarray) -> np.ndarray:
        return np.asarray(model.predict1(float(x[0]), float(x[1]), float(x[2])))

    return least_squares(resid, near, x_scale=1.0).x


@dataclass
class BiasTrim:
    """Collects one marked still-air hover at a time (see the module doc)."""

    model: WindModel
    params: TrimParams = field(default_factory=TrimParams)
    _t0_us: int | None = None
    _f: list[tuple[float, float, float]] = field(default_factory=list)
    _moved: float = 0.0
    _last_us: int | None = None

    @property
    def active(self) -> bool:
        return self._t0_us is not None

    def start(self, time_us: int) -> None:
        """The operator marks the start of a still-air hover at ``time_us``."""
        self._t0_us, self._f, self._moved, self._last_us = int(time_us), [], 0.0, None

    def push(self, time_us: int, force_c: tuple[float, float, float],
             vel_n: tuple[float, float, float]) -> None:
        """One tick while marked: observer force in C (N) and ground velocity (NED m/s)."""
        if self._t0_us is None:
            return
        self._moved = max(self._moved, float(np.abs(vel_n).max()))
        if time_us - self._t0_us >= self.params.settle_s * 1e6 and all(map(math.isfinite,
                                                                          force_c)):
            self._f.append(tuple(float(x) for x in force_c))  # type: ignore[arg-type]
            self._last_us = int(time_us)

    def finish(self, time_us: int) -> TrimResult:
        """End of the marked hover: the trim, or why it is refused."""
        p = self.params
        f = np.asarray(self._f, float).reshape(-1, 3)
        t0 = self._t0_us
        self._t0_us = None
        zero3 = (0.0, 0.0, 0.0)
        if t0 is None:
            return TrimResult(False, zero3, zero3, "no hover was marked", 0, zero3)
        dur = (time_us - t0) / 1e6 - p.settle_s
        mean = tuple(float(x) for x in f.mean(axis=0)) if len(f) else zero3
        sd = tuple(float(x) for x in f.std(axis=0)) if len(f) else zero3

        def refuse(why: str) -> TrimResult:
            return TrimResult(False, zero3, mean, why, len(f), sd)  # type: ignore[arg-type]

        if dur < p.min_duration_s or len(f) < 2:
            return refuse(f"hover too short: {max(dur, 0):.1f} s after {p.settle_s:g} s of "
                          f"settling, need {p.min_duration_s:g} s")
        if self._moved > p.max_speed_m_s:
            return refuse(f"not a hover: ground speed reached {self._moved:.2f} m/s "
                          f"(limit {p.max_speed_m_s:g})")
        if max(sd) > p.max_force_sd_n:
            return refuse(f"force not steady (SD {max(sd):.2f} N > {p.max_force_sd_n:g} N): "
                          f"gusts? still air is required")
        trim = np.asarray(mean) - zero_airspeed_force(self.model)
        over = [k for k in range(3) if abs(trim[k]) > p.bound_n[k]]
        if over:
            return refuse("trim " + ", ".join(f"{'xyz'[k]} {trim[k]:+.2f} N" for k in over)
                          + " beyond the bound " + ", ".join(f"±{p.bound_n[k]:g}" for k in over)
                          + " N: the airframe or its sensors changed; recalibrate")
        return TrimResult(True, tuple(float(x) for x in trim), mean, "", len(f),  # type: ignore[arg-type]
                          sd)  # type: ignore[arg-type]


def apply_trim(model: WindModel, trim_n: tuple[float, float, float] | np.ndarray) -> WindModel:
    """The model for forces offset by ``trim_n`` (3,) N in C: refitted on the training
    forces + trim (same targets, noise and input warp; λ, K, J re-chosen by the same
    cross-validation, which a pure shift leaves unchanged without the warp). The direction
    model's zero-airspeed offset (hybrid form) is set to the trimmed zero of the map — the
    force the marked hover measured — rather than its own refitted intercept moved by the
    trim: the calibration's two estimates of its zero (the map's root, the drag law's
    intercept) differ by the calibration flight's force drift (≈ 0.1 N), and after a trim
    the hover's measurement is the better one for both."""
    t = model.table
    zero = zero_airspeed_force(model) + np.asarray(trim_n, float)
    table = dataclasses.replace(t, f_c=t.f_c + np.asarray(trim_n, float))
    fb = tuple(model.meta.get("force_bias_sd_n", (0.0, 0.0, 0.0)))
    out = fit_wind_model(table, model.vehicle, model.form, force_bias_sd_n=fb,  # type: ignore[arg-type]
                         warp=model.warp_f0 if model.warp_f0 > 0 else "off",
                         horizontal_input=model.meta.get("horizontal_input", "full"),
                         cv=model.meta.get("cv", "random"), frame=model.frame,
                         load=model.load_scale if model.load_scale > 0 else "off",
                         max_centres=model.meta.get("max_centres", MAX_CENTRES))
    meta = {**model.meta, **{k: v for k, v in out.meta.items() if k.startswith("cv_")},
            "bias_trim_n": [float(x) for x in np.asarray(trim_n, float)]}
    fields = {f: getattr(out, f) for f in out.__dataclass_fields__}
    if out.direction is not None:
        fields["direction"] = dataclasses.replace(
            out.direction, offset=(float(zero[0]), float(zero[1])))
        meta["direction"] = fields["direction"].to_meta()
    return WindModel(**{**fields, "meta": meta})
