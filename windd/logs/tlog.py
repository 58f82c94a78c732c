"""MAVLink telemetry logs (.tlog) → :class:`~windd.core.telemetry.TelemetryLog`.

A .tlog (MAVProxy, QGroundControl, Mission Planner) is a sequence of records: an 8-byte
big-endian µs UNIX timestamp (when the ground station logged it; not used — inputs keep
the autopilot's own time base) followed by one MAVLink 1 or 2 frame.

Fast path: the file is read whole and walked record by record; the frame length comes from
its header, frames of types the decoder does not use are skipped without unpacking (their
framing is still checked: the next record must start where the length says), and the rest
go through pymavlink's ``MAVLink.decode`` (CRC check, unpack) and
:class:`windd.mavlink.decode.MavlinkDecoder`. A frame that fails (bad CRC, bad framing) is
fed to the decoder as pymavlink's ``BAD_DATA`` and the reader resynchronises on the next
record that decodes; each such gap is a :class:`~windd.logs.errors.LogIssue` with its byte
offset. A record cut off by the end of the file is an issue too.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from windd.core.telemetry import AttitudeIn, ImuIn, TelemetryLog, ThrustIn, VelocityIn
from windd.logs.errors import LogIssue
from windd.logs.table import build_log, rows_to_array
from windd.mavlink.decode import DecodeStats, InputLimits, MavlinkDecoder

_V1, _V2 = 0xFE, 0xFD
_MAGICS = (_V1, _V2)
_TS = struct.Struct(">Q")
_RESYNC_WINDOW_US = 24 * 3600 * 10**6
LOOKED_FOR = {
    "attitude": "ATTITUDE or ATTITUDE_QUATERNION",
    "velocity": "LOCAL_POSITION_NED",
    "thrust": "ESC_TELEMETRY_1_TO_4.. / ESC_STATUS (rpm) or SERVO_OUTPUT_RAW (pwm)",
}


def default_dialect() -> ModuleType:
    """The pymavlink dialect module used for decoding: windd's own
    (``windd.mavlink.dialect``, which defines ESC_STATUS id 291) when it is installed and
    is, or exposes as ``.mavlink``, a generated pymavlink module; else pymavlink's bundled
    MAVLink 2 ardupilotmega (a superset of common with ESC_TELEMETRY_*, without ESC_STATUS).
    """
    os.environ.setdefault("MAVLINK20", "1")
    try:
        from windd.mavlink import dialect as own  # type: ignore[attr-defined]
    except ImportError:
        own = None
    for mod in (own, getattr(own, "mavlink", None)):
        if mod is not None and hasattr(mod, "MAVLink") and hasattr(mod, "mavlink_map"):
            return mod
    from pymavlink.dialects.v20 import ardupilotmega

    return ardupilotmega


@dataclass
class TlogResult:
    """A read .tlog: the log, issues (with byte offsets) and the decoder's counters."""

    log: TelemetryLog
    issues: list[LogIssue] = field(default_factory=list)
    stats: DecodeStats = field(default_factory=DecodeStats)


def _frame_len(data: bytes, p: int) -> int:
    """Length of the MAVLink frame starting at ``p`` (0 if no magic byte there); needs
    ``p + 3 <= len(data)``."""
    magic = data[p]
    if magic == _V2:
        return 12 + data[p + 1] + (13 if data[p + 2] & 1 else 0)
    if magic == _V1:
        return 8 + data[p + 1]
    return 0


def read_tlog(
    path: str | os.PathLike[str],
    *,
    thrust_source: str | None = None,
    rotors: int | None = None,
    system_id: int | None = None,
    dialect: ModuleType | None = None,
    limits: InputLimits | None = None,
) -> TlogResult:
    """Read a .tlog. See :func:`windd.logs.read_log` for the arguments' meaning.

    Raises :class:`~windd.logs.errors.MissingStreamsError` (partial log attached) when a
    required stream is absent; other damage is reported in ``TlogResult.issues``.
    """
    mod = dialect or default_dialect()
    data = Path(path).read_bytes()
    mav = mod.MAVLink(None)
    mav.robust_parsing = True
    decoder = MavlinkDecoder(thrust_source=thrust_source, rotors=rotors, system_id=system_id,
                             limits=limits)
    used = decoder.used_types
    wanted = {msg_id for msg_id, cls in mod.mavlink_map.items() if cls.msgname in used}
    wanted.add(291)  # ESC_STATUS, decoded when the dialect defines it
    names = {msg_id: cls.msgname for msg_id, cls in mod.mavlink_map.items()}
    issues: list[LogIssue] = []
    att_t: list[int] = []
    att_q: list[tuple[float, ...]] = []
    imu_t: list[int] = []
    imu_a: list[tuple[float, ...]] = []
    vel_t: list[int] = []
    vel_v: list[tuple[float, ...]] = []
    thr: dict[str, tuple[list[int], list[tuple[float, ...]]]] = {"rpm": ([], []), "pwm": ([], [])}
    decode_frame = mav.decode
    decode_msg = decoder.decode
    reject = decoder.count_ignored
    bad_cls: Any = mod.MAVLink_bad_data
    n = len(data)
    pos = 0
    last_good = -1  # offset of the last record that decoded (its timestamp guides resync)
    while pos < n:
        p = pos + 8
        if p + 3 > n:
            issues.append(
                LogIssue(f"byte {pos}", f"truncated record ({n - pos} bytes at end of file)")
            )
            break
        magic = data[p]
        if magic == _V2:
            end = p + 12 + data[p + 1] + (13 if data[p + 2] & 1 else 0)
            msg_id = data[p + 7] | (data[p + 8] << 8) | (data[p + 9] << 16) if end <= n else -1
        elif magic == _V1:
            end = p + 8 + data[p + 1]
            msg_id = data[p + 5] if end <= n else -1
        else:
            end = msg_id = -1
        if msg_id < 0:
            last_ts = _TS.unpack_from(data, last_good)[0] if last_good >= 0 else None
            nxt = _resync(data, pos, last_ts, decode_frame)
            if nxt >= n and end > n:
                issues.append(
                    LogIssue(
                        f"byte {pos}",
                        f"truncated record (frame needs {end - p} bytes, {n - p} left)",
                    )
                )
            else:
                why = "no MAVLink frame" if end < 0 else "frame runs past the end of the file"
                issues.append(_skip_issue(pos, nxt, n, why))
                decode_msg(bad_cls(data[p : min(max(end, p + 1), n)], why))
            pos = nxt
            continue
        if msg_id not in wanted and (end == n or (end + 8 < n and data[end + 8] in _MAGICS)):
            reject(names.get(msg_id) or f"UNKNOWN_{msg_id}")
            pos = end
            continue
        try:
            msg = decode_frame(bytearray(data[p:end]))
        except Exception as exc:  # pymavlink raises MAVError, struct.error, IndexError
            decode_msg(bad_cls(data[p:end], str(exc)))
            last_ts = _TS.unpack_from(data, last_good)[0] if last_good >= 0 else None
            nxt = _resync(data, pos, last_ts, decode_frame)
            issues.append(_skip_issue(pos, nxt, n, str(exc)))
            pos = nxt
            continue
        last_good = pos
        pos = end
        out = decode_msg(msg)
        if out is None:
            continue
        cls = out.__class__
        if cls is ImuIn:
            imu_t.append(out.time_us)
            imu_a.append(out.accel_b)
        elif cls is AttitudeIn:
            att_t.append(out.time_us)
            att_q.append(out.q)
        elif cls is VelocityIn:
            vel_t.append(out.time_us)
            vel_v.append(out.vel_n)
        elif cls is ThrustIn:
            ts, vs = thr[out.kind]
            if ts and ts[-1] == out.time_us and len(vs[-1]) == len(out.values):
                vs[-1] = out.values  # ESC groups of one instant: keep the completed row
            else:
                ts.append(out.time_us)
                vs.append(out.values)
    looked_for = dict(LOOKED_FOR)
    unknown_esc = decoder.stats.unknown_ids.get(291, 0)
    if unknown_esc:
        looked_for["thrust"] += (
            f" ({unknown_esc} ESC_STATUS frames are present, but the dialect in use,"
            f" {mod.__name__}, does not define id 291)"
        )
    log = build_log(
        str(path),
        att=(np.array(att_t, np.int64), np.array(att_q, float).reshape(-1, 4)),
        imu=(np.array(imu_t, np.int64), np.array(imu_a, float).reshape(-1, 3)),
        vel=(np.array(vel_t, np.int64), np.array(vel_v, float).reshape(-1, 3)),
        thrust={k: rows_to_array(v, t) for k, (t, v) in thr.items()},
        thrust_source=thrust_source,
        rotors=rotors,
        looked_for=looked_for,
        issues=issues,
    )
    return TlogResult(log=log, issues=issues, stats=decoder.stats)


def _skip_issue(pos: int, nxt: int, n: int, reason: str) -> LogIssue:
    if nxt >= n:
        return LogIssue(f"byte {pos}", f"corrupt data ({reason}) up to the end of the file")
    return LogIssue(f"byte {pos}", f"corrupt record ({reason}); skipped {nxt - pos} bytes")


def _resync(data: bytes, pos: int, last_ts: int | None, decode_frame: Any) -> int:
    """Offset of the next record after the damaged one at ``pos`` whose timestamp is
    plausible (within a day of the last good one) and whose frame decodes; ``len(data)``
    if there is none."""
    n = len(data)
    j = pos + 9
    while j < n:
        cands = [c for c in (data.find(b"\xfd", j), data.find(b"\xfe", j)) if c >= 0]
        if not cands:
            break
        j = min(cands)
        ts = _TS.unpack_from(data, j - 8)[0]
        if last_ts is None or abs(ts - last_ts) < _RESYNC_WINDOW_US:
            flen = _frame_len(data, j) if j + 3 <= n else 0
            if flen and j + flen <= n:
                try:
                    decode_frame(bytearray(data[j : j + flen]))
                except Exception:
                    pass
                else:
                    return j - 8
        j += 1
    return n
