"""The operator's trim of the force offset: a marked hover, in still air or turning.

The observer's force at zero airspeed is not zero: accelerometer offset, the attitude
estimate's level error and airframe asymmetry add a force fixed in the body, and it changes
from flight to flight (0.1–0.3 N). When the operator marks a hover (a MAVLink command, the
control socket, or ``windd replay --bias-trim``), :class:`TrimCollector` gathers the
observer force over it and, at the finish, measures the offset one of two ways:

* **rotation** — the vehicle turned its heading by at least ``rotation_min_deg`` during the
  mark (a 360° yaw over 20–60 s): a least-squares fit of a constant wind and a body-fixed
  offset (:func:`windd.core.offset.solve_rotation`) separates them, in any steady wind;
* **still air** — otherwise the mean force minus the map's zero-airspeed force
  (:func:`zero_airspeed_force`); right only if the air really was still.

Either is checked (duration, ground speed, force steadiness for still air) and bounded (a
trim beyond ``bound_n`` is refused: the airframe changed, recalibrate; by default
:data:`~windd.core.offset.BOUND_PRIOR_SDS` SDs of the vehicle's offset prior, at least
:data:`MIN_TRIM_BOUND_N`); the estimator then subtracts it from the force before the map
(:meth:`WindEstimator.set_offset`). Pure: no clock, no I/O; the caller logs the
:class:`TrimResult`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from windd.core.offset import bound_from_prior, heading_range_deg, solve_rotation
from windd.core.wind_model import WindModel

MIN_TRIM_BOUND_N = (1.0, 1.0, 2.5)
"""The default trim bound's floor (N; x, y map frame; z), which the prior's
:data:`~windd.core.offset.BOUND_PRIOR_SDS` SDs widen on a heavy airframe."""


@dataclass(frozen=True)
class TrimParams:
    """Acceptance of a marked hover (units in the names)."""

    min_duration_s: float = 10.0
    max_speed_m_s: float = 0.3
    """Largest ground speed (horizontal and vertical) during the hover."""
    max_force_sd_n: float = 0.5
    """Largest SD of the observer force per axis over a still-air hover."""
    bound_n: tuple[float, float, float] | None = None
    """Largest |trim| per axis (x, y in the map frame; z) that is applied; None:
    :meth:`bounds` from the vehicle's prior."""
    settle_s: float = 3.0
    """Discarded at the start of the mark (the observer settling after the last move)."""
    rotation_min_deg: float = 330.0
    """Heading turned within the mark from which it is a rotation trim. Below a full turn on
    purpose: an operator's "full turn" measures 355–365°, and 330° already separates a
    constant wind from a body-fixed offset well (the fit's covariance says how well)."""
    rotation_min_s: float = 20.0
    """Shortest rotation trim (s, after settling): slower turns average the turbulence."""
    rotation_vertical_max_wind_m_s: float = 1.0
    """A rotation trim sets the vertical offset only when the wind it found is below this
    (m/s). In more wind the mean vertical force holds the airspeed's own vertical force
    (about −1.3 N at 3.5 m/s on an M300), which no turn separates from an offset, so the
    vertical offset is left at zero (``vertical_trimmed`` False)."""

    def bounds(self, prior_sd_n: tuple[float, float, float] | None) -> tuple[float, ...]:
        """The bound per axis (N): ``bound_n``, or
        :func:`~windd.core.offset.bound_from_prior` of the vehicle's offset prior
        ``prior_sd_n`` (N; x, y, z) with :data:`MIN_TRIM_BOUND_N` as the floor (the floor
        alone without a prior)."""
        if self.bound_n is not None:
            return self.bound_n
        if prior_sd_n is None:
            return MIN_TRIM_BOUND_N
        return tuple(bound_from_prior(sd, lo)
                     for lo, sd in zip(MIN_TRIM_BOUND_N, prior_sd_n, strict=True))


@dataclass(frozen=True)
class TrimResult:
    """Outcome of one marked hover: ``accepted``; ``trim_n`` (3,) the offset to subtract
    from the force (map frame x, y; z; N; zeros when refused); ``measured_n`` the mean hover
    force; ``reason`` (empty when accepted); ``samples`` used; ``force_sd_n`` (3,);
    ``kind`` "still-air" or "rotation"; ``sd_n`` (3,) 1-σ of the trim (x, y, z); ``wind_n``
    (2,) the wind during a rotation trim (NED m/s; NaN for still air);
    ``heading_range_deg`` turned during the mark; ``vertical_trimmed`` whether ``trim_n[2]``
    was measured (False for a rotation trim in wind: left at zero)."""

    accepted: bool
    trim_n: tuple[float, float, float]
    measured_n: tuple[float, float, float]
    reason: str
    samples: int
    force_sd_n: tuple[float, float, float]
    kind: str = "still-air"
    sd_n: tuple[float, ...] = (math.nan, math.nan, math.nan)
    wind_n: tuple[float, float] = (math.nan, math.nan)
    heading_range_deg: float = 0.0
    vertical_trimmed: bool = True

    def as_dict(self) -> dict:
        """For a structured log line and trims.json."""
        return {"accepted": self.accepted, "kind": self.kind, "trim_n": list(self.trim_n),
                "sd_n": [_num(x) for x in self.sd_n], "measured_n": list(self.measured_n),
                "wind_n": [_num(x) for x in self.wind_n],
                "heading_range_deg": self.heading_range_deg,
                "vertical_trimmed": self.vertical_trimmed, "reason": self.reason,
                "samples": self.samples, "force_sd_n": list(self.force_sd_n)}


def _num(x: float) -> float | None:
    return x if math.isfinite(x) else None


def zero_airspeed_force(model: WindModel) -> np.ndarray:
    """The force (3,) (map frame x, y; z; N) at which ``model`` reads zero relative
    airspeed: the horizontal root of the map started from its lowest-airspeed training
    points, and the vertical root of the polynomial."""
    from scipy.optimize import least_squares

    t = model.table
    sp = np.linalg.norm(t.ar_c, axis=1)
    near = t.f_c[np.argsort(sp)[: max(3, len(sp) // 20)]].mean(axis=0)

    def resid(x: np.ndarray) -> np.ndarray:
        return np.asarray(model.predict1(float(x[0]), float(x[1]), float(x[2])))

    return least_squares(resid, near, x_scale=1.0).x


@dataclass(frozen=True)
class Measurement:
    """One update tick's reading of the offset filter's model (:mod:`windd.core.offset`):
    ``rows`` (2, 2), ``y`` (2,) = rows · w + J b + noise (m/s), ``jac`` (2, 2), ``yaw`` rad."""

    rows: np.ndarray
    y: np.ndarray
    jac: np.ndarray
    yaw: float
    meas_sd_m_s: float


@dataclass
class TrimCollector:
    """Collects one marked hover at a time (see the module doc)."""

    params: TrimParams = field(default_factory=TrimParams)
    prior_sd_n: tuple[float, float, float] | None = None
    """The vehicle's offset prior (N; x, y map frame; z), for the default bound."""
    _t0_us: int | None = None
    _f: list[tuple[float, float, float]] = field(default_factory=list)
    _m: list[Measurement] = field(default_factory=list)
    _yaw: list[float] = field(default_factory=list)
    _moved: float = 0.0

    @property
    def active(self) -> bool:
        return self._t0_us is not None

    def start(self, time_us: int) -> None:
        """The operator marks the start of a hover at ``time_us``."""
        self._t0_us, self._f, self._m, self._yaw, self._moved = int(time_us), [], [], [], 0.0

    def push(self, time_us: int, force_c: tuple[float, float, float],
             vel_n: tuple[float, float, float], yaw: float,
             measurement: Measurement | None = None) -> None:
        """One tick while marked: the uncorrected observer force (map frame; N), ground
        velocity (NED m/s), yaw (rad) and, at the offset filter's update ticks, its
        measurement."""
        if self._t0_us is None:
            return
        self._moved = max(self._moved, float(np.abs(vel_n).max()))
        if time_us - self._t0_us < self.params.settle_s * 1e6:
            return
        if all(map(math.isfinite, force_c)) and math.isfinite(yaw):
            self._f.append(tuple(float(x) for x in force_c))  # type: ignore[arg-type]
            self._yaw.append(float(yaw))
        if measurement is not None:
            self._m.append(measurement)

    def finish(self, time_us: int, model: WindModel, dt_s: float) -> TrimResult:
        """End of the marked hover: the trim of ``model``, or why it is refused; ``dt_s``
        the tick (for the still-air trim's SD)."""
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
        turned = heading_range_deg(np.asarray(self._yaw))
        rotation = turned >= p.rotation_min_deg
        kind = "rotation" if rotation else "still-air"

        def refuse(why: str) -> TrimResult:
            return TrimResult(False, zero3, mean, why, len(f), sd, kind,  # type: ignore[arg-type]
                              heading_range_deg=turned)

        need = p.rotation_min_s if rotation else p.min_duration_s
        if dur < need or len(f) < 2:
            return refuse(f"hover too short: {max(dur, 0):.1f} s after {p.settle_s:g} s of "
                          f"settling, need {need:g} s")
        if self._moved > p.max_speed_m_s:
            return refuse(f"not a hover: ground speed reached {self._moved:.2f} m/s "
                          f"(limit {p.max_speed_m_s:g})")
        zero = zero_airspeed_force(model)
        wind = (math.nan, math.nan)
        vertical = True
        if rotation:
            if len(self._m) < 8:
                return refuse(f"a rotation trim needs the offset filter's readings; got "
                              f"{len(self._m)}")
            m = self._m
            r = solve_rotation(np.stack([x.rows for x in m]), np.stack([x.y for x in m]),
                               np.stack([x.jac for x in m]), np.array([x.yaw for x in m]),
                               float(np.median([x.meas_sd_m_s for x in m])))
            vertical = math.hypot(*r.wind) < p.rotation_vertical_max_wind_m_s
            n_eff = max(len(f) * dt_s / 0.5, 1.0)  # force samples ~0.5 s apart independent
            trim = np.array([r.b[0], r.b[1], mean[2] - zero[2] if vertical else 0.0])
            sd_xy = (math.sqrt(r.cov[0, 0]), math.sqrt(r.cov[1, 1]),
                     sd[2] / math.sqrt(n_eff) if vertical else math.nan)
            wind = r.wind
        else:
            if max(sd) > p.max_force_sd_n:
                return refuse(f"force not steady (SD {max(sd):.2f} N > {p.max_force_sd_n:g} "
                              f"N): gusts? still air is required, or turn through "
                              f"{p.rotation_min_deg:g}° during the mark")
            trim = np.asarray(mean) - zero
            n_eff = max(len(f) * dt_s / 0.5, 1.0)  # force samples ~0.5 s apart independent
            sd_xy = tuple(x / math.sqrt(n_eff) for x in sd)
        bound = p.bounds(self.prior_sd_n)
        over = [k for k in range(3) if abs(trim[k]) > bound[k]]
        if over:
            return refuse("trim " + ", ".join(f"{'xyz'[k]} {trim[k]:+.2f} N" for k in over)
                          + " beyond the bound " + ", ".join(f"±{bound[k]:.2f}" for k in over)
                          + " N: the airframe or its sensors changed; recalibrate")
        return TrimResult(True, tuple(float(x) for x in trim), mean, "", len(f),  # type: ignore[arg-type]
                          sd, kind, sd_xy, wind, turned,  # type: ignore[arg-type]
                          vertical_trimmed=vertical)
