"""Diagnostics under floods: unknown message ids share one counter (bounded memory, short
log lines); a kind of rejection that spikes is warned about at once, rate-limited; signing
rejections say which system and why."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tests.hardening.fuzzing import Hover, Pipeline, _mav, heartbeat
from tests.service.harness import (
    DaemonThread,
    GcsListener,
    daemon_config,
    log_events,
    sim_vehicle,
    wait_for,
)
from windd.mavlink.decode import UNKNOWN_IDS_KEPT
from windd.mavlink.dialect import dialect
from windd.schema import load
from windd.service.config import SigningConfig

START_S = 225.0
KEY = bytes(range(32))




def _unknown_id_frames(n: int, seed: int = 0) -> list[bytes]:
    """``n`` MAVLink 2 frames whose message ids no dialect defines (random 24-bit ids)."""
    rng = np.random.default_rng(seed)
    known = set(dialect().mavlink_map)
    base = bytearray(dialect().MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3).pack(_mav()))
    out = []
    while len(out) < n:
        mid = int(rng.integers(20_000, 1 << 24))
        if mid in known:
            continue
        b = bytearray(base)
        b[7], b[8], b[9] = mid & 0xFF, (mid >> 8) & 0xFF, mid >> 16
        out.append(bytes(b))
    return out


def test_unknown_message_ids_share_one_bounded_counter():
    pl = Pipeline()
    hover = Hover(2)
    pl.feed([heartbeat()])
    frames = _unknown_id_frames(50_000)
    hot = _unknown_id_frames(1, seed=99)[0]
    for k in range(0, len(frames), 500):
        pl.feed(frames[k:k + 500] + [hot] * 20, dt_us=0)
        pl.feed(hover.frames(2))
    st = pl.d.decoder.stats
    assert st.rejected["ignored"] >= 50_000
    keys = {t for t, _ in st.rejected_by_type}
    assert "UNKNOWN" in keys and len(keys) < 20, sorted(keys)[:30]
    assert len(st.unknown_ids) <= UNKNOWN_IDS_KEPT
    hot_id = hot[7] | hot[8] << 8 | hot[9] << 16
    assert st.unknown_ids.most_common(1)[0][0] == hot_id  # the frequent one is named
    line = json.dumps(pl.d.snapshot())
    assert len(line) < 20_000, len(line)  # the counters log line


def _spike(pl: Pipeline, hover: Hover, n: int) -> None:
    m, mav = dialect(), _mav()
    bad = [m.MAVLink_local_position_ned_message(hover.t_us // 1000, 0, 0, -10, 80.0, 0, 0)
           .pack(mav) for _ in range(n)]
    pl.feed(bad, dt_us=0)
    pl.feed(hover.frames(5))


def _check(pl: Pipeline, now: float) -> None:
    d = pl.d
    st = d.decoder.stats
    d.rejections.check(now, st.rejected, st.rejected_by_type, d.autopilot.counters,
                       d.signing_rejected)


def test_a_spike_of_rejections_is_warned_about_rate_limited(_fresh_log_stream):
    pl = Pipeline()
    hover = Hover(3)
    pl.feed([heartbeat()])
    pl.feed(hover.frames(50))
    _check(pl, 100.0)
    _spike(pl, hover, 200)
    _check(pl, 101.0)  # 200 out_of_range in a second: warned
    _spike(pl, hover, 200)
    _check(pl, 102.0)  # again, within the interval: quiet
    pl.feed(hover.frames(50))
    _check(pl, 103.0)
    _check(pl, 130.0)
    _spike(pl, hover, 50)
    _check(pl, 131.0)  # after the 30 s interval: warned, with what came in between
    warned = log_events(_fresh_log_stream.getvalue(), "frames_rejected")
    assert [w["kind"] for w in warned] == ["out_of_range", "out_of_range"], warned
    assert warned[0]["frames"] == 200 and "LOCAL_POSITION_NED 200" in warned[0]["types"]
    assert warned[1]["frames"] == 50 and warned[1]["since_last_warning"] == 250
    assert not [w for w in warned if w["kind"] == "ignored"]


def _key_file(tmp: Path) -> Path:
    p = tmp / "signing.key"
    p.write_bytes(KEY)
    os.chmod(p, 0o600)
    return p


@pytest.mark.timeout(480)
@pytest.mark.parametrize("vehicle_key, why", [(bytes(range(1, 33)), "bad signature"),
                                              (None, "unsigned")])
def test_signing_rejections_say_which_system_and_why(tmp_path, vehicle_key, why):
    import dataclasses

    gcs = GcsListener()
    log = tmp_path / "daemon.log"
    try:
        with sim_vehicle(tmp_path / "sim", seed=52, start_s=START_S, duration_s=30.0,
                         signing_key=vehicle_key) as (port, _):
            cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"])
            cfg = dataclasses.replace(cfg, autopilot=dataclasses.replace(
                cfg.autopilot, signing=load(SigningConfig, {
                    "key_file": str(_key_file(tmp_path)),
                    "timestamp_file": str(tmp_path / "ts")})))
            with DaemonThread(cfg, log_path=log):
                assert wait_for(lambda: bool(log_events(log.read_text(), "signing_rejected")),
                                60)
    finally:
        gcs.close()
    ev = log_events(log.read_text(), "signing_rejected")[0]
    assert ev["system_id"] == 1 and ev["reason"] == why
    assert ev["text"] == f"{ev['frames']} frames from system 1 rejected: {why}"
