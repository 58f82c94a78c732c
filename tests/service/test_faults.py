"""Faults, live: a stopped ESC stream, an autopilot reboot, ground stations that go away."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest

from tests.service.harness import (
    DaemonThread,
    GcsListener,
    daemon_config,
    sim_vehicle,
    wait_for,
)
from windd.mavlink.dialect import dialect
from windd.sim.faults import FaultConfig

START_S = 225.0  # tunnel-validation, steady 8 m/s: estimates are valid


@pytest.mark.timeout(240)
def test_stopped_esc_stream_turns_output_nan_within_max_age(tmp_path):
    stop_at, resume_at, max_age_ms, out_hz = 5.0, 8.0, 250.0, 25.0
    faults = FaultConfig(stop_stream="ESC", stop_at_s=stop_at, resume_at_s=resume_at)
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", seed=4, start_s=START_S, faults=faults,
                         duration_s=14.0) as (port, box):
            cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": out_hz},
                                max_age={"thrust_ms": max_age_ms})
            with DaemonThread(cfg):
                wait_for(lambda: gcs.wind and gcs.wind[-1].time_usec
                         > box["boot_us"] + 13.0e6, 20)
    finally:
        gcs.close()
    stop_us = box["boot_us"] + stop_at * 1e6
    resume_us = box["boot_us"] + resume_at * 1e6
    w = [x for x in gcs.wind if x.time_usec > 0]
    before = [x for x in w if box["boot_us"] + 3.5e6 < x.time_usec <= stop_us]
    assert before and all(x.valid for x in before)
    first_nan = next(x for x in w if x.time_usec > stop_us and not x.valid)
    # NaN no later than the max age plus one output period (plus 20 ms of link slack)
    assert first_nan.time_usec - stop_us <= (max_age_ms + 1e3 / out_hz + 20) * 1e3
    during = [x for x in w if first_nan.time_usec <= x.time_usec <= resume_us]
    assert during and not any(x.valid for x in during)  # never an old number while stopped
    assert all(np.isnan(x.sigma_h) for x in during)
    # valid again after the stream resumes (reset after the gap, then warm-up of 2 s)
    back = next(x for x in w if x.time_usec > resume_us and x.valid)
    assert back.time_usec - resume_us < 3.0e6


@pytest.mark.timeout(240)
def test_reboot_resets_and_rerequests(tmp_path):
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", seed=5, start_s=START_S,
                         faults=FaultConfig(reboot_at_s=5.0), duration_s=16.0) as (port, _):
            cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"])
            with DaemonThread(cfg) as d:
                assert wait_for(lambda: d.daemon.counters["autopilot_reboots"] == 1, 15)
                # ArduPilot sends HIGHRES_IMU only when asked: valid output after the reboot
                # proves the requests were repeated.
                assert wait_for(lambda: any(x.valid and x.time_usec < 2_000_000_000
                                            and x.time_usec < 8e6 for x in gcs.wind), 10)
                snap = d.daemon.snapshot()
    finally:
        gcs.close()
    off = snap["offset"]       # the force offset in use is in every counters log line
    assert off["enabled"] is True and len(off["b_n"]) == 2 and off["updates"] == 0  # no turn yet
    c = snap["counters"]
    assert c["request_rounds"] == 2, c
    assert c["interval_accepted"] == 8, c
    assert c["estimator_resets"] >= 2, c
    t = [x.time_usec for x in gcs.wind if x.time_usec > 0]
    back = int(np.argmax(np.diff(t) < 0))
    assert t[back] > 200e6 and t[back + 1] < 5e6  # the new time base after the reboot
    after = gcs.wind[[x.time_usec for x in gcs.wind].index(t[back + 1]):]
    assert not after[0].valid  # no estimate carried across the reboot


@pytest.mark.timeout(240)
def test_gcs_that_goes_away_and_returns(tmp_path):
    udp = GcsListener()
    port_udp = udp.port
    tcp_port = _free_tcp_port()
    with sim_vehicle(tmp_path / "sim", seed=6, start_s=START_S, duration_s=30.0) as (port, _):
        cfg = daemon_config(f"tcp:127.0.0.1:{port}",
                            [f"udpout:127.0.0.1:{port_udp}", f"tcpin:127.0.0.1:{tcp_port}"])
        with DaemonThread(cfg) as d:
            assert wait_for(lambda: len(udp.wind) > 5, 10)
            c1 = _tcp_client(tcp_port)
            assert _tcp_wind(c1, 5.0) > 0
            c1.close()                        # the TCP ground station goes away
            udp.close()                       # the UDP one too
            ticks = d.daemon.ticker.ticks
            time.sleep(2.0)
            assert d.daemon.ticker.ticks > ticks + 80  # still ticking at 50 Hz
            udp2 = GcsListener(port=port_udp)  # both return on the same ports
            try:
                c2 = _tcp_client(tcp_port)
                assert _tcp_wind(c2, 5.0) > 0
                c2.close()
                assert wait_for(lambda: len(udp2.wind) > 5, 5)
                assert {(w.sysid, w.compid) for w in udp2.wind} == {(1, 191)}
            finally:
                udp2.close()
            snap = d.daemon.snapshot()
    assert snap["links"]["gcs1"]["clients_connected"] == 2


def _free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _tcp_client(port: int) -> socket.socket:
    end = time.monotonic() + 5
    while True:
        try:
            return socket.create_connection(("127.0.0.1", port), timeout=1)
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.1)


def _tcp_wind(sock: socket.socket, seconds: float) -> int:
    mav = dialect().MAVLink(None)
    mav.robust_parsing = True
    n = 0
    end = time.monotonic() + seconds
    sock.settimeout(0.2)
    while time.monotonic() < end and n < 5:
        try:
            data = sock.recv(4096)
        except TimeoutError:
            continue
        if not data:
            break
        for m in mav.parse_buffer(data) or []:
            if m.get_type() == "WIND_COV" and m.get_srcComponent() == 191:
                n += 1
    return n
