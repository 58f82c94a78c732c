"""The estimator over a whole log at once: ``run_batch`` and ``airflow_targets``.

Columnar (numpy) forms of :meth:`WindEstimator.step <windd.core.estimator.WindEstimator.step>`
over a :class:`~windd.core.telemetry.SampleBatch`: the same numbers to 1e-9, segment by
segment (a segment starts at the first usable sample and after a REBOOT flag, a backwards
step or a gap of more than ``max_gap_s``). :class:`BatchEstimation` is the part of
:class:`~windd.core.estimator.WindEstimator` that holds them; it uses the estimator's
parameters, model and offset tracker and leaves its streaming state untouched.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from windd.core import body_frame as bf
from windd.core import frames
from windd.core.dynamic_filter import scheduled_filter_batch
from windd.core.estimates import (
    INVALIDATING,
    EstimateBatch,
    EstimateFlag,
)
from windd.core.lag_sigma import lag_variance_batch
from windd.core.observer import G0, first_order_batch, measured_force_batch
from windd.core.offset import OffsetState
from windd.core.telemetry import SampleBatch, SampleFlag

_BAD = int(INVALIDATING)
_RESET, _WARM, _NOMODEL, _EXTRAP, _TILT, _IMPLAUSIBLE = (int(f) for f in (
    EstimateFlag.RESET, EstimateFlag.WARMING_UP, EstimateFlag.NO_MODEL,
    EstimateFlag.EXTRAPOLATED, EstimateFlag.TILT_LIMIT, EstimateFlag.IMPLAUSIBLE))


def map_rows(ch: list[float] | None, yaw: float, vf: tuple[float, float, float]
         ) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
    """NED → map-frame rows (2, 2), their down parts (2,), the filtered velocity in the
    map frame (2,), from the body-frame channels ``ch`` (None: the heading frame, from the
    yaw ``yaw`` rad and the filtered NED velocity ``vf`` m/s)."""
    if ch is not None:
        return (np.array([[ch[3], ch[4]], [ch[6], ch[7]]]), (ch[5], ch[8]),
                (ch[9], ch[10]))
    c, s_ = math.cos(yaw), math.sin(yaw)
    return (np.array([[c, s_], [-s_, c]]), (0.0, 0.0),
            (c * vf[0] + s_ * vf[1], -s_ * vf[0] + c * vf[1]))


def vertical_wind_of(ch: list[float] | tuple[float, ...] | None, vfz: float, body_z: bool
                     ) -> Callable[[tuple[float, float, float]], float]:
    """The NED vertical wind (m/s) of the maps' airflow a (map frame x, y; the vertical
    model's z) at one tick, as the lag-matched triangle gives it: a_z plus the filtered
    vertical velocity ``vfz`` (NED vertical model), or the third row of the 3 × 3 solve from
    the body-frame channels ``ch`` (``body_z``: the vertical airflow is along the body's z
    axis, so the horizontal airflow enters the vertical wind by the tilt)."""
    if not body_z or ch is None:
        return lambda a: a[2] + vfz

    def solved(a: tuple[float, float, float]) -> float:
        x = bf.solve_wind1(ch, a[0], a[1], a[2], True, True)
        if x is not None:
            return x[2]
        # beyond the tilt limit (the tick is not estimated): the body-z row alone, with the
        # horizontal wind's share left out
        rzz = ch[18]
        return (a[2] + ch[19]) / rzz if abs(rzz) > 0.1 else a[2] + vfz
    return solved


class BatchEstimation:
    """Batch methods of :class:`~windd.core.estimator.WindEstimator` (which sets the
    attributes they read: ``params``, ``model``, ``frame`` and the filter constants)."""

    params: Any
    model: Any
    frame: str
    _alpha_obs: Any
    _alpha_ch: Any
    _thrust_free: bool
    _off: Any
    _form: str
    _sigma_h: Any
    _live_bias: bool
    _heading_k: float
    _sv_3d: bool
    _lag_on: bool
    _lag: Any
    _vbody: bool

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
        and along the vertical model's axis (z: NED, or the body's z axis). NaN where the
        sample is unusable or ``ar_n`` unknown."""
        fr = self._front_batch(b)
        idx, bounds = fr["idx"], fr["bounds"]
        out = np.full((fr["n"], 3), np.nan)
        ar = np.asarray(ar_n, float)[idx]
        if self.frame == "body":
            raw = bf.airflow_channels(fr["dcm"], ar, self._vbody)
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
            if self._vbody:
                force_c[:, 2] = ch[:, bf.F_BZ]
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
            corr, ar_c, bias_sd, bias_sdv, offset = self._offsets_batch(
                fr, ch, force_c, load, v_f, yaw, warming)
            speed = np.hypot(ar_c[:, 0], ar_c[:, 1])
            if self.frame == "body":
                x, solved = bf.solve_wind(ch if p.lag_matching else fr["raw"], ar_c,
                                          p.lag_matching, self._vbody)
                flags[idx[~solved]] |= _TILT
            else:
                ar_n = np.empty_like(ar_c)
                ar_n[:, :2] = frames.heading_to_ned_batch(ar_c[:, :2], yaw)
                ar_n[:, 2] = ar_c[:, 2]
                x = ar_n + v_f if p.lag_matching else ar_n
                solved = np.ones(len(x), bool)
            y = _dynamic_filter(x, p.schedule.alpha(speed, p.dt_s), solved, bounds)
            lag_h, lag_v = np.zeros(len(y)), np.zeros(len(y))
            if self._lag_on:
                lag = self._lag
                for s0, s1 in itertools.pairwise(bounds):
                    lag_h[s0:s1], lag_v[s0:s1] = lag_variance_batch(
                        y[s0:s1], speed[s0:s1], solved[s0:s1], lag.schedule,
                        lag.observer_tau_s, lag.dt_s)
            if p.lag_matching:
                w, a_rel = y, y - v_f
            else:
                vel = np.asarray(b.vel_n, float)[idx]
                w, a_rel = y + vel, y
            grow_h, grow_v, ext = model.extrapolation(corr, load)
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
            if self._heading_k:
                sig_h[gi] = np.hypot(sig_h[gi], self._heading_k * speed[good])
            hold = model.load_hold_sigma(corr[good], load[good], self._form)
            sig_h[gi] = np.where(hold > 0.0, np.hypot(sig_h[gi], hold), sig_h[gi])
            sv = model.sigma_v(np.hypot(speed[good], ar_c[good, 2]) if self._sv_3d
                               else np.abs(ar_c[good, 2]))
            sig_v[gi] = np.hypot(sv, bias_sdv[good]) if self._live_bias else sv
            if self._lag_on:
                sig_h[gi] = np.sqrt(sig_h[gi] ** 2 + lag_h[good])
                sig_v[gi] = np.sqrt(sig_v[gi] ** 2 + lag_v[good])
            out_lag = np.full((n, 2), np.nan)
            out_lag[idx] = np.column_stack([lag_h, lag_v])
            sig_h[gi] *= grow_h[good]
            sig_v[gi] *= grow_v[good]
        valid = (flags & _BAD) == 0
        return EstimateBatch(t.copy(), wind, air, out_force, sig_h, sig_v, flags, valid,
                             out_load, None if model is None else out_lag,
                             None if model is None else offset)

    def _offsets_batch(self, fr: dict, ch: np.ndarray | None, force_c: np.ndarray,
                       load: np.ndarray, v_f: np.ndarray, yaw: np.ndarray,
                       warming: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, OffsetState]:
        """The offset through the batch, as ``step`` runs it: at the update ticks the same
        scalar reading and filter update, in order; between them the offset held. Returns
        the corrected forces (M, 3), the maps' airflow (M, 3), the offset's σ (M,)
        horizontally and vertically, and its state after the last tick."""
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
            rows, rz, vb = map_rows(row, float(yaw[i]), vf)
            f_i = (float(force_c[i, 0]), float(force_c[i, 1]), float(force_c[i, 2]))
            meas, a_i = tr.reading(model, self._form, f_i, float(load[i]), rows, rz, vb,
                                   vertical_wind_of(row, vf[2], self._vbody), float(yaw[i]),
                                   self._sigma_h)  # type: ignore[arg-type]
            tr.absorb(meas, int(tu[i]))
            a_upd[j] = a_i
            bx, by = tr.filter.b
            b_after[j] = (bx, by, tr.bz)
            sig_after[j] = tr.sigma()
            sigv_after[j] = tr.sigma_v()
        last_seg = int(seg_of[-1]) if m else -1
        while seg_done < last_seg:                  # segment starts after the last update
            seg_done += 1
            tr.reset(reboot=bool(reboots[int(fr["bounds"][seg_done])]))
        final = tr.state()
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
        return corr, ar_c, sig, sigv, final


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
