"""Log readers: MAVLink .tlog, ArduPilot DataFlash .bin, PX4 ULog, CSV → one table.

>>> log = read_log("flight.tlog")                 # TelemetryLog, or LogReadError
>>> res = read_log_detailed("flight.ulg")         # ReadResult: .log, .issues, .format

Every reader gives a :class:`~windd.core.telemetry.TelemetryLog` in the autopilot's time
base (int µs since boot), streams sorted in time within each boot (a .tlog can span an
autopilot reboot: :func:`split_boots` gives one log per boot), ``source`` = the file path.
The format is recognised by content (magic bytes / CSV header), then by extension.

Arguments common to all: ``thrust_source`` ``"rpm" | "pwm" | "thrust" | None`` (None: the
first available of rpm, pwm, thrust); ``rotors`` (None: inferred — the ESC/output columns
that are ever non-zero, or that move for PX4 PWM outputs; pass the vehicle's rotor count
when the log has other outputs in use).

Errors (see :mod:`windd.logs.errors`): :func:`read_log` raises :class:`LogReadError` on the
first issue (truncation, corruption, bad rows) with ``err.partial`` = everything read and
``err.issues``; :func:`read_log_detailed` returns the log and the issues instead. A missing
required stream always raises :class:`MissingStreamsError` (``err.partial`` attached).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from windd.core.telemetry import TelemetryLog
from windd.logs.errors import LogIssue, LogReadError, MissingStreamsError, UnknownFormatError
from windd.logs.table import split_boots
from windd.mavlink.decode import InputLimits

__all__ = [
    "FORMATS",
    "LogIssue",
    "LogReadError",
    "MissingStreamsError",
    "ReadResult",
    "UnknownFormatError",
    "detect_format",
    "read_log",
    "read_log_detailed",
    "split_boots",
]

FORMATS = ("tlog", "dataflash", "ulog", "csv")
_EXT = {".tlog": "tlog", ".bin": "dataflash", ".ulg": "ulog", ".csv": "csv"}


@dataclass
class ReadResult:
    """A log, its format, the issues met while reading, and format-specific extras
    (``stats``: the MAVLink decoder's counters for .tlog; ``topics``: ULog topics)."""

    log: TelemetryLog
    format: str
    issues: list[LogIssue] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)


def detect_format(path: str | os.PathLike[str]) -> str:
    """One of :data:`FORMATS`, from the first bytes, else the extension."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such log file")
    with p.open("rb") as fh:
        head = fh.read(512)
    if head.startswith(b"ULog"):
        return "ulog"
    if head[:2] == b"\xa3\x95":
        return "dataflash"
    if len(head) > 8 and head[8] in (0xFD, 0xFE):
        return "tlog"
    text = head.decode("utf-8", errors="replace")
    first = next((ln for ln in text.splitlines() if ln.strip() and not ln.startswith("#")), "")
    if "time_s" in first.split(","):
        return "csv"
    fmt = _EXT.get(p.suffix.lower())
    if fmt is None:
        raise UnknownFormatError(str(p), "not a .tlog, DataFlash .bin, ULog or windd CSV file")
    return fmt


def read_log_detailed(
    path: str | os.PathLike[str],
    thrust_source: str | None = None,
    *,
    rotors: int | None = None,
    fmt: str | None = None,
    system_id: int | None = None,
    limits: InputLimits | None = None,
) -> ReadResult:
    """Read any supported log; damage is listed in ``ReadResult.issues``. ``system_id``
    (.tlog only): use only that vehicle's messages (None: all); ``limits`` (.tlog only): the
    decoder's plausibility bounds (None: the widest, :class:`InputLimits` defaults)."""
    fmt = fmt or detect_format(path)
    if fmt == "tlog":
        from windd.logs.tlog import read_tlog

        r = read_tlog(path, thrust_source=thrust_source, rotors=rotors, system_id=system_id,
                      limits=limits)
        return ReadResult(r.log, fmt, r.issues, {"stats": r.stats})
    if fmt == "dataflash":
        from windd.logs.dataflash import read_dataflash

        d = read_dataflash(path, thrust_source=thrust_source, rotors=rotors)
        return ReadResult(d.log, fmt, d.issues)
    if fmt == "ulog":
        from windd.logs.ulog import read_ulog

        u = read_ulog(path, thrust_source=thrust_source, rotors=rotors)
        return ReadResult(u.log, fmt, u.issues, {"topics": u.topics})
    if fmt == "csv":
        from windd.logs.csv_log import read_csv_log

        c = read_csv_log(path, thrust_source=thrust_source, rotors=rotors)
        return ReadResult(c.log, fmt, c.issues)
    raise ValueError(f"unknown log format {fmt!r}; one of {FORMATS}")


def read_log(
    path: str | os.PathLike[str],
    thrust_source: str | None = None,
    *,
    rotors: int | None = None,
    fmt: str | None = None,
    system_id: int | None = None,
    limits: InputLimits | None = None,
) -> TelemetryLog:
    """Read any supported log into a :class:`TelemetryLog`; raise :class:`LogReadError`
    (with ``partial`` and ``issues``) if the file is damaged anywhere."""
    res = read_log_detailed(path, thrust_source, rotors=rotors, fmt=fmt, system_id=system_id,
                            limits=limits)
    if res.issues:
        first = res.issues[0]
        raise LogReadError(
            str(path), first.message, position=first.position, issues=res.issues, partial=res.log
        )
    return res.log
