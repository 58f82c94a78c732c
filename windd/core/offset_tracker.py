"""The estimator's handling of the force offset: learnt in flight, set by a trim, in σ.

:class:`OffsetTracker` holds the offset filter (:mod:`windd.core.offset`), the vertical
offset a trim sets, the map's Jacobian at the last update tick, and the operator's trim
mark (:mod:`windd.core.trim`). The estimator calls it at every usable tick (heading
spread), at every update tick (one reading: the map's airflow at the corrected force, its
Jacobian, the filter's measurement) and for every estimate (the corrected force; σ of the
offset). The batch path calls the same methods at the same ticks, so both agree.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from windd.core.offset import OffsetFilter, OffsetParams, OffsetState, bias_sigma
from windd.core.trim import Measurement, TrimCollector, TrimParams, TrimResult
from windd.core.uncertainty import SigmaTable
from windd.core.wind_model import WindModel

DF_N = 0.05
"""Step (N) of the central differences for the map's Jacobian."""


class OffsetTracker:
    """See the module doc. ``dt_s``: the tick."""

    def __init__(self, params: OffsetParams, dt_s: float):
        self.params = params
        self.dt_s = dt_s
        self.every = max(1, round(params.update_every_s / dt_s))
        self.filter = OffsetFilter(params)
        self.trim = TrimCollector(prior_sd_n=(*params.prior_sd_n, params.prior_sd_z_n))
        self._b0: tuple[float, float] = (0.0, 0.0)
        self._sd0: tuple[float, float] | None = None
        self._bz0 = 0.0
        self._sdz0: float | None = None
        self.reset(reboot=True)

    def fresh(self) -> OffsetTracker:
        """A tracker with the same settings and trim, and no learnt state (the batch path)."""
        t = OffsetTracker(self.params, self.dt_s)
        t._b0, t._sd0, t._bz0, t._sdz0 = self._b0, self._sd0, self._bz0, self._sdz0
        t.reset(reboot=True)
        return t

    def reset(self, reboot: bool) -> None:
        """A new segment: the wind is forgotten; after an autopilot reboot (a new IMU
        turn-on offset) the offset too, back to the last trim or the prior."""
        f = self.filter
        if reboot:
            f.reset(self._b0, self._sd0)
            self.bz = self._bz0
        else:
            kept = OffsetFilter(self.params)
            kept.x, kept.p, kept.n_learnt, kept.b0 = f.x.copy(), f.p.copy(), f.n_learnt, f.b0.copy()
            f.reset()
            f.keep_offset(kept)
        self.jac: np.ndarray | None = None
        self.dvz: float | None = None
        self._last_update_us: int | None = None

    def set_offset(self, b_n: tuple[float, float, float], sd_n: tuple[float, ...]) -> None:
        """An offset measured by a trim: ``b_n`` (x, y in the map frame; z; N) with SD
        ``sd_n`` (x, y[, z]); kept through later resets, reboots included."""
        self._b0, self._sd0 = (float(b_n[0]), float(b_n[1])), (float(sd_n[0]), float(sd_n[1]))
        self._bz0 = float(b_n[2])
        # a trim that did not measure z (NaN) leaves its σ to the prior
        self._sdz0 = float(sd_n[2]) if len(sd_n) > 2 and math.isfinite(sd_n[2]) else None
        self.filter.reset(self._b0, self._sd0)
        self.bz = self._bz0

    def clear_offset(self) -> None:
        """Back to the prior (the calibration's own zero)."""
        self._b0, self._sd0, self._bz0, self._sdz0 = (0.0, 0.0), None, 0.0, None
        self.filter.reset()
        self.bz = 0.0

    def heading(self, yaw: float) -> None:
        """Every usable tick: the heading spread's window."""
        self.filter.heading(yaw, self.dt_s)

    def is_update(self, k_since_reset: int, warming: bool) -> bool:
        """Whether this tick (``k_since_reset`` usable ticks into the segment) reads the
        map for the filter."""
        return not warming and k_since_reset % self.every == 0

    def corrected(self, fx: float, fy: float, fz: float) -> tuple[float, float, float]:
        """The force with the offset removed (N)."""
        bx, by = self.filter.b
        return fx - bx, fy - by, fz - self.bz

    def reading(self, model: WindModel, form: str, force_c: tuple[float, float, float],
                load: float, rows: np.ndarray, rz: tuple[float, float],
                vb: tuple[float, float],
                vertical_wind: Callable[[tuple[float, float, float]], float], yaw: float,
                sigma_res: SigmaTable) -> tuple[Measurement, tuple[float, float, float]]:
        """At an update tick: the map's airflow at the corrected force (returned, for the
        estimate), its Jacobian (kept for σ) and the filter's measurement. ``rows`` (2, 2)
        and ``rz`` (2,) turn the NED wind into the map frame, ``vb`` (2,) the filtered
        velocity in that frame, ``vertical_wind`` the NED vertical wind (m/s) of the maps'
        airflow (the triangle's, :func:`~windd.core.estimator_batch.vertical_wind_of`);
        ``sigma_res``
        the map's residual σ by airspeed (the measurement noise)."""
        fx, fy, fz = self.corrected(*force_c)
        a = model.predict1(fx, fy, fz, form, load)
        jac = np.empty((2, 2))
        for j, (dx, dy) in enumerate(((DF_N, 0.0), (0.0, DF_N))):
            hi = model.predict1(fx + dx, fy + dy, fz, form, load)
            lo = model.predict1(fx - dx, fy - dy, fz, form, load)
            jac[0, j] = (hi[0] - lo[0]) / (2 * DF_N)
            jac[1, j] = (hi[1] - lo[1]) / (2 * DF_N)
        self.jac = jac
        hi = model.predict1(fx, fy, fz + DF_N, form, load)[2]
        lo = model.predict1(fx, fy, fz - DF_N, form, load)[2]
        self.dvz = (hi - lo) / (2 * DF_N)
        w_d = vertical_wind(a)
        b = np.array(self.filter.b)
        y = np.array([a[0], a[1]]) + jac @ b - np.array([rz[0] * w_d - vb[0],
                                                         rz[1] * w_d - vb[1]])
        return Measurement(rows, y, jac, yaw, sigma_res.eval1(math.hypot(a[0], a[1]))), a

    def absorb(self, m: Measurement, t_us: int) -> None:
        """Learn from one measurement (when learning is enabled)."""
        if not self.params.enabled:
            return
        last = self._last_update_us
        self.filter.update(m.rows, m.y, m.jac, m.meas_sd_m_s,
                           0.0 if last is None else (t_us - last) / 1e6)
        self._last_update_us = t_us

    def sigma(self) -> float:
        """σ (m/s per horizontal axis) the offset's uncertainty gives at the last update
        tick's slope (0 before the first)."""
        return 0.0 if self.jac is None else bias_sigma(self.jac, self.filter.cov_b)

    def sigma_v(self) -> float:
        """σ (m/s) of the vertical airflow from the vertical offset's uncertainty: the
        vertical model's slope at the last update tick times the prior, or a trim's SD."""
        if self.dvz is None:
            return 0.0
        sd = self._sdz0 if self._sdz0 is not None else self.params.prior_sd_z_n
        return abs(self.dvz) * sd

    def state(self) -> OffsetState:
        return self.filter.state()

    # -- the operator's trim ----------------------------------------------------------
    def trim_start(self, t_us: int, params: TrimParams | None = None) -> None:
        if params is not None:
            self.trim.params = params
        self.trim.start(t_us)

    def trim_finish(self, t_us: int, model: WindModel) -> TrimResult:
        """End the mark; an accepted trim becomes the offset."""
        r = self.trim.finish(t_us, model, self.dt_s)
        if r.accepted:
            self.set_offset(r.trim_n, r.sd_n)
        return r
