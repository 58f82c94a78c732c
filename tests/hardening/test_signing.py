"""MAVLink 2 signing on the autopilot link, live against the simulated vehicle, and the key
and timestamp rules (windd/service/signing.py)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.service.harness import DaemonThread, GcsListener, daemon_config, sim_vehicle, wait_for
from windd.cli import main
from windd.mavlink.dialect import encoder
from windd.schema import ConfigError
from windd.service.signing import RESTART_MARGIN, Signing, load_key, read_timestamp, wall_timestamp

START_S = 225.0
KEY = bytes(range(32))


def _key_file(tmp: Path, mode: int = 0o600, data: bytes = KEY) -> Path:
    p = tmp / "signing.key"
    p.write_bytes(data)
    os.chmod(p, mode)
    return p


@pytest.mark.parametrize("mode", [0o640, 0o604, 0o644, 0o660])
def test_key_readable_by_group_or_others_is_refused_exit_78(tmp_path, capsys, mode):
    kf = _key_file(tmp_path, mode)
    cfg = tmp_path / "windd.yaml"
    cfg.write_text(f"vehicle: {daemon_config('tcp:127.0.0.1:9', []).vehicle}\n"
                   f"autopilot: {{url: 'tcp:127.0.0.1:9', signing: {{key_file: {kf}}}}}\n")
    assert main(["run", "--config", str(cfg)]) == 78
    err = capsys.readouterr().err
    assert str(kf) in err and "chmod 600" in err and "autopilot.signing.key_file" in err, err


def test_key_formats(tmp_path):
    assert load_key(_key_file(tmp_path)) == KEY
    assert load_key(_key_file(tmp_path, data=KEY.hex().encode() + b"\n")) == KEY
    pw = load_key(_key_file(tmp_path, data=b"correct horse\n"))
    assert len(pw) == 32 and pw != KEY
    with pytest.raises(ConfigError, match="not empty"):
        load_key(_key_file(tmp_path, data=b"\n"))
    with pytest.raises(ConfigError, match="readable"):
        load_key(tmp_path / "absent.key")


def _signed_frames(ts: int, n: int = 5) -> list[bytes]:
    """Frames an autopilot signed at timestamp ``ts`` (recorded by an eavesdropper)."""
    mav = encoder(1, 1)
    mav.signing.secret_key, mav.signing.sign_outgoing = KEY, True
    mav.signing.timestamp, mav.signing.link_id = ts, 0
    out = []
    for i in range(n):
        out.append(mav.heartbeat_encode(2, 3, 0, 0, 4, 3).pack(mav))
        mav.seq = (mav.seq + i + 1) & 0xFF
    return out


class _Conn:
    """What Signing.apply needs of a pymavlink connection: setup_signing on a MAVLink."""

    def __init__(self) -> None:
        from pymavlink import mavutil

        self.mav = encoder(1, 191)
        self.setup_signing = lambda *a, **k: mavutil.mavfile.setup_signing(self, *a, **k)


def _accepts(mav, frames: list[bytes]) -> int:
    mav.robust_parsing = True
    got = [m for f in frames for m in (mav.parse_buffer(f) or [])]
    return sum(m.get_type() == "HEARTBEAT" for m in got)


def test_persisted_timestamp_closes_the_replay_window(tmp_path):
    """An autopilot whose signing clock is a day ahead of ours (GPS time vs. a companion
    without RTC). Frames recorded during one run are replayed after a restart: with the
    persisted timestamp they are refused; a restart that forgot it would accept them."""
    ts_file = tmp_path / "signing.timestamp"
    ahead = wall_timestamp() + 86_400 * 100_000
    recorded = _signed_frames(ahead)
    s1 = Signing(KEY, ts_file)
    c1 = _Conn()
    s1.apply(c1)
    assert _accepts(c1.mav, recorded) == len(recorded)  # live: fine
    assert _accepts(c1.mav, recorded) == 0  # replayed within the same run: refused
    s1.release()  # exit: saved
    assert read_timestamp(ts_file) >= ahead + len(recorded) - 1
    s2 = Signing(KEY, ts_file)  # restart
    assert s2.timestamp >= read_timestamp(ts_file) + RESTART_MARGIN
    c2 = _Conn()
    s2.apply(c2)
    assert _accepts(c2.mav, recorded) == 0
    forgetful = Signing(KEY, tmp_path / "elsewhere")
    c3 = _Conn()
    forgetful.apply(c3)
    assert _accepts(c3.mav, recorded) == len(recorded)  # the window the file closes
    # outgoing frames after the restart are stamped after everything seen before
    out = c2.mav.heartbeat_encode(18, 8, 0, 0, 4, 3).pack(c2.mav)
    assert int.from_bytes(out[-13:-7], "little") > ahead


def test_timestamp_file_written_atomically(tmp_path):
    ts_file = tmp_path / "state" / "signing.timestamp"
    s = Signing(KEY, ts_file)
    for _ in range(3):
        s.save()
    assert read_timestamp(ts_file) == s.timestamp
    assert sorted(p.name for p in ts_file.parent.iterdir()) == ["signing.timestamp"]


def _cfg(port: int, gcs_port: int, signing: dict):
    import dataclasses

    from windd.schema import load
    from windd.service.config import SigningConfig

    cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs_port}"])
    return dataclasses.replace(cfg, autopilot=dataclasses.replace(
        cfg.autopilot, signing=load(SigningConfig, signing)))


@pytest.mark.timeout(240)
def test_signed_link_live(tmp_path):
    """Both ends signed: the vehicle drops unsigned frames, so valid estimates (which need
    the daemon's SET_MESSAGE_INTERVAL requests) prove the daemon signs what it sends."""
    kf = _key_file(tmp_path)
    ts_file = tmp_path / "ts"
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", seed=8, start_s=START_S, duration_s=20.0,
                         signing_key=KEY) as (port, _):
            cfg = _cfg(port, gcs.port, {"key_file": str(kf), "timestamp_file": str(ts_file)})
            with DaemonThread(cfg) as d:
                assert wait_for(lambda: sum(w.valid for w in gcs.wind) > 5, 15)
                snap = d.daemon.snapshot()
    finally:
        gcs.close()
    sig = snap["links"]["autopilot"]["signing"]
    assert sig["good"] > 100 and sig["rejected"] == 0, sig
    assert snap["counters"]["interval_accepted"] == 4
    assert read_timestamp(ts_file) is not None  # saved at exit


@pytest.mark.timeout(240)
@pytest.mark.parametrize("allow", [False, True])
def test_unsigned_vehicle_rejected_unless_allowed(tmp_path, allow):
    kf = _key_file(tmp_path)
    gcs = GcsListener()
    try:
        # an unsigned vehicle (it ignores the daemon's signatures, as any MAVLink 2 parser
        # without the key does)
        with sim_vehicle(tmp_path / "sim", seed=9, start_s=START_S,
                         duration_s=12.0) as (port, _):
            cfg = _cfg(port, gcs.port, {"key_file": str(kf), "allow_unsigned": allow,
                                        "timestamp_file": str(tmp_path / "t")})
            with DaemonThread(cfg) as d:
                if allow:
                    assert wait_for(lambda: any(w.valid for w in gcs.wind), 15)
                else:
                    assert wait_for(lambda: d.daemon.snapshot()["links"]["autopilot"]
                                    ["signing"].get("rejected", 0) > 200, 10)
                snap = d.daemon.snapshot()
    finally:
        gcs.close()
    if not allow:
        assert snap["system_id"] is None  # not even the HEARTBEAT got in
        assert snap["decoder"]["accepted"] == {}
        assert not gcs.wind
