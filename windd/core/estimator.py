"""The wind estimator: observer → map frame → force-to-wind map → wind triangle → filter.

One :class:`WindEstimator` serves the daemon (``step`` per 50 Hz tick), replay and
calibration (``run_batch`` over a whole log, ``airflow_targets`` for the calibration's
lag-matched targets); ``step`` and ``run_batch`` give the same numbers to 1e-9.

Map frames (:data:`~windd.core.estimates.FRAMES`): ``body`` — the force and the airflow in
the body's x-y plane, lag-matched through the observer's own response
(:mod:`windd.core.body_frame`); ``heading`` — the paper's frame C, the NED force rotated by
the measured yaw. A model records the frame it was calibrated in.

Wind triangle: with A_r = A_w − v, the wind is A_w = A_r + v (the paper's
"A_w = A_r − ṗ" would report −2v for a vehicle moving at v in still air). Lag matching
(DESIGN.md): the force estimate describes the airflow of about m/k seconds ago, so by
default the velocity added in the triangle passes through the same observer dynamics
(``lag_matching=True``) and both go through the dynamic filter together; with
``lag_matching=False`` the paper's form is used: filtered A_r plus the present velocity.

Force offset (:mod:`windd.core.offset_tracker`): the force is corrected by the body-fixed
offset that a trim measured or that the in-flight offset filter learns
(``EstimatorParams.offset``); the offset's uncertainty enters σ through the map's slope.

Validity: a tick is valid when its inputs are usable, a model is loaded, the estimator
has run for ``warmup_s`` since its last reset and the wind is physically plausible (within
``wind_h_max_m_s`` horizontally and ``wind_v_max_m_s`` vertically; beyond that it is flagged
IMPLAUSIBLE and not valid, whatever the map extrapolated). The estimator resets on a
REBOOT-flagged sample (an autopilot reboot, :mod:`windd.core.reboot`: the force offset is
forgotten too), on a tick earlier than the previous one, and on a gap of more than
``max_gap_s`` between usable samples; after a reset the observers and the dynamic filter
start warm (the running mean of their inputs until it would weigh them less than the filter
does: :class:`~windd.core.observer.ChannelFilter`), so the first valid estimate does not
carry one noisy sample that the filters forget only with their time constants. An unusable
sample leaves every state untouched; nothing non-finite enters it.
"""

from __future__ import annotations

import math

from windd.core import body_frame as bf
from windd.core import frames
from windd.core.estimates import (
    FRAMES,
    INVALIDATING,
    Estimate,
    EstimateBatch,
    EstimateFlag,
    EstimatorParams,
    ModelMismatchError,
    heading_sigma_per_m_s,
)
from windd.core.estimator_batch import BatchEstimation, map_rows, vertical_wind_of
from windd.core.lag_sigma import LagSigma
from windd.core.modes import (
    DEFAULT_FORM,
    DEFAULT_FRAME,
    DEFAULT_HORIZONTAL_INPUT,
    DEFAULT_VERTICAL_AXIS,
    HORIZONTAL_INPUTS,
    check_vertical_axis,
    one_of,
)
from windd.core.observer import (
    G0,
    ChannelFilter,
    measured_force,
    observer_alpha,
)
from windd.core.offset import OffsetParams, OffsetState, attitude_enters_force
from windd.core.offset_tracker import OffsetTracker
from windd.core.telemetry import Sample, SampleFlag
from windd.core.trim import TrimParams, TrimResult
from windd.core.wind_model import WindModel

__all__ = ["Estimate", "EstimateBatch", "EstimateFlag", "EstimatorParams",
           "ModelMismatchError", "WindEstimator"]

NAN3 = (math.nan, math.nan, math.nan)
_REBOOT = int(SampleFlag.REBOOT)
_BAD = int(INVALIDATING)
_RESET, _WARM, _NOMODEL, _EXTRAP, _TILT, _IMPLAUSIBLE = (int(f) for f in (
    EstimateFlag.RESET, EstimateFlag.WARMING_UP, EstimateFlag.NO_MODEL,
    EstimateFlag.EXTRAPOLATED, EstimateFlag.TILT_LIMIT, EstimateFlag.IMPLAUSIBLE))


class WindEstimator(BatchEstimation):
    """Streaming and batch wind estimation with one set of parameters and one model
    (``step`` here, ``run_batch`` and ``airflow_targets`` in
    :class:`~windd.core.estimator_batch.BatchEstimation`)."""

    def __init__(self, params: EstimatorParams, model: WindModel | None = None):
        self.params = params
        self._alpha_obs = observer_alpha(params.mass_kg, params.gains_kg_s, params.dt_s)
        self._alpha_ch = bf.channel_alphas(self._alpha_obs)
        if params.horizontal_input not in HORIZONTAL_INPUTS:
            raise ValueError(f"horizontal_input must be {one_of(HORIZONTAL_INPUTS)}, "
                             f"got {params.horizontal_input!r}")
        if params.frame is not None and params.frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {params.frame!r}")
        self._thrust_free = params.horizontal_input == "thrust-free"
        a = self._alpha_obs
        self._obs = ChannelFilter(a, warm_start=True)       # heading frame: NED force
        self._vobs = ChannelFilter(a, warm_start=True)      # heading frame: NED velocity
        self._lobs = ChannelFilter(a[2:], warm_start=True)  # heading frame: load factor
        self._chf = ChannelFilter(self._alpha_ch, warm_start=True)  # body frame: all
        self._lag = LagSigma(params.schedule, params.mass_kg / min(params.gains_kg_s),
                             params.dt_s)
        self.frame = params.frame or DEFAULT_FRAME
        self._vbody = params.vertical_axis == "body"
        self._off = OffsetTracker((params.offset or OffsetParams()).for_force(
            attitude_enters_force(self.frame, params.horizontal_input)), params.dt_s)
        self.set_model(model)
        self.reset()

    def set_model(self, model: WindModel | None) -> None:
        """Use ``model`` from the next step on, keeping the observer and filter state (for an
        online bias trim: the same airframe's model with moved training forces)."""
        p = self.params
        frame = p.frame or (model.frame if model is not None else self.frame)
        if model is not None and model.frame != frame:
            raise ModelMismatchError(f"the model was calibrated in the {model.frame!r} frame, "
                                     f"the estimator is set to {frame!r}")
        if model is not None and frame == "heading":
            trained = model.meta.get("horizontal_input", DEFAULT_HORIZONTAL_INPUT)
            if trained != p.horizontal_input:
                raise ModelMismatchError(
                    f"the model was calibrated with horizontal_input {trained!r}, the "
                    f"estimator is set to {p.horizontal_input!r}")
        axis = p.vertical_axis or (model.vertical_axis if model is not None
                                   else ("body" if self._vbody else DEFAULT_VERTICAL_AXIS))
        if model is not None and model.vertical_axis != axis:
            raise ModelMismatchError(f"the model's vertical axis is {model.vertical_axis!r}, "
                                     f"the estimator is set to {axis!r}")
        try:
            check_vertical_axis(frame, axis)
        except ValueError as exc:
            raise ModelMismatchError(str(exc)) from None
        form = p.form or (model.form if model else DEFAULT_FORM)
        if model is not None and form == "hybrid" and model.direction is None:
            raise ModelMismatchError("the hybrid form needs a model with a direction model "
                                     "(fit_wind_model or a model file of schema ≥ 1 gives one)")
        off = (p.offset or OffsetParams()).for_force(
            attitude_enters_force(frame, p.horizontal_input))
        vbody = axis == "body"
        if frame != self.frame or off != self._off.params or vbody != self._vbody:
            self.frame = frame
            self._vbody = vbody
            self._off = OffsetTracker(off, p.dt_s)
            self.reset()
        self.model = model
        self._form = form
        self._sigma_h = model.sigma_h_table(self._form) if model else None
        self._live_bias = bool(model is not None and model.meta.get("sigma_bias") == "live")
        self._sv_3d = bool(model is not None and model.meta.get("sigma_v_by") == "airspeed")
        self._lag_on = bool(model is not None and model.meta.get("sigma_lag"))
        self._heading_k = heading_sigma_per_m_s(self.params.heading_sd_deg)

    def reset(self) -> None:
        """Forget all state; the next usable sample starts afresh (a trim's offset stays)."""
        for f in (self._obs, self._vobs, self._lobs, self._chf, self._lag):
            f.reset()
        self._off.reset(reboot=True)
        self._y: tuple[float, float, float] | None = None
        self._ny = 0
        self._last_us: int | None = None
        self._start_us = 0
        self._k = 0
        self._pending_reset = False
        self._reboot = False

    def nonfinite_state(self) -> list[tuple[str, tuple[float, ...]]]:
        """The parts of the streaming state holding a NaN or ±Inf, as (name, values): the
        observers (force, velocity, load), the body-frame channels and the dynamic filter.
        Empty when all is finite."""
        parts = (("observer", self._obs.y), ("velocity observer", self._vobs.y),
                 ("load observer", self._lobs.y), ("body-frame channels", self._chf.y),
                 ("dynamic filter", self._y))
        return [(n, tuple(v)) for n, v in parts
                if v is not None and not all(math.isfinite(x) for x in v)]

    # -- the force offset ----------------------------------------------------------------
    def set_offset(self, b_n: tuple[float, float, float],
                   sd_n: tuple[float, float] = (0.02, 0.02)) -> None:
        """Correct the force by ``b_n`` (map frame x, y; z; N) from now on (a trim), with
        1-σ ``sd_n`` (x, y) — the in-flight filter, when enabled, goes on from there."""
        self._off.set_offset(b_n, sd_n)

    def clear_offset(self) -> None:
        """Back to the calibration's own zero."""
        self._off.clear_offset()

    def offset_state(self) -> OffsetState:
        """The offset now: b (N), its covariance, whether it is learning, updates so far."""
        return self._off.state()

    @property
    def trim_active(self) -> bool:
        return self._off.trim.active

    def trim_start(self, time_us: int, params: TrimParams | None = None) -> None:
        """The operator marks the start of a trim hover (still air, or turning ≥ 360°)."""
        self._off.trim_start(time_us, params)

    def trim_finish(self, time_us: int) -> TrimResult:
        """End of the marked hover; an accepted trim is applied at once (needs a model)."""
        if self.model is None:
            self._off.trim.finish(time_us, None, self.params.dt_s)  # type: ignore[arg-type]
            return TrimResult(False, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), "no model loaded", 0,
                              (0.0, 0.0, 0.0))
        return self._off.trim_finish(time_us, self.model)

    def _sigma_h1(self, speed: float) -> float:
        sig = self._sigma_h.eval1(speed)  # type: ignore[union-attr]
        if self._live_bias:
            sig = math.hypot(sig, self._off.sigma())
        if self._heading_k:
            sig = math.hypot(sig, self._heading_k * speed)
        return sig

    # -- streaming ---------------------------------------------------------------------
    def step(self, s: Sample) -> Estimate:
        """Absorb one tick's sample and return the estimate for that tick."""
        p = self.params
        sflags = int(s.flags)
        if sflags & _REBOOT:
            self._pending_reset = self._reboot = True
        q = s.q
        # One sum carries any NaN or Inf of the inputs (and overflows on absurd values).
        total = sum(q) + sum(s.accel_b) + sum(s.vel_n) + sum(s.thrust)
        usable = (
            sflags == 0
            and math.isfinite(total)
            and 0.25 < q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] < 2.25
        )
        body = self.frame == "body"
        if usable:
            dcm = frames.quat_to_dcm(*s.q)
            u = p.thrust.total(s.thrust)
            if body:
                raw = bf.raw_channels1(dcm, s.accel_b, u, s.vel_n, p.mass_kg)
                usable = math.isfinite(sum(raw))
            else:
                f_meas = measured_force(dcm, s.accel_b, u, p.mass_kg, self._thrust_free)
                usable = math.isfinite(f_meas[0] + f_meas[1] + f_meas[2])
        if not usable:
            return Estimate(s.time_us, NAN3, NAN3, NAN3, math.nan, math.nan,
                            EstimateFlag.INPUT_INVALID)

        flags = 0
        last = self._last_us
        if (self._pending_reset or last is None or s.time_us < last
                or s.time_us - last > p.max_gap_s * 1e6):
            for f in (self._obs, self._vobs, self._lobs, self._chf, self._lag):
                f.reset()
            self._off.reset(reboot=self._reboot)
            self._y = None
            self._ny = 0
            self._start_us = s.time_us
            self._k = 0
            self._pending_reset = self._reboot = False
            flags |= _RESET
        else:
            self._k += 1
        self._last_us = s.time_us

        yaw = frames.yaw_of_dcm(dcm)
        ch = None
        if body:
            ch = self._chf.step(raw)
            force_c = (ch[0], ch[1], ch[bf.F_BZ] if self._vbody else ch[2])
            load = ch[12]
            vf = (ch[13], ch[14], ch[11])
        else:
            fx, fy, fz = self._obs.step(f_meas)
            vf = tuple(self._vobs.step(s.vel_n))
            load = self._lobs.step((-s.accel_b[2] / G0,))[0]
            cx, cy = frames.ned_to_heading(fx, fy, yaw)
            force_c = (cx, cy, fz)
        warming = s.time_us - self._start_us < p.warmup_s * 1e6
        if warming:
            flags |= _WARM
        off = self._off
        off.heading(yaw)
        model = self.model
        if model is None:
            off.trim.push(s.time_us, force_c, s.vel_n, yaw)
            return Estimate(s.time_us, NAN3, NAN3, force_c, math.nan, math.nan,
                            EstimateFlag(flags | _NOMODEL), load)

        meas = None
        if off.is_update(self._k, warming):
            rows, rz, vb = map_rows(ch, yaw, vf)  # type: ignore[arg-type]
            meas, (ax_c, ay_c, az) = off.reading(
                model, self._form, force_c, load, rows, rz, vb,
                vertical_wind_of(ch, vf[2], self._vbody), yaw, self._sigma_h)  # type: ignore[arg-type]
            off.absorb(meas, s.time_us)
        else:
            ax_c, ay_c, az = model.predict1(*off.corrected(*force_c), self._form, load)
        off.trim.push(s.time_us, force_c, s.vel_n, yaw, meas)
        speed = math.hypot(ax_c, ay_c)
        if body:
            x = bf.solve_wind1(ch if p.lag_matching else raw, ax_c, ay_c, az, p.lag_matching,
                               self._vbody)
            if x is None:
                return Estimate(s.time_us, NAN3, NAN3, force_c, math.nan, math.nan,
                                EstimateFlag(flags | _TILT), load)
        else:
            an, ae = frames.heading_to_ned(ax_c, ay_c, yaw)
            x = (an + vf[0], ae + vf[1], az + vf[2]) if p.lag_matching else (an, ae, az)
        y = self._y
        self._ny += 1
        if y is None:
            y = x
        else:
            a = p.schedule.alpha1(speed, p.dt_s)
            w = 1.0 / self._ny  # warm start, as the observers (ChannelFilter)
            if w > a:
                a = w
            y = (y[0] + a * (x[0] - y[0]), y[1] + a * (x[1] - y[1]), y[2] + a * (x[2] - y[2]))
        self._y = y
        lag_h, lag_v = self._lag.step(y, speed) if self._lag_on else (0.0, 0.0)
        if p.lag_matching:
            wind = y
            air = (y[0] - vf[0], y[1] - vf[1], y[2] - vf[2])
        else:
            v = s.vel_n
            wind = (y[0] + v[0], y[1] + v[1], y[2] + v[2])
            air = y
        fc = off.corrected(*force_c)
        grow_h, grow_v, flagged = model.extrapolation1(*fc, load)
        if flagged:
            flags |= _EXTRAP
        # "not <=" also catches NaN (an overflowed map or filter)
        if (not math.hypot(wind[0], wind[1]) <= p.wind_h_max_m_s
                or not abs(wind[2]) <= p.wind_v_max_m_s):
            flags |= _IMPLAUSIBLE
        if flags & _BAD:
            return Estimate(s.time_us, NAN3, NAN3, force_c, math.nan, math.nan,
                            EstimateFlag(flags), load)
        sig_h = self._sigma_h1(speed)
        hold = model.load_hold_sigma1(*fc, self._form, load)
        if hold > 0.0:
            sig_h = math.hypot(sig_h, hold)
        sig_v = model.sigma_v.eval1(math.sqrt(speed * speed + az * az) if self._sv_3d
                                    else abs(az))
        if self._live_bias:
            sig_v = math.hypot(sig_v, off.sigma_v())
        if self._lag_on:
            sig_h = math.sqrt(sig_h * sig_h + lag_h)
            sig_v = math.sqrt(sig_v * sig_v + lag_v)
        sig_h *= grow_h
        sig_v *= grow_v
        return Estimate(s.time_us, wind, air, force_c, sig_h, sig_v, EstimateFlag(flags), load)
