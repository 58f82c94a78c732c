"""Telemetry as the estimator sees it: time-stamped inputs and the tick-aligned sample.

Times are integer microseconds in the autopilot's time base (time since boot), never read
from a clock here. Frames: body FRD, NED, as in DESIGN.md.

Two shapes of the same data:

* **Streaming** — one frozen message at a time (:class:`AttitudeIn`, :class:`ImuIn`,
  :class:`VelocityIn`, :class:`ThrustIn`), fed to ``alignment.TickAligner``.
* **Columnar** — :class:`TelemetryLog`, per-stream arrays as a log reader produces them,
  fed to ``alignment.align_batch``.

Both give :class:`Sample` / :class:`SampleBatch`: the inputs as they stand at one 50 Hz tick.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntFlag

import numpy as np

from windd.core.modes import THRUST_KINDS as THRUST_KINDS  # the thrust input kinds


@dataclass(frozen=True, slots=True)
class AttitudeIn:
    """Attitude at ``time_us``: unit quaternion (w, x, y, z) rotating body FRD → NED."""

    time_us: int
    q: tuple[float, float, float, float]


@dataclass(frozen=True, slots=True)
class ImuIn:
    """Accelerometer specific force in body FRD, m/s² (≈ (0, 0, -g0) in level hover)."""

    time_us: int
    accel_b: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class VelocityIn:
    """Ground velocity in NED, m/s (LOCAL_POSITION_NED vx, vy, vz)."""

    time_us: int
    vel_n: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class ThrustIn:
    """Thrust source reading: per-rotor RPM or PWM µs, or ``(total_thrust_N,)``."""

    time_us: int
    values: tuple[float, ...]
    kind: str = "rpm"


class SampleFlag(IntFlag):
    """Why a tick's sample is not usable (0 = usable)."""

    OK = 0
    NO_ATTITUDE = 1
    NO_IMU = 2
    NO_VELOCITY = 4
    NO_THRUST = 8
    STALE_ATTITUDE = 16
    STALE_IMU = 32
    STALE_VELOCITY = 64
    STALE_THRUST = 128
    REBOOT = 256
    """The autopilot's clock went backwards: every earlier input was dropped."""


@dataclass(frozen=True, slots=True)
class Sample:
    """Inputs as they stand at one tick (time ``time_us``).

    ``q``: (w, x, y, z) body FRD → NED; ``accel_b``: FRD specific force m/s² (averaged over
    the samples since the previous tick); ``vel_n``: NED m/s; ``thrust``: per-rotor RPM/PWM
    or ``(total N,)`` as ``thrust_kind`` says. ``flags`` ≠ 0 ⇒ not usable; the numeric fields
    are then NaN where unknown.
    """

    time_us: int
    q: tuple[float, float, float, float]
    accel_b: tuple[float, float, float]
    vel_n: tuple[float, float, float]
    thrust: tuple[float, ...]
    flags: SampleFlag = SampleFlag.OK
    thrust_kind: str = "rpm"

    @property
    def usable(self) -> bool:
        """True when every input is present, fresh and finite."""
        return self.flags == SampleFlag.OK


@dataclass(frozen=True)
class SampleBatch:
    """Columnar :class:`Sample` s: ``time_us`` (N,) int64, ``q`` (N, 4), ``accel_b`` (N, 3),
    ``vel_n`` (N, 3), ``thrust`` (N, R), ``flags`` (N,) int (SampleFlag bits)."""

    time_us: np.ndarray
    q: np.ndarray
    accel_b: np.ndarray
    vel_n: np.ndarray
    thrust: np.ndarray
    flags: np.ndarray
    thrust_kind: str = "rpm"

    def __len__(self) -> int:
        return len(self.time_us)

    def row(self, i: int) -> Sample:
        """The i-th sample as a streaming :class:`Sample`."""
        return Sample(
            time_us=int(self.time_us[i]),
            q=tuple(float(x) for x in self.q[i]),
            accel_b=tuple(float(x) for x in self.accel_b[i]),
            vel_n=tuple(float(x) for x in self.vel_n[i]),
            thrust=tuple(float(x) for x in self.thrust[i]),
            flags=SampleFlag(int(self.flags[i])),
            thrust_kind=self.thrust_kind,
        )

    @staticmethod
    def from_samples(samples: list[Sample]) -> SampleBatch:
        """Stack streaming samples (all with the same thrust width) into columns."""
        kind = samples[0].thrust_kind if samples else "rpm"
        return SampleBatch(
            time_us=np.array([s.time_us for s in samples], dtype=np.int64),
            q=np.array([s.q for s in samples], dtype=float).reshape(-1, 4),
            accel_b=np.array([s.accel_b for s in samples], dtype=float).reshape(-1, 3),
            vel_n=np.array([s.vel_n for s in samples], dtype=float).reshape(-1, 3),
            thrust=np.array([s.thrust for s in samples], dtype=float).reshape(len(samples), -1),
            flags=np.array([int(s.flags) for s in samples], dtype=np.int64),
            thrust_kind=kind,
        )


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols))


@dataclass(frozen=True)
class TelemetryLog:
    """A flight's input streams as columns, each sorted by time within a boot.

    ``att_t`` (Na,) int64 µs, ``att_q`` (Na, 4) w,x,y,z FRD→NED; ``imu_t``, ``imu_accel``
    (Ni, 3) FRD m/s²; ``vel_t``, ``vel_n`` (Nv, 3) NED m/s; ``thr_t``, ``thr`` (Nt, R) as
    ``thrust_kind``. ``accel_derived`` is True when a reader built ``imu_accel`` from
    differentiated velocity because the log had no accelerometer. ``source`` names the file.
    """

    att_t: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    att_q: np.ndarray = field(default_factory=lambda: _empty(4))
    imu_t: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    imu_accel: np.ndarray = field(default_factory=lambda: _empty(3))
    vel_t: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    vel_n: np.ndarray = field(default_factory=lambda: _empty(3))
    thr_t: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    thr: np.ndarray = field(default_factory=lambda: _empty(4))
    thrust_kind: str = "rpm"
    accel_derived: bool = False
    source: str = ""
