"""Assemble per-stream columns into a :class:`~windd.core.telemetry.TelemetryLog`.

Shared by every reader: sorting in time (within each boot: a log that spans an autopilot
reboot keeps its boots in file order, each sorted), choosing the thrust source, trimming
unused rotor columns, deriving acceleration from velocity when the log has no
accelerometer, and the required-stream check.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from windd.core.reboot import reboot_steps
from windd.core.telemetry import TelemetryLog
from windd.logs.derive import accel_from_velocity
from windd.logs.errors import LogIssue, MissingStreamsError

REQUIRED = ("attitude", "velocity", "thrust")
"""Streams a log must have; ``imu`` is derived from velocity when absent."""


def boot_index(t: np.ndarray) -> np.ndarray:
    """Boot number (N,) of each time: a step back of more than REBOOT_BACKSTEP_US starts a
    new boot (:func:`windd.core.reboot.reboot_steps`, the decoder's rule)."""
    t = np.asarray(t, dtype=np.int64)
    if len(t) < 2:
        return np.zeros(len(t), np.int64)
    return np.concatenate([[0], np.cumsum(reboot_steps(t))])


def sort_stream(t: np.ndarray, *cols: np.ndarray) -> tuple[np.ndarray, ...]:
    """Stable sort of one stream by time within each boot (boots stay in file order)."""
    t = np.asarray(t, dtype=np.int64)
    if len(t) < 2 or bool(np.all(t[1:] >= t[:-1])):
        return (t, *cols)
    order = np.lexsort((t, boot_index(t)))
    return (t[order], *(c[order] for c in cols))


def derive_accel(
    vel_t: np.ndarray, vel_n: np.ndarray, att_t: np.ndarray, att_q: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~windd.logs.derive.accel_from_velocity` boot by boot."""
    vb, ab = boot_index(vel_t), boot_index(att_t)
    ts, accs = [np.zeros(0, np.int64)], [np.zeros((0, 3))]
    for b in np.unique(vb):
        v, a = vb == b, ab == b
        if v.sum() >= 3 and a.sum() >= 2:
            t, acc = accel_from_velocity(vel_t[v], vel_n[v], att_t[a], att_q[a])
            ts.append(t)
            accs.append(acc)
    return np.concatenate(ts), np.concatenate(accs)


def trim_rotors(thr: np.ndarray, rotors: int | None) -> np.ndarray:
    """Keep ``rotors`` columns, or (``None``) up to the last column that is ever non-zero."""
    if rotors is not None:
        return thr[:, :rotors]
    if thr.shape[1] == 0 or len(thr) == 0:
        return thr
    used = np.flatnonzero(np.any(thr != 0, axis=0))
    return thr[:, : (int(used[-1]) + 1 if len(used) else 1)]


def rows_to_array(
    rows: Sequence[tuple[float, ...]], times: Sequence[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Thrust rows of possibly growing width → (t (N,), values (N, W)) keeping the rows of
    the final width W (earlier, narrower rows predate the discovery of more rotors)."""
    if not rows:
        return np.zeros(0, np.int64), np.zeros((0, 0))
    width = max(len(r) for r in rows)
    keep = [i for i, r in enumerate(rows) if len(r) == width]
    t = np.fromiter((times[i] for i in keep), dtype=np.int64, count=len(keep))
    v = np.array([rows[i] for i in keep], dtype=float).reshape(len(keep), width)
    return t, v


def _thrust_cols(thr: np.ndarray, n: int) -> np.ndarray:
    thr = np.asarray(thr, float)
    return thr.reshape(n, -1) if n else np.zeros((0, thr.shape[1] if thr.ndim == 2 else 0))


def build_log(
    path: str,
    *,
    att: tuple[np.ndarray, np.ndarray],
    imu: tuple[np.ndarray, np.ndarray] | None,
    vel: tuple[np.ndarray, np.ndarray],
    thrust: dict[str, tuple[np.ndarray, np.ndarray]],
    thrust_source: str | None,
    rotors: int | None,
    looked_for: dict[str, str],
    trim: bool = True,
    issues: Sequence[LogIssue] = (),
) -> TelemetryLog:
    """Make the log; raise :class:`MissingStreamsError` (with the partial log) if a required
    stream is empty. ``thrust`` maps kind → (t, values); ``thrust_source`` ``None`` picks
    ``rpm`` > ``pwm`` > ``thrust`` by availability. ``looked_for`` maps a stream name to
    the messages/topics/columns searched, for the error text. ``trim`` False keeps every
    thrust column (formats that name their rotor columns explicitly). ``issues`` found while
    reading are named in a missing-stream error (damage may be why a stream is missing)."""
    att_t, att_q = sort_stream(*att)
    vel_t, vel_n = sort_stream(*vel)
    kinds = [thrust_source] if thrust_source else ["rpm", "pwm", "thrust"]
    kind = next((k for k in kinds if k in thrust and len(thrust[k][0])), kinds[0])
    thr_t, thr = thrust.get(kind, (np.zeros(0, np.int64), np.zeros((0, 0))))
    thr_t, thr = sort_stream(thr_t, thr)
    if kind != "thrust" and trim:
        thr = trim_rotors(thr, rotors)
    derived = False
    if imu is not None and len(imu[0]):
        imu_t, imu_accel = sort_stream(*imu)
    elif len(att_t) >= 2 and len(vel_t) >= 3:
        imu_t, imu_accel = derive_accel(vel_t, vel_n, att_t, np.asarray(att_q, float))
        derived = True
    else:
        imu_t, imu_accel = np.zeros(0, np.int64), np.zeros((0, 3))
    log = TelemetryLog(
        att_t=att_t,
        att_q=np.asarray(att_q, float).reshape(-1, 4),
        imu_t=imu_t,
        imu_accel=np.asarray(imu_accel, float).reshape(-1, 3),
        vel_t=vel_t,
        vel_n=np.asarray(vel_n, float).reshape(-1, 3),
        thr_t=thr_t,
        thr=_thrust_cols(thr, len(thr_t)),
        thrust_kind=kind,
        accel_derived=derived,
        source=str(path),
    )
    missing = [
        name
        for name, n in (("attitude", len(att_t)), ("velocity", len(vel_t)), ("thrust", len(thr_t)))
        if n == 0
    ]
    if missing:
        detail = "; ".join(f"{m}: looked for {looked_for.get(m, '?')}" for m in missing)
        if "thrust" in missing and thrust_source:
            detail += f" (thrust source {thrust_source!r} requested)"
        if issues:
            detail += f"; the file is also damaged ({issues[0]})"
        err = MissingStreamsError(str(path), missing, detail, partial=log)
        err.issues = list(issues)
        raise err
    return log


def split_boots(log: TelemetryLog) -> list[TelemetryLog]:
    """One log per autopilot boot (what ``alignment.align_batch`` expects), in file order.

    A stream's boot number counts its steps back in time of more than REBOOT_BACKSTEP_US
    (the decoder's rule); boots are paired across streams by that number, so a stream
    that is absent from an early boot is misassigned — such logs are rare and get one
    boot per stream's own count.
    """
    ids = {name: boot_index(getattr(log, f"{name}_t")) for name in ("att", "imu", "vel", "thr")}
    n = 1 + max((int(i[-1]) for i in ids.values() if len(i)), default=0)
    if n == 1:
        return [log]
    out = []
    for k in range(n):
        m = {name: ids[name] == k for name in ids}
        out.append(
            replace(
                log,
                att_t=log.att_t[m["att"]],
                att_q=log.att_q[m["att"]],
                imu_t=log.imu_t[m["imu"]],
                imu_accel=log.imu_accel[m["imu"]],
                vel_t=log.vel_t[m["vel"]],
                vel_n=log.vel_n[m["vel"]],
                thr_t=log.thr_t[m["thr"]],
                thr=log.thr[m["thr"]],
            )
        )
    return out
