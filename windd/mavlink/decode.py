"""pymavlink messages → the estimator's streaming inputs, every rejection counted.

:class:`MavlinkDecoder` turns one pymavlink message object at a time into an
:class:`~windd.core.telemetry.AttitudeIn`, :class:`~windd.core.telemetry.ImuIn`,
:class:`~windd.core.telemetry.VelocityIn` or :class:`~windd.core.telemetry.ThrustIn`, or
``None`` (not an input, or rejected). It is used per message by the daemon and over whole
logs by the .tlog reader, so the hot path is plain attribute access and comparisons.

Inputs (frames and units as DESIGN.md):

* ``ATTITUDE`` roll/pitch/yaw rad → quaternion (w, x, y, z) FRD→NED via
  :func:`windd.core.frames.euler_to_quat` (an unwrapped yaw is wrapped,
  :data:`YAW_MAX_RAD`); ``ATTITUDE_QUATERNION`` q1..q4 (normalised).
  While ``ATTITUDE_QUATERNION`` flows (one accepted within :data:`QUAT_FRESH_US` of an
  ``ATTITUDE``'s time), ``ATTITUDE`` is "superseded" (both describe the same estimate; the
  quaternion has no gimbal-lock singularity); when the quaternions stop, ``ATTITUDE`` is
  used again (one stray quaternion does not mute ``ATTITUDE``).
* ``HIGHRES_IMU`` x/y/zacc m/s² FRD, only when ``fields_updated`` has bits 0–2 set.
* ``LOCAL_POSITION_NED`` vx/vy/vz m/s NED.
* Thrust: ``ESC_TELEMETRY_1_TO_4`` / ``_5_TO_8`` / ``_9_TO_12`` (rpm, 4 ESCs each),
  ``ESC_STATUS`` (id 291, PX4; ``index`` = first ESC, ``rpm`` int32[4]) → kind ``"rpm"``;
  ``SERVO_OUTPUT_RAW`` port 0 servoN_raw µs → kind ``"pwm"``. A ``ThrustIn`` carries one
  value per rotor and is emitted once every rotor's slot has been filled; later messages
  refresh their group and re-emit with the other groups' latest values.

Time base: the autopilot's own clock, ``time_boot_ms·1000`` or ``time_usec`` → ``time_us``
(int µs since boot). ``SERVO_OUTPUT_RAW.time_usec`` is uint32 (wraps every 71.6 min) and is
unwrapped against the link's latest time. ``ESC_TELEMETRY_*`` carry no timestamp: they get
the latest autopilot time seen on this link (from any accepted input, or a clock-only
message such as ``SYSTEM_TIME`` from the same system/component as the first accepted input —
a ground station's own SYSTEM_TIME in the same .tlog must not count), so they lag the true
sample time by up to one period of the fastest timestamped stream; before any time is
known they are rejected as ``no_time``.

Per stream (attitude, imu, velocity, thrust) time must increase (thrust: not decrease,
because the ESC groups of one instant share a time). A step back of more than
:data:`~windd.core.reboot.REBOOT_BACKSTEP_US` (:func:`windd.core.reboot.is_reboot`) is an
autopilot reboot: the message is accepted, ``stats.reboots``
counts it, and all per-stream state starts afresh; a smaller step back or a repeat is
rejected as ``time_not_monotonic``.

Time jumps on a live link (:mod:`windd.mavlink.time_guards`): the daemon sets
``horizon_us`` (a message stamped later than the autopilot's plausible present is rejected as
``time_jump``, never a new time base), ``confirm_jumps`` with ``now_local_us`` (a big step
back is a new time base only once agreeing frames of several streams confirm it; until then
each is rejected as ``time_jump``) and reads ``clock_sample`` (which accepted frames may move
its clock). Off by default: log readers keep the plain per-stream rule above.

Plausibility: every value must lie within the physical bounds of :class:`InputLimits`
(acceleration, speed, rotor speed, PWM range); the daemon and replay pass the vehicle's own
(rotor speed against its ``rpm_max``, the PWM range of its curve), so a spoofed or corrupted
frame that is CRC-valid but physically absurd never reaches the estimator.

Nothing non-finite leaves the decoder. Rejection kinds (:data:`REJECT_KINDS`) are counted
in :class:`DecodeStats` (:mod:`windd.mavlink.decode_stats`); the bounds are
:class:`InputLimits` (:mod:`windd.mavlink.limits`).
"""

from __future__ import annotations

import contextlib
import math
from typing import Any

from windd.core.frames import euler_to_quat
from windd.core.modes import THRUST_KINDS
from windd.core.reboot import REBOOT_BACKSTEP_US, is_reboot
from windd.core.telemetry import AttitudeIn, ImuIn, ThrustIn, VelocityIn
from windd.mavlink.decode_stats import REJECT_KINDS, UNKNOWN_IDS_KEPT, DecodeStats
from windd.mavlink.limits import InputLimits
from windd.mavlink.time_guards import (
    CLOCK_SLACK_US,
    REBOOT_CONFIRM_STREAMS,
    REBOOT_CONFIRM_US,
    TIME_AHEAD_START_US,
    TIME_AHEAD_US,
    confirm_jump,
)

Input = AttitudeIn | ImuIn | VelocityIn | ThrustIn

QUAT_NORM_TOL = 0.01
"""Largest accepted | |q| − 1 | of an ATTITUDE_QUATERNION (dimensionless)."""
QUAT_FRESH_US = 500_000
"""An ``ATTITUDE_QUATERNION`` this recent (µs) supersedes ``ATTITUDE``."""
YAW_MAX_RAD = 64 * 2 * math.pi
"""Largest accepted |ATTITUDE.yaw|, rad. Yaw is periodic: an autopilot that reports it
unwrapped (beyond ±π, ±2π) is wrapped into (−π, π]; beyond 64 turns float32 has lost the
precision of a heading, so larger values are refused as ``out_of_range``."""


_2PI = 2.0 * math.pi
_PI = math.pi + 1e-3
_HALF_PI = 0.5 * math.pi + 1e-3
_ACCEL_BITS = 0b111
_ESC_TELEM_OFFSET = {f"ESC_TELEMETRY_{i + 1}_TO_{i + 4}": i for i in range(0, 32, 4)}
"""ESC_TELEMETRY_1_TO_4 ... _29_TO_32 → index of the group's first rotor."""
_SERVO_FIELDS = tuple(f"servo{i}_raw" for i in range(1, 17))
CLOCK_TYPES = frozenset({"SYSTEM_TIME", "GLOBAL_POSITION_INT", "SCALED_IMU", "SCALED_IMU2",
                         "SCALED_IMU3", "SCALED_PRESSURE", "RC_CHANNELS", "NAMED_VALUE_FLOAT",
                         "ATTITUDE_TARGET"})
"""Types whose ``time_boot_ms`` moves the link's latest time (the ESC_TELEMETRY stamps)."""
_THRUST_SOURCES = (None, *THRUST_KINDS)


def _classify(values: tuple[float, ...] | list[float]) -> str:
    """Rejection kind of a value set that failed the fast range test."""
    return "out_of_range" if all(math.isfinite(v) for v in values) else "nonfinite"


class MavlinkDecoder:
    """Stateful per-link decoder (clock, per-stream last times, ESC slots).

    ``thrust_source``: ``"rpm"`` (ESC messages only), ``"pwm"`` (SERVO_OUTPUT_RAW only),
    ``"thrust"`` (no MAVLink thrust input: all ignored) or ``None`` (emit both kinds and let
    the caller choose). ``rotors``: rotor count; ``None`` learns the width from the messages
    (4 per ESC group seen, 16 servo channels) for a reader to trim later.
    ``system_id``: accept only messages from this system (``None``: any).
    """

    def __init__(
        self,
        *,
        thrust_source: str | None = None,
        rotors: int | None = None,
        system_id: int | None = None,
        confirm_jumps: int = 1,
        limits: InputLimits | None = None,
    ) -> None:
        if thrust_source not in _THRUST_SOURCES:
            raise ValueError(
                f"thrust_source must be one of {_THRUST_SOURCES}, not {thrust_source!r}"
            )
        if rotors is not None and not 1 <= rotors <= 32:
            raise ValueError(f"rotors must be in 1..32, not {rotors}")
        self.thrust_source = thrust_source
        self.rotors = rotors
        self.system_id = system_id
        self.component_id: int | None = None
        """Accept inputs only from this component of ``system_id`` (None: any)."""
        if confirm_jumps < 1:
            raise ValueError(f"confirm_jumps must be >= 1, not {confirm_jumps}")
        self.confirm_jumps = confirm_jumps
        self.limits = limits or InputLimits()
        lim = self.limits
        self._acc2 = lim.accel_max_m_s2 ** 2
        self._acc_xy = lim.accel_xy_max_m_s2
        self._vel2 = lim.speed_max_m_s ** 2
        self._rpm_max = lim.rpm_max
        self._pwm_lo, self._pwm_hi = lim.pwm_min_us, lim.pwm_max_us
        self.horizon_us: int | None = None
        """Latest plausible autopilot time (µs) now; None = no limit (set by the caller)."""
        self.now_local_us: int | None = None
        """The caller's local arrival time (µs) of the messages being decoded; with it, a new
        time base must arrive over :data:`REBOOT_CONFIRM_US` (None: no such requirement)."""
        self.clock_sample: tuple[int, int] | None = None
        """(stream 0..3, autopilot µs) of the last decoded message when it carried its own
        timestamp, was accepted, and advanced its stream by no more than the local time
        since that stream's previous frame (+ :data:`CLOCK_SLACK_US`); None otherwise."""
        self.stats = DecodeStats()
        self._autopilot: tuple[int, int] | None = None
        want_rpm = thrust_source in (None, "rpm")
        want_pwm = thrust_source in (None, "pwm")
        self._handlers: dict[str, Any] = {
            "ATTITUDE": self._attitude,
            "ATTITUDE_QUATERNION": self._attitude_quaternion,
            "HIGHRES_IMU": self._highres_imu,
            "LOCAL_POSITION_NED": self._local_position,
            "BAD_DATA": self._bad_data,
        }
        if want_rpm:
            for name in _ESC_TELEM_OFFSET:
                self._handlers[name] = self._esc_telemetry
            self._handlers["ESC_STATUS"] = self._esc_status
        if want_pwm:
            self._handlers["SERVO_OUTPUT_RAW"] = self._servo_output
        self._reset_state()

    def _reset_state(self) -> None:
        self.latest_time_us: int | None = None
        """Latest autopilot time (µs since boot) seen on this link, or None."""
        self._t_att = self._t_imu = self._t_vel = self._t_rpm = self._t_pwm = -1
        self._t_quat = -1
        self._jump: tuple[int, int, set[int], int | None] | None = None
        """Pending new time base: (latest time, messages, streams, first local arrival)."""
        self._prev: list[tuple[int, int] | None] = [None] * 4
        """Per stream: (autopilot µs, local µs) of its last accepted own-time frame."""
        width = self.rotors or 0
        self._rpm: list[float] = [0.0] * width
        self._rpm_filled: list[bool] = [False] * width

    def decode(self, msg: Any) -> Input | None:
        """Decode one pymavlink message; ``None`` if it is no input or was rejected."""
        mtype = msg.get_type()
        handler = self._handlers.get(mtype)
        self.clock_sample = None
        if handler is None:
            if mtype in CLOCK_TYPES and self._autopilot == (
                msg.get_srcSystem(),
                msg.get_srcComponent(),
            ):
                t = msg.time_boot_ms * 1000
                h = self.horizon_us
                if (self.latest_time_us is None or t > self.latest_time_us) and (
                        h is None or t <= h):
                    self.latest_time_us = t
            self._reject("ignored", mtype)
            return None
        if (
            self.system_id is not None
            and mtype != "BAD_DATA"
            and msg.get_srcSystem() != self.system_id
        ):
            self._reject("other_system", mtype)
            return None
        if (self.component_id is not None and mtype != "BAD_DATA"
                and msg.get_srcComponent() != self.component_id):
            self._reject("other_component", mtype)
            return None
        self.stats.received[mtype] += 1
        out = handler(msg, mtype)
        if out is not None and self._autopilot is None:
            self._autopilot = (msg.get_srcSystem(), msg.get_srcComponent())
        return out

    @property
    def used_types(self) -> frozenset[str]:
        """Message types this decoder reads (inputs, clock sources, BAD_DATA); a caller may
        skip unpacking any other type and report it with :meth:`count_ignored`."""
        return frozenset(self._handlers) | CLOCK_TYPES

    def count_ignored(self, mtype: str) -> None:
        """Count a message the caller skipped without decoding as ``ignored``."""
        self._reject("ignored", mtype)

    # -- bookkeeping -------------------------------------------------------------------

    def _reject(self, kind: str, mtype: str) -> None:
        st = self.stats
        st.rejected[kind] += 1
        if mtype.startswith("UNKNOWN_"):
            with contextlib.suppress(ValueError):
                st.count_unknown(int(mtype[8:]))
            mtype = "UNKNOWN"
        st.rejected_by_type[(mtype, kind)] += 1

    def _check_time(self, t: int, last: int, mtype: str, stream: int,
                    allow_equal: bool = False, own_time: bool = True) -> bool:
        """True if ``t`` may follow ``last`` in ``stream`` (0 attitude, 1 IMU, 2 velocity,
        3 thrust); handles reboots (resets state, returns True).

        ``own_time=False``: ``t`` was borrowed from the link clock (ESC_TELEMETRY), so it
        says nothing for or against a new time base."""
        h = self.horizon_us
        ahead = h is not None and t > h
        # With the live-link guards on, a stream back by more than a reboot step from the
        # link's own clock is a jump too, even when its own last time is older still (it
        # was just reset): else a wrongly confirmed jump of one stream leaves it, and the
        # ESC times borrowed from the link clock, in another time base for good.
        behind = (own_time and self.confirm_jumps > 1 and self.latest_time_us is not None
                  and is_reboot(self.latest_time_us, t))
        if not (ahead or behind):
            if t > last or (allow_equal and t == last):
                if own_time:
                    self._jump = None
                    self._sample(stream, t)
                return True
            if not is_reboot(last, t):
                self._reject("time_not_monotonic", mtype)
                return False
        if ahead:
            # An autopilot's clock never jumps forward: this is an outlier, never a reboot.
            self._reject("time_jump", mtype)
            return False
        if own_time and self._confirm_jump(t, stream):
            self.stats.reboots += 1
            self._reset_state()
            self.horizon_us = None  # it was in the old time base
            return True
        self._reject("time_jump", mtype)
        return False

    def _sample(self, stream: int, t: int) -> None:
        now = self.now_local_us
        prev = self._prev[stream]
        if now is None:
            self.clock_sample = (stream, t)
            return
        if prev is None or t - prev[0] <= now - prev[1] + CLOCK_SLACK_US:
            self.clock_sample = (stream, t)
        self._prev[stream] = (t, now)

    def _confirm_jump(self, t: int, stream: int) -> bool:
        """Count ``t`` towards a new time base (:func:`~windd.mavlink.time_guards.confirm_jump`);
        True once it is confirmed."""
        ok, self._jump = confirm_jump(self._jump, t, stream, self.now_local_us,
                                      self.confirm_jumps)
        return ok

    def _clock(self, t: int) -> None:
        if self.latest_time_us is None or t > self.latest_time_us:
            self.latest_time_us = t

    # -- handlers ----------------------------------------------------------------------

    def _bad_data(self, msg: Any, mtype: str) -> None:
        self._reject("bad_data", mtype)

    def _attitude(self, msg: Any, mtype: str) -> AttitudeIn | None:
        t = msg.time_boot_ms * 1000
        if self._t_quat >= 0 and t - self._t_quat <= QUAT_FRESH_US:
            self._reject("superseded", mtype)
            return None
        r, p, y = msg.roll, msg.pitch, msg.yaw
        if not (abs(r) <= _PI and abs(p) <= _HALF_PI and abs(y) <= YAW_MAX_RAD):
            self._reject(_classify((r, p, y)), mtype)
            return None
        if not -_PI <= y <= _PI:
            y = math.remainder(y, _2PI)
        if not self._check_time(t, self._t_att, mtype, 0):
            return None
        self._t_att = t
        self._clock(t)
        self.stats.accepted[mtype] += 1
        return AttitudeIn(t, euler_to_quat(r, p, y))

    def _attitude_quaternion(self, msg: Any, mtype: str) -> AttitudeIn | None:
        w, x, y, z = msg.q1, msg.q2, msg.q3, msg.q4
        n2 = w * w + x * x + y * y + z * z
        if not n2 < 4.0:  # catches NaN/Inf too
            self._reject(_classify((w, x, y, z)), mtype)
            return None
        n = math.sqrt(n2)
        if abs(n - 1.0) > QUAT_NORM_TOL:
            self._reject("quat_norm", mtype)
            return None
        t = msg.time_boot_ms * 1000
        if not self._check_time(t, self._t_att, mtype, 0):
            return None
        self._t_att = t
        self._t_quat = t
        self._clock(t)
        self.stats.accepted[mtype] += 1
        return AttitudeIn(t, (w / n, x / n, y / n, z / n))

    def _highres_imu(self, msg: Any, mtype: str) -> ImuIn | None:
        if msg.fields_updated & _ACCEL_BITS != _ACCEL_BITS:
            self._reject("no_accel", mtype)
            return None
        ax, ay, az = msg.xacc, msg.yacc, msg.zacc
        xy = self._acc_xy
        if not (ax * ax + ay * ay + az * az <= self._acc2 and abs(ax) <= xy and abs(ay) <= xy
                and az <= xy):
            self._reject(_classify((ax, ay, az)), mtype)
            return None
        t = msg.time_usec
        if not self._check_time(t, self._t_imu, mtype, 1):
            return None
        self._t_imu = t
        self._clock(t)
        self.stats.accepted[mtype] += 1
        return ImuIn(t, (ax, ay, az))

    def _local_position(self, msg: Any, mtype: str) -> VelocityIn | None:
        vx, vy, vz = msg.vx, msg.vy, msg.vz
        if not vx * vx + vy * vy + vz * vz <= self._vel2:
            self._reject(_classify((vx, vy, vz)), mtype)
            return None
        t = msg.time_boot_ms * 1000
        if not self._check_time(t, self._t_vel, mtype, 2):
            return None
        self._t_vel = t
        self._clock(t)
        self.stats.accepted[mtype] += 1
        return VelocityIn(t, (vx, vy, vz))

    def _esc_telemetry(self, msg: Any, mtype: str) -> ThrustIn | None:
        t = self.latest_time_us
        if t is None:
            self._reject("no_time", mtype)
            return None
        return self._rpm_group(t, _ESC_TELEM_OFFSET[mtype], msg.rpm, mtype, own_time=False)

    def _esc_status(self, msg: Any, mtype: str) -> ThrustIn | None:
        t, index = msg.time_usec, msg.index
        if index % 4 or not 0 <= index < 32:
            self._reject("out_of_range", mtype)
            return None
        out = self._rpm_group(t, index, msg.rpm, mtype)
        if self._t_rpm == t:  # accepted, even if the rotor set is not complete yet
            self._clock(t)
        return out

    def _rpm_group(self, t: int, offset: int, rpm: Any, mtype: str,
                   own_time: bool = True) -> ThrustIn | None:
        """Store one group of 4 ESC speeds starting at rotor ``offset``; emit when complete."""
        width = self.rotors if self.rotors is not None else max(len(self._rpm), offset + 4)
        n = min(4, width - offset)
        if n <= 0:
            self._reject("ignored", mtype)
            return None
        vals = [float(v) for v in rpm[:n]]
        hi = self._rpm_max
        for v in vals:
            if not 0.0 <= v <= hi:
                self._reject(_classify(vals), mtype)
                return None
        if not self._check_time(t, self._t_rpm, mtype, 3, allow_equal=True, own_time=own_time):
            return None
        self._t_rpm = t
        if len(self._rpm) < width:
            grow = width - len(self._rpm)
            self._rpm.extend([0.0] * grow)
            self._rpm_filled.extend([False] * grow)
        self._rpm[offset : offset + n] = vals
        self._rpm_filled[offset : offset + n] = [True] * n
        self.stats.accepted[mtype] += 1
        if not all(self._rpm_filled):
            return None
        return ThrustIn(t, tuple(self._rpm), "rpm")

    def _servo_output(self, msg: Any, mtype: str) -> ThrustIn | None:
        if msg.port != 0:
            self._reject("ignored", mtype)
            return None
        names = _SERVO_FIELDS[: self.rotors] if self.rotors is not None else _SERVO_FIELDS
        vals = tuple(float(getattr(msg, name, 0)) for name in names)
        lo, hi = self._pwm_lo, self._pwm_hi
        for v in vals:
            if v != 0.0 and not lo <= v <= hi:
                self._reject("out_of_range", mtype)
                return None
        t = msg.time_usec
        latest = self.latest_time_us
        if latest is not None and latest > 0xFFFFFFFF:
            t += ((latest - t + (1 << 31)) >> 32) << 32
        if not self._check_time(t, self._t_pwm, mtype, 3):
            return None
        self._t_pwm = t
        self._clock(t)
        self.stats.accepted[mtype] += 1
        return ThrustIn(t, vals, "pwm")


__all__ = ["CLOCK_SLACK_US", "REBOOT_BACKSTEP_US", "REBOOT_CONFIRM_STREAMS", "REBOOT_CONFIRM_US",
           "REJECT_KINDS", "TIME_AHEAD_START_US", "TIME_AHEAD_US", "UNKNOWN_IDS_KEPT",
           "DecodeStats", "Input", "InputLimits", "MavlinkDecoder"]
