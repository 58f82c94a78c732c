"""σ of the estimate's lag: what the estimate misses while the air changes.

The estimate follows the air through the observer (time constant m/k) and the dynamic
filter (τ at the airspeed, :class:`~windd.core.dynamic_filter.FilterSchedule`): roughly one
first-order lag of τ_e = m/k + τ. While the air changes, the estimate y misses the wind w by
the lag error y − w ≈ −τ_e ẇ (0.4–1.2 m/s in an outdoor gust at hover, where τ_e ≈ 2.5 s),
which no calibration table holds: its σ pass scores the ticks where the air is steady.

The estimator cannot see w, but it can lag its own estimate once more: z = LP_τe(y) lags y
as y lags w, so d = y − z ≈ ẏ τ_e reads the current lag error for changes slower than τ_e
(faster ones it under-reads by 1/|1 + iωτ_e|). The lag variance is the mean of d² over the
last :data:`WINDOW` τ_e: per horizontal axis ½(d_n² + d_e²), vertically d_d². It needs no
truth and nothing of the airframe but the estimator's own time constants, so it holds on
any airframe; in steady air it is small (d is the filtered estimate's slow wander).

:class:`LagSigma` is the streaming form (one tick at a time), :func:`lag_variance_batch`
the columnar one: the same numbers to 1e-9.
"""

from __future__ import annotations

import math

import numpy as np

from windd.core.dynamic_filter import FilterSchedule, scheduled_filter_batch

WINDOW = 1.0
"""The lag variance averages d² over this many τ_e (an exponential window)."""


def lag_tau_s(schedule: FilterSchedule, observer_tau_s: float, speed: float) -> float:
    """τ_e (s): the observer's time constant (m/k, s) plus the dynamic filter's at the
    airspeed ``speed`` (m/s)."""
    return observer_tau_s + schedule.tau1(speed)


class LagSigma:
    """Streaming lag variance: :meth:`step` once per tick the dynamic filter moved."""

    def __init__(self, schedule: FilterSchedule, observer_tau_s: float, dt_s: float) -> None:
        self.schedule = schedule
        self.observer_tau_s = observer_tau_s
        self.dt_s = dt_s
        self.reset()

    def reset(self) -> None:
        """Forget the lagged estimate (the next :meth:`step` starts at it)."""
        self._z: tuple[float, float, float] | None = None
        self._var_h = 0.0
        self._var_v = 0.0

    def step(self, y: tuple[float, float, float], speed: float) -> tuple[float, float]:
        """Absorb the estimate ``y`` (NED m/s) at airspeed ``speed`` (m/s); return the lag
        variance (per horizontal axis, vertical; m²/s²)."""
        z = self._z
        if z is None:
            self._z = y
            return self._var_h, self._var_v
        tau = lag_tau_s(self.schedule, self.observer_tau_s, speed)
        a = -math.expm1(-self.dt_s / tau)
        z = (z[0] + a * (y[0] - z[0]), z[1] + a * (y[1] - z[1]), z[2] + a * (y[2] - z[2]))
        self._z = z
        dn, de, dd = y[0] - z[0], y[1] - z[1], y[2] - z[2]
        aw = -math.expm1(-self.dt_s / (WINDOW * tau))
        self._var_h += aw * (0.5 * (dn * dn + de * de) - self._var_h)
        self._var_v += aw * (dd * dd - self._var_v)
        return self._var_h, self._var_v


def lag_variance_batch(y: np.ndarray, speed: np.ndarray, moved: np.ndarray,
                       schedule: FilterSchedule, observer_tau_s: float, dt_s: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """:class:`LagSigma` over one segment: estimates ``y`` (N, 3) NED m/s, airspeeds
    ``speed`` (N,) m/s, ``moved`` (N,) the ticks :meth:`LagSigma.step` runs on (elsewhere
    the state holds). Returns the lag variances (N,) per horizontal axis and vertically
    (0 before the first moved tick)."""
    n = len(y)
    var_h, var_v = np.zeros(n), np.zeros(n)
    if not moved.any():
        return var_h, var_v
    f = int(np.argmax(moved))
    tau = observer_tau_s + schedule.tau(np.asarray(speed, float)[f:])
    on = np.asarray(moved[f:], bool)
    a = np.where(on, -np.expm1(-dt_s / tau), 0.0)
    ys = np.where(on[:, None], np.asarray(y, float)[f:], 0.0)
    ys[0] = y[f]
    a[0] = 1.0
    z = scheduled_filter_batch(ys, a)
    d = np.where(on[:, None], ys - z, 0.0)
    aw = np.where(on, -np.expm1(-dt_s / (WINDOW * tau)), 0.0)
    aw[0] = 1.0
    q = np.column_stack([0.5 * (d[:, 0] ** 2 + d[:, 1] ** 2), d[:, 2] ** 2])
    q[0] = 0.0
    g = scheduled_filter_batch(q, aw)
    var_h[f:], var_v[f:] = g[:, 0], g[:, 1]
    return var_h, var_v
