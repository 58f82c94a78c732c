"""Format detection and dispatch of read_log."""

from __future__ import annotations

import os

import numpy as np
import pytest

from tests.logs.flight import Flight, tlog_records, write_csv, write_dataflash, write_tlog
from windd.logs import (
    LogReadError,
    UnknownFormatError,
    detect_format,
    read_log,
    read_log_detailed,
)

FLIGHT = Flight(duration_s=3.0)


def test_content_wins_over_extension(tmp_path):
    """Every format is recognised by its bytes, whatever the file is called."""
    write_tlog(tmp_path / "a.dat", tlog_records(FLIGHT))
    write_dataflash(tmp_path / "b.dat", FLIGHT)
    write_csv(tmp_path / "c.dat", FLIGHT)
    assert [detect_format(tmp_path / n) for n in ("a.dat", "b.dat", "c.dat")] == [
        "tlog",
        "dataflash",
        "csv",
    ]
    logs = [read_log(tmp_path / n) for n in ("a.dat", "b.dat", "c.dat")]
    # one flight, three formats: the same motion in the same time base
    for log in logs:
        assert log.att_t[0] >= 5_000_000 and np.all(np.diff(log.att_t) > 0)
        v = np.stack([np.interp(logs[2].vel_t, log.vel_t, log.vel_n[:, k]) for k in range(3)], 1)
        inner = slice(5, -5)
        assert np.abs(v[inner] - logs[2].vel_n[inner]).max() < 0.01


def test_mavlink1_frames_in_a_tlog(tmp_path):
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v10 import ardupilotmega as v1

    mav = v1.MAVLink(None, srcSystem=1, srcComponent=1)
    recs = []
    for k in range(50):
        ms = 1000 + 20 * k
        recs.append((ms * 1000, v1.MAVLink_attitude_message(ms, 0.1, 0.0, 0.5, 0, 0, 0).pack(mav)))
        recs.append(
            (ms * 1000 + 1, v1.MAVLink_local_position_ned_message(ms, 0, 0, 0, 1, 0, 0).pack(mav))
        )
        recs.append(
            (
                ms * 1000 + 2,
                v1.MAVLink_servo_output_raw_message(ms * 1000, 0, *[1500] * 4, 0, 0, 0, 0).pack(
                    mav
                ),
            )
        )
    assert recs[0][1][0] == 0xFE
    path = tmp_path / "v1.tlog"
    write_tlog(path, recs)
    log = read_log(path, "pwm")
    assert len(log.att_t) == 50 and log.thr.shape == (50, 4) and log.accel_derived


def test_unknown_and_missing_files(tmp_path):
    junk = tmp_path / "x.xyz"
    junk.write_bytes(b"\x01\x02\x03" * 10)
    with pytest.raises(UnknownFormatError) as e:
        read_log(junk)
    assert str(junk) in str(e.value)
    with pytest.raises(FileNotFoundError):
        read_log(tmp_path / "nope.tlog")


def test_empty_tlog_is_a_clear_error(tmp_path):
    path = tmp_path / "empty.tlog"
    path.write_bytes(b"")
    with pytest.raises(LogReadError) as e:
        read_log_detailed(path)
    assert "missing" in str(e.value) and str(path) in str(e.value)


def test_log_errors_cross_a_process_boundary_whole() -> None:
    """A worker process's error reaches the parent as itself (a pickled exception is rebuilt
    from its arguments; the composed message alone made unpickling fail and hid it)."""
    import pickle

    from windd.logs.errors import LogReadError, MissingStreamsError

    err = pickle.loads(pickle.dumps(MissingStreamsError("a.tlog", ["thrust"], "none seen")))
    assert isinstance(err, MissingStreamsError)
    assert err.missing == ["thrust"] and err.path == "a.tlog"
    assert str(err) == "a.tlog: missing thrust stream(s): none seen"
    err = pickle.loads(pickle.dumps(LogReadError("b.tlog", "truncated", position="byte 9")))
    assert str(err) == "b.tlog: byte 9: truncated" and err.position == "byte 9"
