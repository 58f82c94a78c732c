"""Telemetry alignment: the inputs as they stand at each fixed tick.

Streams arrive at their own rates (IMU 100 Hz, attitude 50 Hz, velocity 30 Hz, ESC 10–50 Hz).
At each tick ``t`` (µs, autopilot time base) the aligner gives the latest attitude, velocity
and thrust, and the *mean* of the IMU samples received since the previous tick (the previous
mean is held when none arrived). An input older than its maximum age at ``t`` makes the
sample unusable (STALE_*); one never received, NO_*. A message whose time steps back by more
than :data:`~windd.core.reboot.REBOOT_BACKSTEP_US` from the latest input means the autopilot
rebooted (:func:`windd.core.reboot.is_reboot`): every stream is cleared and the next tick
carries REBOOT; smaller backward steps (reordered or duplicated packets) are dropped and
counted.

:class:`TickAligner` is the streaming form (the daemon pushes messages as they arrive);
:func:`align_batch` the columnar one (replay), equal to the streaming form fed the same
messages in time order with every message of time ≤ t pushed before the tick at t.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from windd.core.reboot import is_reboot
from windd.core.telemetry import (
    AttitudeIn,
    ImuIn,
    Sample,
    SampleBatch,
    SampleFlag,
    TelemetryLog,
    ThrustIn,
    VelocityIn,
)

STREAMS = ("attitude", "imu", "velocity", "thrust")
_NO = {"attitude": SampleFlag.NO_ATTITUDE, "imu": SampleFlag.NO_IMU,
       "velocity": SampleFlag.NO_VELOCITY, "thrust": SampleFlag.NO_THRUST}
_STALE = {"attitude": SampleFlag.STALE_ATTITUDE, "imu": SampleFlag.STALE_IMU,
          "velocity": SampleFlag.STALE_VELOCITY, "thrust": SampleFlag.STALE_THRUST}
_NO_BIT = {k: int(v) for k, v in _NO.items()}
_STALE_BIT = {k: int(v) for k, v in _STALE.items()}
_REBOOT = int(SampleFlag.REBOOT)


@dataclass(frozen=True)
class AlignerParams:
    """Maximum age (µs) of each input at a tick."""

    max_age_attitude_us: int = 100_000
    max_age_imu_us: int = 100_000
    max_age_velocity_us: int = 200_000
    max_age_thrust_us: int = 250_000

    def max_age(self, stream: str) -> int:
        """Maximum age (µs) of ``stream``."""
        return int(getattr(self, f"max_age_{stream}_us"))


class TickAligner:
    """Streaming alignment; see the module docstring. Counters in ``dropped``."""

    def __init__(self, params: AlignerParams | None = None, thrust_kind: str = "rpm",
                 thrust_width: int = 4):
        self.params = params or AlignerParams()
        self.thrust_kind = thrust_kind
        self.thrust_width = thrust_width
        """Values per thrust reading (rotor count, or 1 for total thrust): NaN-filled when none."""
        self.dropped = {"out_of_order": 0, "reboots": 0}
        self._clear()
        self._reboot_pending = False

    def _clear(self) -> None:
        self._att: AttitudeIn | None = None
        self._vel: VelocityIn | None = None
        self._thr: ThrustIn | None = None
        self._imu_last_us: int | None = None
        self._imu_mean: tuple[float, float, float] | None = None
        self._imu_sum = [0.0, 0.0, 0.0]
        self._imu_n = 0

    def _last_time(self) -> int | None:
        times = [m.time_us for m in (self._att, self._vel, self._thr) if m is not None]
        if self._imu_last_us is not None:
            times.append(self._imu_last_us)
        return max(times) if times else None

    def push(self, m: AttitudeIn | ImuIn | VelocityIn | ThrustIn) -> None:
        """Take one decoded input message."""
        last = self._last_time()
        if is_reboot(last, m.time_us):
            self._clear()
            self._reboot_pending = True
            self.dropped["reboots"] += 1
        if isinstance(m, ImuIn):
            if self._imu_last_us is not None and m.time_us < self._imu_last_us:
                self.dropped["out_of_order"] += 1
                return
            self._imu_last_us = m.time_us
            a = m.accel_b
            self._imu_sum[0] += a[0]
            self._imu_sum[1] += a[1]
            self._imu_sum[2] += a[2]
            self._imu_n += 1
            return
        if isinstance(m, AttitudeIn):
            slot = "_att"
        else:
            slot = "_vel" if isinstance(m, VelocityIn) else "_thr"
        prev = getattr(self, slot)
        if prev is not None and m.time_us < prev.time_us:
            self.dropped["out_of_order"] += 1
            return
        setattr(self, slot, m)

    def nonfinite_state(self) -> list[tuple[str, tuple[float, ...]]]:
        """The parts of the state holding a NaN or ±Inf, as (name, values): the IMU sum and
        mean, the latest attitude, velocity and thrust. Empty when all is finite."""
        parts: list[tuple[str, tuple[float, ...]]] = [("imu sum", tuple(self._imu_sum))]
        if self._imu_mean is not None:
            parts.append(("imu mean", self._imu_mean))
        if self._att is not None:
            parts.append(("attitude", self._att.q))
        if self._vel is not None:
            parts.append(("velocity", self._vel.vel_n))
        if self._thr is not None:
            parts.append(("thrust", tuple(self._thr.values)))
        return [(n, v) for n, v in parts if not all(math.isfinite(x) for x in v)]

    def tick(self, t_us: int) -> Sample:
        """The sample at tick time ``t_us``; consumes the IMU samples pushed since the last tick."""
        if self._imu_n:
            n = self._imu_n
            s = self._imu_sum
            self._imu_mean = (s[0] / n, s[1] / n, s[2] / n)
            self._imu_sum = [0.0, 0.0, 0.0]
            self._imu_n = 0
        flags = 0  # an int until the end: IntFlag arithmetic costs a member lookup per operation
        if self._reboot_pending:
            flags |= _REBOOT
            self._reboot_pending = False
        p = self.params
        nan3 = (math.nan, math.nan, math.nan)

        def check(stream: str, time_us: int | None) -> None:
            nonlocal flags
            if time_us is None:
                flags |= _NO_BIT[stream]
            elif t_us - time_us > p.max_age(stream):
                flags |= _STALE_BIT[stream]

        check("attitude", self._att.time_us if self._att else None)
        check("imu", self._imu_last_us if self._imu_mean is not None else None)
        check("velocity", self._vel.time_us if self._vel else None)
        check("thrust", self._thr.time_us if self._thr else None)
        return Sample(
            time_us=t_us,
            q=self._att.q if self._att else (math.nan,) * 4,
            accel_b=self._imu_mean if self._imu_mean is not None else nan3,
            vel_n=self._vel.vel_n if self._vel else nan3,
            thrust=self._thr.values if self._thr else (math.nan,) * self.thrust_width,
            flags=SampleFlag(flags),
            thrust_kind=self._thr.kind if self._thr else self.thrust_kind,
        )


def tick_times(log: TelemetryLog, rate_hz: float) -> np.ndarray:
    """Tick times (µs) on a fixed grid from the log's first to last message."""
    firsts = [a[0] for a in (log.att_t, log.imu_t, log.vel_t, log.thr_t) if len(a)]
    lasts = [a[-1] for a in (log.att_t, log.imu_t, log.vel_t, log.thr_t) if len(a)]
    if not firsts:
        return np.zeros(0, np.int64)
    step = round(1e6 / rate_hz)
    t0 = int(min(firsts))
    return np.arange(t0, int(max(lasts)) + 1, step, dtype=np.int64)


def _latest(times: np.ndarray, ticks: np.ndarray) -> np.ndarray:
    """Index of the latest message with time ≤ tick, −1 if none."""
    return np.searchsorted(times, ticks, side="right") - 1


def align_batch(log: TelemetryLog, ticks: np.ndarray, params: AlignerParams | None = None
                ) -> SampleBatch:
    """Columnar alignment of one boot's streams (each sorted by time) onto ``ticks`` (µs)."""
    p = params or AlignerParams()
    ticks = np.asarray(ticks, np.int64)
    n = len(ticks)
    flags = np.zeros(n, np.int64)

    def latest(stream: str, times: np.ndarray, values: np.ndarray, width: int) -> np.ndarray:
        i = _latest(np.asarray(times, np.int64), ticks)
        have = i >= 0
        out = np.full((n, width), np.nan)
        out[have] = np.asarray(values, float)[i[have]]
        flags[~have] |= int(_NO[stream])
        age = ticks - np.asarray(times, np.int64)[np.maximum(i, 0)] if len(times) else ticks
        flags[have & (age > p.max_age(stream))] |= int(_STALE[stream])
        return out

    q = latest("attitude", log.att_t, log.att_q, 4)
    vel = latest("velocity", log.vel_t, log.vel_n, 3)
    width = log.thr.shape[1] if log.thr.ndim == 2 and log.thr.shape[1] else 1
    thr = latest("thrust", log.thr_t, log.thr, width)

    # IMU: mean of the samples in (t_{k-1}, t_k]; the last mean held when an interval is empty.
    it = np.asarray(log.imu_t, np.int64)
    acc = np.asarray(log.imu_accel, float).reshape(-1, 3)
    hi = np.searchsorted(it, ticks, side="right")
    lo = np.concatenate([[0], hi[:-1]]) if n else hi
    cnt = hi - lo
    csum = np.vstack([np.zeros((1, 3)), np.cumsum(acc, axis=0)])
    mean = np.full((n, 3), np.nan)
    got = cnt > 0
    mean[got] = (csum[hi[got]] - csum[lo[got]]) / cnt[got, None]
    # Forward-fill the intervals without samples from the last one that had some.
    last_got = np.maximum.accumulate(np.where(got, np.arange(n), -1)) if n else np.zeros(0, int)
    ok = last_got >= 0
    accel = np.full((n, 3), np.nan)
    accel[ok] = mean[last_got[ok]]
    flags[~ok] |= int(SampleFlag.NO_IMU)
    li = hi - 1
    age = ticks - it[np.maximum(li, 0)] if len(it) else ticks
    flags[ok & (age > p.max_age("imu"))] |= int(SampleFlag.STALE_IMU)
    return SampleBatch(ticks.copy(), q, accel, vel, thr, flags, log.thrust_kind)


def log_messages(log: TelemetryLog) -> list[AttitudeIn | ImuIn | VelocityIn | ThrustIn]:
    """The log's streams as streaming messages in time order (ties: attitude, IMU, velocity,
    thrust), for feeding :class:`TickAligner` in tests and slow paths."""
    items: list[tuple[int, int, AttitudeIn | ImuIn | VelocityIn | ThrustIn]] = []
    for t, q in zip(log.att_t, log.att_q, strict=True):
        items.append((int(t), 0, AttitudeIn(int(t), tuple(float(x) for x in q))))  # type: ignore[arg-type]
    for t, a in zip(log.imu_t, log.imu_accel, strict=True):
        items.append((int(t), 1, ImuIn(int(t), tuple(float(x) for x in a))))  # type: ignore[arg-type]
    for t, v in zip(log.vel_t, log.vel_n, strict=True):
        items.append((int(t), 2, VelocityIn(int(t), tuple(float(x) for x in v))))  # type: ignore[arg-type]
    for t, r in zip(log.thr_t, log.thr, strict=True):
        items.append((int(t), 3, ThrustIn(int(t), tuple(float(x) for x in r), log.thrust_kind)))
    items.sort(key=lambda x: (x[0], x[1]))
    return [m for _, _, m in items]
