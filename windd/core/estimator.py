"""The wind estimator: observer → heading frame → force-to-wind map → wind triangle → filter.

One :class:`WindEstimator` serves the daemon (``step`` per 50 Hz tick), replay and
calibration (``run_batch`` over a whole log); the two give the same numbers to 1e-9.

Wind triangle (seed issue 4): with A_r = A_w − v, the wind is A_w = A_r + v (the paper's
"A_w = A_r − ṗ" would report −2v for a vehicle moving at v in still air). Lag matching
(DESIGN.md): the force estimate describes the airflow of about m/k seconds ago, so by
default the velocity added in the triangle passes through the same observer dynamics
(``lag_matching=True``) and both go through the dynamic filter together; with
``lag_matching=False`` the paper's form is used: filtered A_r plus the present velocity.

Validity: a tick is valid when its inputs are usable, a model is loaded, the estimator
has run for ``warmup_s`` since its last reset and the wind is physically plausible (within
``wind_h_max_m_s`` horizontally and ``wind_v_max_m_s`` vertically; beyond that it is flagged
IMPLAUSIBLE and not valid, whatever the map extrapolated). The estimator resets on a
REBOOT-flagged sample, on time going backwards, and on a gap of more than ``max_gap_s``
between usable samples; after a reset the observers and the dynamic filter start warm (the
running mean of their inputs until it would weigh them less than the filter does:
:class:`~windd.core.observer.ForceObserver`), so the first valid estimate does not carry
one noisy sample that the filters forget only with their time constants. An unusable
sample leaves every state untouched; nothing non-finite enters it.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from enum import IntFlag

import numpy as np

from windd.core import frames
from windd.core.dynamic_filter import FilterSchedule, scheduled_filter_batch
from windd.core.observer import (
    ForceObserver,
    first_order_batch,
    measured_force,
    measured_force_batch,
    observer_alpha,
)
from windd.core.telemetry import Sample, SampleBatch, SampleFlag
from windd.core.thrust import ThrustModel
from windd.core.wind_model import WindModel

NAN3 = (math.nan, math.nan, math.nan)


class ModelMismatchError(ValueError):
    """The model was calibrated with other estimator settings than the ones given."""


class EstimateFlag(IntFlag):
    """State of one estimate; ``valid`` ⇔ none of NO_MODEL, INPUT_INVALID, WARMING_UP,
    IMPLAUSIBLE."""

    OK = 0
    NO_MODEL = 1
    INPUT_INVALID = 2
    WARMING_UP = 4
    EXTRAPOLATED = 8
    """Force outside the calibrated range: still reported, σ grown, flag set."""
    RESET = 16
    """This tick started the estimator afresh."""
    IMPLAUSIBLE = 32
    """The wind is beyond physical bounds (EstimatorParams.wind_h_max_m_s / wind_v_max_m_s)
    or not finite: never valid."""


_INVALIDATING = (EstimateFlag.NO_MODEL | EstimateFlag.INPUT_INVALID | EstimateFlag.WARMING_UP
                 | EstimateFlag.IMPLAUSIBLE)
FORMS = (None, "vector", "scalar", "hybrid")
"""Accepted values of EstimatorParams.form (None: the model's own)."""


@dataclass(frozen=True)
class EstimatorParams:
    """Everything the estimator needs besides the model. Units in the names."""

    mass_kg: float
    gains_kg_s: tuple[float, float, float]
    thrust: ThrustModel
    dt_s: float = 0.02
    schedule: FilterSchedule = field(default_factory=FilterSchedule)
    lag_matching: bool = True
    form: str | None = None
    """Horizontal form override ("vector" | "scalar" | "hybrid"); None = the model's own."""
    max_gap_s: float = 0.5
    warmup_s: float = 2.0
    horizontal_input: str = "full"
    """"full": R (m a_imu + u_f e3), the paper's; "thrust-free": the horizontal force without
    the body-z component the thrust model enters (see observer.measured_force_batch)."""
    wind_h_max_m_s: float = 40.0
    """Largest plausible horizontal wind speed, m/s (a multirotor does not fly in more); a
    larger estimate is flagged IMPLAUSIBLE, never valid."""
    wind_v_max_m_s: float = 10.0
    """Largest plausible |vertical wind|, m/s (strong thermals and downbursts reach a few m/s
    near the ground); a larger estimate is flagged IMPLAUSIBLE, never valid."""

    def __post_init__(self) -> None:
        if self.form not in FORMS:
            raise ValueError(f"form: expected one of {', '.join(map(str, FORMS[1:]))} (or "
                             f"None for the model's own), got {self.form!r}")
        if not (self.wind_h_max_m_s > 0 and self.wind_v_max_m_s > 0):
            raise ValueError("wind_h_max_m_s and wind_v_max_m_s must be > 0, got "
                             f"{self.wind_h_max_m_s!r}, {self.wind_v_max_m_s!r}")


@dataclass(frozen=True, slots=True)
class Estimate:
    """One tick's result. NED, m/s, "towards"; NaN wherever not ``valid``.

    ``wind_n``: A_w; ``air_rel_n``: filtered A_r = A_w − v; ``force_c``: observer force in
    the heading frame C (N; known whenever the inputs were usable); ``sigma_h``: 1-σ per
    horizontal axis, ``sigma_v``: vertical 1-σ (m/s).
    """

    time_us: int
    wind_n: tuple[float, float, float]
    air_rel_n: tuple[float, float, float]
    force_c: tuple[float, float, float]
    sigma_h: float
    sigma_v: float
    flags: EstimateFlag

    @property
    def valid(self) -> bool:
        """True when the wind is a current estimate."""
        return not (int(self.flags) & _BAD)

    @property
    def speed_h(self) -> float:
        """Horizontal wind speed (m/s)."""
        return math.hypot(self.wind_n[0], self.wind_n[1])

    @property
    def dir_from_deg(self) -> float:
        """Direction the wind comes from (deg clockwise from north), for display."""
        return frames.direction_from_deg(self.wind_n[0], self.wind_n[1])


@dataclass(frozen=True)
class EstimateBatch:
    """Columnar estimates: ``time_us`` (N,), ``wind_n``/``air_rel_n``/``force_c`` (N, 3),
    ``sigma_h``/``sigma_v`` (N,), ``flags`` (N,) EstimateFlag bits, ``valid`` (N,) bool."""

    time_us: np.ndarray
    wind_n: np.ndarray
    air_rel_n: np.ndarray
    force_c: np.ndarray
    sigma_h: np.ndarray
    sigma_v: np.ndarray
    flags: np.ndarray
    valid: np.ndarray

    def __len__(self) -> int:
        return len(self.time_us)


_REBOOT = int(SampleFlag.REBOOT)
_BAD = int(_INVALIDATING)
_RESET, _WARM, _NOMODEL, _EXTRAP, _IMPLAUSIBLE = (int(f) for f in (
    EstimateFlag.RESET, EstimateFlag.WARMING_UP, EstimateFlag.NO_MODEL, EstimateFlag.EXTRAPOLATED,
    EstimateFlag.IMPLAUSIBLE))


class WindEstimator:
    """Streaming and batch wind estimation with one set of parameters and one model."""

    def __init__(self, params: EstimatorParams, model: WindModel | None = None):
        self.params = params
        self._alpha_obs = observer_alpha(params.mass_kg, params.gains_kg_s, params.dt_s)
        self._obs = ForceObserver(params.mass_kg, params.gains_kg_s, params.dt_s,
                                  warm_start=True)
        self._vobs = ForceObserver(params.mass_kg, params.gains_kg_s, params.dt_s,
                                   warm_start=True)
        if params.horizontal_input not in ("full", "thrust-free"):
            raise ValueError(f"horizontal_input must be full or thrust-free, "
                             f"got {params.horizontal_input!r}")
        self._thrust_free = params.horizontal_input == "thrust-free"
        self.set_model(model)
        self.reset()

    def set_model(self, model: WindModel | None) -> None:
        """Use ``model`` from the next step on, keeping the observer and filter state (for an
        online bias trim: the same airframe's model with moved training forces)."""
        trained = model.meta.get("horizontal_input", "full") if model else None
        if model is not None and trained != self.params.horizontal_input:
            raise ModelMismatchError(f"the model was calibrated with horizontal_input {trained!r}, "
                             f"the estimator is set to {self.params.horizontal_input!r}")
        form = self.params.form or (model.form if model else "vector")
        if model is not None and form == "hybrid" and model.direction is None:
            raise ModelMismatchError("the hybrid form needs a model with a direction model "
                                     "(fit_wind_model or a model file of schema ≥ 1 gives one)")
        self.model = model
        self._form = form
        self._sigma_h = model.sigma_h_table(self._form) if model else None

    def reset(self) -> None:
        """Forget all state; the next usable sample starts afresh."""
        self._obs.reset()
        self._vobs.reset()
        self._y: tuple[float, float, float] | None = None
        self._ny = 0
        self._last_us: int | None = None
        self._start_us = 0
        self._pending_reset = False

    # -- streaming ---------------------------------------------------------------------
    def step(self, s: Sample) -> Estimate:
        """Absorb one tick's sample and return the estimate for that tick."""
        p = self.params
        sflags = int(s.flags)
        if sflags & _REBOOT:
            self._pending_reset = True
        q = s.q
        # One sum carries any NaN or Inf of the inputs (and overflows on absurd values).
        total = sum(q) + sum(s.accel_b) + sum(s.vel_n) + sum(s.thrust)
        usable = (
            sflags == 0
            and math.isfinite(total)
            and 0.25 < q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] < 2.25
        )
        if usable:
            dcm = frames.quat_to_dcm(*s.q)
            f_meas = measured_force(dcm, s.accel_b, p.thrust.total(s.thrust), p.mass_kg,
                                    self._thrust_free)
            usable = math.isfinite(f_meas[0] + f_meas[1] + f_meas[2])
        if not usable:
            return Estimate(s.time_us, NAN3, NAN3, NAN3, math.nan, math.nan,
                            EstimateFlag.INPUT_INVALID)

        flags = 0
        last = self._last_us
        if (self._pending_reset or last is None or s.time_us < last
                or s.time_us - last > p.max_gap_s * 1e6):
            self._obs.reset()
            self._vobs.reset()
            self._y = None
            self._ny = 0
            self._start_us = s.time_us
            self._pending_reset = False
            flags |= _RESET
        self._last_us = s.time_us

        fx, fy, fz = self._obs.step(f_meas)
        vf = self._vobs.step(s.vel_n)
        yaw = frames.yaw_of_dcm(dcm)
        cx, cy = frames.ned_to_heading(fx, fy, yaw)
        force_c = (cx, cy, fz)
        if s.time_us - self._start_us < p.warmup_s * 1e6:
            flags |= _WARM
        model = self.model
        if model is None:
            return Estimate(s.time_us, NAN3, NAN3, force_c, math.nan, math.nan,
                            EstimateFlag(flags | _NOMODEL))

        ax_c, ay_c, az = model.predict1(cx, cy, fz, self._form)
        an, ae = frames.heading_to_ned(ax_c, ay_c, yaw)
        speed = math.hypot(an, ae)
        x = (an + vf[0], ae + vf[1], az + vf[2]) if p.lag_matching else (an, ae, az)
        y = self._y
        self._ny += 1
        if y is None:
            y = x
        else:
            a = p.schedule.alpha1(speed, p.dt_s)
            w = 1.0 / self._ny  # warm start, as the observers (ForceObserver)
            if w > a:
                a = w
            y = (y[0] + a * (x[0] - y[0]), y[1] + a * (x[1] - y[1]), y[2] + a * (x[2] - y[2]))
        self._y = y
        if p.lag_matching:
            wind = y
            air = (y[0] - vf[0], y[1] - vf[1], y[2] - vf[2])
        else:
            v = s.vel_n
            wind = (y[0] + v[0], y[1] + v[1], y[2] + v[2])
            air = y
        if model.range.outside1(cx, cy, fz):
            flags |= _EXTRAP
        # "not <=" also catches NaN (an overflowed map or filter)
        if (not math.hypot(wind[0], wind[1]) <= p.wind_h_max_m_s
                or not abs(wind[2]) <= p.wind_v_max_m_s):
            flags |= _IMPLAUSIBLE
        if flags & _BAD:
            return Estimate(s.time_us, NAN3, NAN3, force_c, math.nan, math.nan,
                            EstimateFlag(flags))
        sig_h = self._sigma_h.eval1(speed)  # type: ignore[union-attr]
        sig_v = model.sigma_v.eval1(abs(az))
        return Estimate(s.time_us, wind, air, force_c, sig_h, sig_v, EstimateFlag(flags))

    # -- batch -------------------------------------------------------------------------
    def run_batch(self, b: SampleBatch) -> EstimateBatch:
        """The estimates of ``step`` over every sample of ``b``, from a fresh state.

        Leaves this estimator's streaming state untouched.
        """
        p = self.params
        n = len(b)
        q = np.asarray(b.q, float)
        flags_in = np.asarray(b.flags, np.int64)
        qn2 = np.einsum("ij,ij->i", q, q)
        # As in step(): one sum per row carries any NaN or Inf (row sums as products with
        # ones: much faster than .all(axis=1) over boolean arrays).
        with np.errstate(all="ignore"):
            total = sum(np.asarray(x, float) @ np.ones(np.shape(x)[1])
                        for x in (q, b.accel_b, b.vel_n, b.thrust))
        usable = (flags_in == 0) & np.isfinite(total) & (qn2 > 0.25) & (qn2 < 2.25)
        idx = np.flatnonzero(usable)
        dcm = frames.quat_to_dcm_batch(q[idx]) if len(idx) else np.zeros((0, 3, 3))
        with np.errstate(all="ignore"):
            f_meas = measured_force_batch(dcm, b.accel_b[idx],
                                          p.thrust.total_batch(b.thrust[idx]), p.mass_kg,
                                          self._thrust_free)
        ok = np.isfinite(f_meas).all(axis=1)
        idx, dcm, f_meas = idx[ok], dcm[ok], f_meas[ok]

        flags = np.full(n, int(EstimateFlag.INPUT_INVALID), np.int64)
        flags[idx] = 0
        t = np.asarray(b.time_us, np.int64)
        tu = t[idx]
        # Segment starts: the first usable sample, and any usable sample after a reboot
        # flag (on any sample since the previous usable one), a backwards step, or a gap.
        reboot_seen = np.cumsum((flags_in & int(SampleFlag.REBOOT)) != 0)
        starts = np.zeros(len(idx), bool)
        if len(idx):
            starts[0] = True
            dt = np.diff(tu)
            rb = reboot_seen[idx]
            starts[1:] = (dt < 0) | (dt > p.max_gap_s * 1e6) | (rb[1:] != rb[:-1])
        seg_id = np.cumsum(starts) - 1
        flags[idx[starts]] |= int(EstimateFlag.RESET)
        seg_start_t = tu[starts][seg_id] if len(idx) else tu
        warming = (tu - seg_start_t) < p.warmup_s * 1e6
        flags[idx[warming]] |= int(EstimateFlag.WARMING_UP)

        bounds = np.append(np.flatnonzero(starts), len(idx))
        f_hat = np.empty_like(f_meas)
        v_f = np.empty((len(idx), 3))
        vel = np.asarray(b.vel_n, float)[idx]
        for s0, s1 in itertools.pairwise(bounds):
            f_hat[s0:s1] = first_order_batch(f_meas[s0:s1], self._alpha_obs, warm_start=True)
            v_f[s0:s1] = first_order_batch(vel[s0:s1], self._alpha_obs, warm_start=True)
        yaw = frames.yaw_of_dcm_batch(dcm)
        force_c = np.empty_like(f_hat)
        force_c[:, :2] = frames.ned_to_heading_batch(f_hat[:, :2], yaw)
        force_c[:, 2] = f_hat[:, 2]

        out_force = np.full((n, 3), np.nan)
        out_force[idx] = force_c
        wind = np.full((n, 3), np.nan)
        air = np.full((n, 3), np.nan)
        sig_h = np.full(n, np.nan)
        sig_v = np.full(n, np.nan)
        model = self.model
        if model is None:
            flags[idx] |= int(EstimateFlag.NO_MODEL)
        else:
            ar_c = model.predict(force_c, self._form)
            ar_n = np.empty_like(ar_c)
            ar_n[:, :2] = frames.heading_to_ned_batch(ar_c[:, :2], yaw)
            ar_n[:, 2] = ar_c[:, 2]
            speed = np.hypot(ar_n[:, 0], ar_n[:, 1])
            x = ar_n + v_f if p.lag_matching else ar_n
            alpha = p.schedule.alpha(speed, p.dt_s)
            y = np.empty_like(x)
            for s0, s1 in itertools.pairwise(bounds):
                warm = 1.0 / np.arange(1, s1 - s0 + 1)  # the warm start of step()
                y[s0:s1] = scheduled_filter_batch(x[s0:s1], np.maximum(alpha[s0:s1], warm))
            if p.lag_matching:
                w, a_rel = y, y - v_f
            else:
                w, a_rel = y + vel, y
            ext = model.range.outside(force_c)
            flags[idx[ext]] |= int(EstimateFlag.EXTRAPOLATED)
            with np.errstate(invalid="ignore"):
                implausible = ~((np.hypot(w[:, 0], w[:, 1]) <= p.wind_h_max_m_s)
                                & (np.abs(w[:, 2]) <= p.wind_v_max_m_s))
            flags[idx[implausible]] |= _IMPLAUSIBLE
            good = (flags[idx] & int(_INVALIDATING)) == 0
            gi = idx[good]
            wind[gi], air[gi] = w[good], a_rel[good]
            sig_h[gi] = self._sigma_h(speed[good])  # type: ignore[misc]
            sig_v[gi] = model.sigma_v(np.abs(ar_n[good, 2]))
        valid = (flags & int(_INVALIDATING)) == 0
        return EstimateBatch(t.copy(), wind, air, out_force, sig_h, sig_v, flags, valid)
