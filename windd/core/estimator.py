"""The wind estimator: observer → map frame → force-to-wind map → wind triangle → filter.

One :class:`WindEstimator` serves the daemon (``step`` per 50 Hz tick), replay and
calibration (``run_batch`` over a whole log, ``airflow_targets`` for the calibration's
lag-matched targets); ``step`` and ``run_batch`` give the same numbers to 1e-9.

Map frames (:data:`~windd.core.estimates.FRAMES`): ``body`` — the force and the airflow in
the body's x-y plane, lag-matched through the observer's own response
(:mod:`windd.core.body_frame`); ``heading`` — the paper's frame C, the NED force rotated by
the measured yaw. A model records the frame it was calibrated in.

Wind triangle (seed issue 4): with A_r = A_w − v, the wind is A_w = A_r + v (the paper's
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
REBOOT-flagged sample, on time going backwards, and on a gap of more than ``max_gap_s``
between usable samples; after a reset the observers and the dynamic filter start warm (the
running mean of their inputs until it would weigh them less than the filter does:
:class:`~windd.core.observer.ChannelFilter`), so the first valid estimate does not carry
one noisy sample that the filters forget only with their time constants. An unusable
sample leaves every state untouched; nothing non-finite enters it.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from windd.core import body_frame as bf
from windd.core import frames
from windd.core.dynamic_filter import scheduled_filter_batch
from windd.core.estimates import (
    EXTRAPOLATION_SIGMA_FACTOR,
    FRAMES,
    INVALIDATING,
    Estimate,
    EstimateBatch,
    EstimateFlag,
    EstimatorParams,
    ModelMismatchError,
)
from windd.core.observer import (
    G0,
    ChannelFilter,
    first_order_batch,
    measured_force,
    measured_force_batch,
    observer_alpha,
)
from windd.core.offset import OffsetParams, OffsetState
from windd.core.offset_tracker import OffsetTracker
from windd.core.telemetry import Sample, SampleBatch, SampleFlag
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


class WindEstimator:
    """Streaming and batch wind estimation with one set of parameters and one model."""

    def __init__(self, params: EstimatorParams, model: WindModel | None = None):
        self.params = params
        self._alpha_obs = observer_alpha(params.mass_kg, params.gains_kg_s, params.dt_s)
        self._alpha_ch = bf.channel_alphas(self._alpha_obs)
        if params.horizontal_input not in ("full", "thrust-free"):
            raise ValueError(f"horizontal_input must be full or thrust-free, "
                             f"got {params.horizontal_input!r}")
        if params.frame is not None and params.frame not in FRAMES:
            raise ValueError(f"frame must be one of {FRAMES}, got {params.frame!r}")
        self._thrust_free = params.horizontal_input == "thrust-free"
        a = self._alpha_obs
        self._obs = ChannelFilter(a, warm_start=True)       # heading frame: NED force
        self._vobs = ChannelFilter(a, warm_start=True)      # heading frame: NED velocity
        self._lobs = ChannelFilter(a[2:], warm_start=True)  # heading frame: load factor
        self._chf = ChannelFilter(self._alpha_ch, warm_start=True)  # body frame: all
        self._off = OffsetTracker(params.offset or OffsetParams(), params.dt_s)
        self.frame = params.frame or "heading"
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
            trained = model.meta.get("horizontal_input", "full")
            if trained != p.horizontal_input:
                raise ModelMismatchError(
                    f"the model was calibrated with horizontal_input {trained!r}, the "
                    f"estimator is set to {p.horizontal_input!r}")
        form = p.form or (model.form if model else "vector")
        if model is not None and form == "hybrid" and model.direction is None:
            raise ModelMismatchError("the hybrid form needs a model with a direction model "
                                     "(fit_wind_model or a model file of schema ≥ 1 gives one)")
        if frame != self.frame:
            self.frame = frame
            self.reset()
        self.model = model
        self._form = form
        self._sigma_h = model.sigma_h_table(self._form) if model else None
        self._live_bias = bool(model is not None and model.meta.get("sigma_bias") == "live")
        self._sv_3d = bool(model is not None and model.meta.get("sigma_v_by") == "airspeed")

    def reset(self) -> None:
        """Forget all state; the next usable sample starts afresh (a trim's offset stays)."""
        for f in (self._obs, self._vobs, self._lobs, self._chf):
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

    def _rows(self, ch: list[float] | None, yaw: float, vf: tuple[float, float, float]
              ) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
        """NED → map-frame rows (2, 2), their down parts (2,), the filtered velocity in the
        map frame (2,)."""
        if ch is not None:
            return (np.array([[ch[3], ch[4]], [ch[6], ch[7]]]), (ch[5], ch[8]),
                    (ch[9], ch[10]))
        c, s_ = math.cos(yaw), math.sin(yaw)
        return (np.array([[c, s_], [-s_, c]]), (0.0, 0.0),
                (c * vf[0] + s_ * vf[1], -s_ * vf[0] + c * vf[1]))

    def _sigma_h1(self, speed: float) -> float:
        sig = self._sigma_h.eval1(speed)  # type: ignore[union-attr]
        if self._live_bias:
            sig = math.hypot(sig, self._off.sigma())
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
            for f in (self._obs, self._vobs, self._lobs, self._chf):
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
            force_c = (ch[0], ch[1], ch[2])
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
            rows, rz, vb = self._rows(ch, yaw, vf)  # type: ignore[arg-type]
            meas, (ax_c, ay_c, az) = off.reading(model, self._form, force_c, load, rows, rz,
                                                 vb, vf[2], yaw, self._sigma_h)  # type: ignore[arg-type]
            off.absorb(meas, s.time_us)
        else:
            ax_c, ay_c, az = model.predict1(*off.corrected(*force_c), self._form, load)
        off.trim.push(s.time_us, force_c, s.vel_n, yaw, meas)
        speed = math.hypot(ax_c, ay_c)
        if body:
            x = bf.solve_wind1(ch if p.lag_matching else raw, ax_c, ay_c, az, p.lag_matching)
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
        if p.lag_matching:
            wind = y
            air = (y[0] - vf[0], y[1] - vf[1], y[2] - vf[2])
        else:
            v = s.vel_n
            wind = (y[0] + v[0], y[1] + v[1], y[2] + v[2])
            air = y
        if model.outside1(*off.corrected(*force_c), load):
            flags |= _EXTRAP
        # "not <=" also catches NaN (an overflowed map or filter)
        if (not math.hypot(wind[0], wind[1]) <= p.wind_h_max_m_s
                or not abs(wind[2]) <= p.wind_v_max_m_s):
            flags |= _IMPLAUSIBLE
        if flags & _BAD:
            return Estimate(s.time_us, NAN3, NAN3, force_c, math.nan, math.nan,
                            EstimateFlag(flags), load)
        sig_h = self._sigma_h1(speed)
        sig_v = model.sigma_v.eval1(math.sqrt(speed * speed + az * az) if self._sv_3d
                                    else abs(az))
        if self._live_bias:
            sig_v = math.hypot(sig_v, off.sigma_v())
        if flags & _EXTRAP:
            sig_h *= EXTRAPOLATION_SIGMA_FACTOR
            sig_v *= EXTRAPOLATION_SIGMA_FACTOR
        return Estimate(s.time_us, wind, air, force_c, sig_h, sig_v, EstimateFlag(flags), load)

    # -- batch -------------------------------------------------------------------------
    def _front_batch(self, b: SampleBatch) -> dict:
        """Per-tick front end of ``run_batch``: usable ticks ``idx``, their DCMs, raw
        channels (body) or measured NED force (heading), segment ``bounds`` (positions in
        ``idx`` where the estimator starts afresh) and the input flags."""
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
        u = p.thrust.total_batch(b.thrust[idx])
        acc = np.asarray(b.accel_b, float)[idx]
        with np.errstate(all="ignore"):
            if self.frame == "body":
                raw = bf.raw_channels(dcm, acc, u, np.asarray(b.vel_n, float)[idx], p.mass_kg)
            else:
                raw = measured_force_batch(dcm, acc, u, p.mass_kg, self._thrust_free)
        ok = np.isfinite(raw).all(axis=1)
        idx, dcm, raw, acc = idx[ok], dcm[ok], raw[ok], acc[ok]
        t = np.asarray(b.time_us, np.int64)
        tu = t[idx]
        # Segment starts: the first usable sample, and any usable sample after a reboot
        # flag (on any sample since the previous usable one), a backwards step, or a gap.
        reboot_seen = np.cumsum((flags_in & int(SampleFlag.REBOOT)) != 0)
        starts = np.zeros(len(idx), bool)
        reboots = np.zeros(len(idx), bool)
        if len(idx):
            starts[0] = True
            dt = np.diff(tu)
            rb = reboot_seen[idx]
            reboots[1:] = rb[1:] != rb[:-1]
            starts[1:] = (dt < 0) | (dt > p.max_gap_s * 1e6) | reboots[1:]
        bounds = np.append(np.flatnonzero(starts), len(idx))
        return {"n": n, "t": t, "idx": idx, "dcm": dcm, "raw": raw, "acc": acc,
                "starts": starts, "bounds": bounds, "reboots": reboots}

    def _filtered(self, x: np.ndarray, bounds: np.ndarray, alpha: tuple[float, ...]
                  ) -> np.ndarray:
        """The observer's filter per segment, warm-started as ``step`` runs it."""
        out = np.empty_like(x)
        for s0, s1 in itertools.pairwise(bounds):
            out[s0:s1] = first_order_batch(x[s0:s1], alpha, warm_start=True)
        return out

    def airflow_targets(self, b: SampleBatch, ar_n: np.ndarray) -> np.ndarray:
        """The calibration targets (N, 3) of a log whose true relative air velocity is
        ``ar_n`` (N, 3) NED m/s: the airflow the maps must return where the estimator runs —
        passed through the observer's own response (lag matching), in the map frame (x, y)
        and NED (z). NaN where the sample is unusable or ``ar_n`` unknown."""
        fr = self._front_batch(b)
        idx, bounds = fr["idx"], fr["bounds"]
        out = np.full((fr["n"], 3), np.nan)
        ar = np.asarray(ar_n, float)[idx]
        if self.frame == "body":
            raw = bf.airflow_channels(fr["dcm"], ar)
            alpha = (self._alpha_obs[0], self._alpha_obs[1], self._alpha_obs[2])
            out[idx] = self._filtered_nan(raw, bounds, alpha)
        else:
            f = self._filtered_nan(ar, bounds, self._alpha_obs)
            yaw = frames.yaw_of_dcm_batch(fr["dcm"])
            f[:, :2] = frames.ned_to_heading_batch(f[:, :2], yaw)
            out[idx] = f
        return out

    def _filtered_nan(self, x: np.ndarray, bounds: np.ndarray, alpha: tuple[float, ...]
                      ) -> np.ndarray:
        """:meth:`_filtered` where runs of NaN (truth not covering) restart the filter."""
        ok = np.isfinite(x).all(axis=1)
        out = np.full_like(x, np.nan)
        if not ok.any():
            return out
        cuts = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))
        runs = set(bounds.tolist()) | set(cuts.tolist())
        edges = np.array(sorted(runs))
        for s0, s1 in itertools.pairwise(edges):
            if ok[s0]:
                out[s0:s1] = first_order_batch(x[s0:s1], alpha, warm_start=True)
        return out

    def run_batch(self, b: SampleBatch) -> EstimateBatch:
        """The estimates of ``step`` over every sample of ``b``, from a fresh state (a trim's
        offset set on this estimator included).

        Leaves this estimator's streaming state untouched.
        """
        p = self.params
        fr = self._front_batch(b)
        n, t, idx, bounds, starts = fr["n"], fr["t"], fr["idx"], fr["bounds"], fr["starts"]
        flags = np.full(n, int(EstimateFlag.INPUT_INVALID), np.int64)
        flags[idx] = 0
        tu = t[idx]
        seg_id = np.cumsum(starts) - 1
        flags[idx[starts]] |= _RESET
        seg_start_t = tu[starts][seg_id] if len(idx) else tu
        warming = (tu - seg_start_t) < p.warmup_s * 1e6
        flags[idx[warming]] |= _WARM
        yaw = frames.yaw_of_dcm_batch(fr["dcm"])

        ch = None
        if self.frame == "body":
            ch = self._filtered(fr["raw"], bounds, self._alpha_ch)
            force_c = ch[:, :3].copy()
            load = ch[:, 12].copy()
            v_f = ch[:, [13, 14, 11]]
        else:
            f_hat = self._filtered(fr["raw"], bounds, self._alpha_obs)
            vel = np.asarray(b.vel_n, float)[idx]
            v_f = self._filtered(vel, bounds, self._alpha_obs)
            load = self._filtered(-fr["acc"][:, 2:3] / G0, bounds, self._alpha_obs[2:])[:, 0]
            force_c = np.empty_like(f_hat)
            force_c[:, :2] = frames.ned_to_heading_batch(f_hat[:, :2], yaw)
            force_c[:, 2] = f_hat[:, 2]

        out_force = np.full((n, 3), np.nan)
        out_force[idx] = force_c
        out_load = np.full(n, np.nan)
        out_load[idx] = load
        wind = np.full((n, 3), np.nan)
        air = np.full((n, 3), np.nan)
        sig_h = np.full(n, np.nan)
        sig_v = np.full(n, np.nan)
        model = self.model
        if model is None:
            flags[idx] |= _NOMODEL
        else:
            corr, ar_c, bias_sd, bias_sdv = self._offsets_batch(fr, ch, force_c, load, v_f,
                                                                 yaw, warming)
            speed = np.hypot(ar_c[:, 0], ar_c[:, 1])
            if self.frame == "body":
                x, solved = bf.solve_wind(ch if p.lag_matching else fr["raw"], ar_c,
                                          p.lag_matching)
                flags[idx[~solved]] |= _TILT
            else:
                ar_n = np.empty_like(ar_c)
                ar_n[:, :2] = frames.heading_to_ned_batch(ar_c[:, :2], yaw)
                ar_n[:, 2] = ar_c[:, 2]
                x = ar_n + v_f if p.lag_matching else ar_n
                solved = np.ones(len(x), bool)
            y = _dynamic_filter(x, p.schedule.alpha(speed, p.dt_s), solved, bounds)
            if p.lag_matching:
                w, a_rel = y, y - v_f
            else:
                vel = np.asarray(b.vel_n, float)[idx]
                w, a_rel = y + vel, y
            ext = model.outside(corr, load)
            flags[idx[ext]] |= _EXTRAP
            with np.errstate(invalid="ignore"):
                implausible = ~((np.hypot(w[:, 0], w[:, 1]) <= p.wind_h_max_m_s)
                                & (np.abs(w[:, 2]) <= p.wind_v_max_m_s))
            flags[idx[implausible]] |= _IMPLAUSIBLE
            good = (flags[idx] & _BAD) == 0
            gi = idx[good]
            wind[gi], air[gi] = w[good], a_rel[good]
            sh = self._sigma_h(speed[good])  # type: ignore[misc]
            sig_h[gi] = np.hypot(sh, bias_sd[good]) if self._live_bias else sh
            sv = model.sigma_v(np.hypot(speed[good], ar_c[good, 2]) if self._sv_3d
                               else np.abs(ar_c[good, 2]))
            sig_v[gi] = np.hypot(sv, bias_sdv[good]) if self._live_bias else sv
            grow = np.where(ext[good], EXTRAPOLATION_SIGMA_FACTOR, 1.0)
            sig_h[gi] *= grow
            sig_v[gi] *= grow
        valid = (flags & _BAD) == 0
        return EstimateBatch(t.copy(), wind, air, out_force, sig_h, sig_v, flags, valid,
                             out_load)

    def _offsets_batch(self, fr: dict, ch: np.ndarray | None, force_c: np.ndarray,
                       load: np.ndarray, v_f: np.ndarray, yaw: np.ndarray,
                       warming: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The offset through the batch, as ``step`` runs it: at the update ticks the same
        scalar reading and filter update, in order; between them the offset held. Returns
        the corrected forces (M, 3), the maps' airflow (M, 3) and the offset's σ (M,)
        horizontally and vertically."""
        model = self.model
        assert model is not None
        tr = self._off.fresh()
        m = len(force_c)
        starts, reboots = fr["starts"], fr["reboots"]
        k = np.arange(m) - np.maximum.accumulate(np.where(starts, np.arange(m), 0))
        upd = np.flatnonzero((~warming) & (k % tr.every == 0))
        # the heading window, per segment from zero as OffsetFilter.reset leaves it
        from scipy.signal import lfilter

        a = -math.expm1(-self.params.dt_s / tr.params.heading_window_s)
        hc, hs, hw = np.empty(m), np.empty(m), np.empty(m)
        for s0, s1 in itertools.pairwise(fr["bounds"]):
            hc[s0:s1] = lfilter([a], [1.0, -(1.0 - a)], np.cos(yaw[s0:s1]))
            hs[s0:s1] = lfilter([a], [1.0, -(1.0 - a)], np.sin(yaw[s0:s1]))
            hw[s0:s1] = -np.expm1(np.log1p(-a) * np.arange(1, s1 - s0 + 1))
        b_after = np.empty((len(upd), 3))
        sig_after = np.empty(len(upd))
        sigv_after = np.empty(len(upd))
        a_upd = np.empty((len(upd), 3))
        seg_of = np.cumsum(starts) - 1
        seg_done = -1
        tu = fr["t"][fr["idx"]]
        for j, i in enumerate(upd.tolist()):
            sg = int(seg_of[i])
            while seg_done < sg:                # segment starts since the last update
                seg_done += 1
                s0 = int(fr["bounds"][seg_done])
                tr.reset(reboot=bool(reboots[s0]))
            tr.filter.set_heading_window(hc[i], hs[i], hw[i])
            row = None if ch is None else ch[i].tolist()
            vf = (float(v_f[i, 0]), float(v_f[i, 1]), float(v_f[i, 2]))
            rows, rz, vb = self._rows(row, float(yaw[i]), vf)
            f_i = (float(force_c[i, 0]), float(force_c[i, 1]), float(force_c[i, 2]))
            meas, a_i = tr.reading(model, self._form, f_i, float(load[i]), rows, rz, vb,
                                   vf[2], float(yaw[i]), self._sigma_h)  # type: ignore[arg-type]
            tr.absorb(meas, int(tu[i]))
            a_upd[j] = a_i
            bx, by = tr.filter.b
            b_after[j] = (bx, by, tr.bz)
            sig_after[j] = tr.sigma()
            sigv_after[j] = tr.sigma_v()
        # The offset in force at the start of every tick: set by the last event before it —
        # an update at an earlier tick, or a reboot's reset (back to the trim) at this one.
        base = np.array([*tr.fresh().filter.b, tr.fresh().bz])
        rb = np.flatnonzero(reboots)
        ev_t = np.concatenate([upd + 0.5, rb.astype(float)])
        ev_b = np.concatenate([b_after, np.tile(base, (len(rb), 1))])
        order = np.argsort(ev_t, kind="stable")
        ev_t, ev_b = ev_t[order], ev_b[order]
        pos = np.searchsorted(ev_t, np.arange(m), side="right") - 1
        b_used = np.where((pos >= 0)[:, None], ev_b[np.maximum(pos, 0)], base)
        corr = force_c - b_used
        ar_c = model.predict(corr, self._form, load)
        ar_c[upd] = a_upd
        # σ of the offset: from the last update at or before the tick, in the same segment.
        sig, sigv = np.zeros(m), np.zeros(m)
        if len(upd):
            last = np.searchsorted(upd, np.arange(m), side="right") - 1
            ok = last >= 0
            same = np.zeros(m, bool)
            same[ok] = seg_of[upd[last[ok]]] == seg_of[ok]
            sig[same] = sig_after[last[same]]
            sigv[same] = sigv_after[last[same]]
        return corr, ar_c, sig, sigv


def _dynamic_filter(x: np.ndarray, alpha: np.ndarray, solved: np.ndarray, bounds: np.ndarray
                    ) -> np.ndarray:
    """The dynamic filter per segment, as ``step`` runs it: it starts at a segment's first
    solved tick and holds its state through unsolved ones (NaN before the first)."""
    y = np.full_like(x, np.nan)
    for s0, s1 in itertools.pairwise(bounds):
        ok = solved[s0:s1]
        if not ok.any():
            continue
        f = s0 + int(np.argmax(ok))
        xs, al = x[f:s1].copy(), alpha[f:s1].copy()
        bad = ~solved[f:s1]
        warm = 1.0 / np.cumsum(~bad)  # the warm start of step(): 1/(solved ticks so far)
        al = np.maximum(al, warm)
        xs[bad], al[bad] = 0.0, 0.0  # α = 0: y stays exactly as it was
        y[f:s1] = scheduled_filter_batch(xs, al)
    return y
