"""Ground-station endpoints are output-only: whatever a GCS sends (commands, stream
requests, spoofed telemetry and heartbeats, WIND_COV, garbage) — over UDP or TCP, with its
own ids or the autopilot's — never reaches the autopilot and never changes the daemon."""

from __future__ import annotations

import os
import socket
import time

import numpy as np
import pytest

from tests.service.harness import DaemonThread, GcsListener, daemon_config, sim_vehicle, wait_for
from windd.mavlink.dialect import connect, encoder

START_S = 225.0  # tunnel-validation, steady 8 m/s
MARK_WIND = 77.0
MARK_INTERVAL_US = 1_234_567.0


def _hostile_frames(sysid: int, compid: int) -> list[bytes]:
    mav = encoder(sysid, compid)
    m = mav
    msgs = [
        m.command_long_encode(1, 1, 511, 0, 105, MARK_INTERVAL_US, 0, 0, 0, 0, 0),  # IMU slow
        m.command_long_encode(0, 0, 511, 0, 30, -1, 0, 0, 0, 0, 0),  # ATTITUDE off
        m.command_long_encode(1, 1, 246, 0, 1, 0, 0, 0, 0, 0, 0),  # reboot autopilot
        m.command_ack_encode(511, 4, 0, 0, 1, 191),  # a fake "denied"
        m.wind_cov_encode(1, MARK_WIND, MARK_WIND, 0, 0.1, 0.1, 10, 0.1, 0.1),
        m.heartbeat_encode(2, 3, 0, 0, 4, 3),  # "I am the vehicle"
        m.attitude_encode(10**6, 1.2, -1.2, 2.0, 0, 0, 0),  # spoofed telemetry
        m.local_position_ned_encode(10**6, 0, 0, 0, 40.0, 40.0, 0),
        m.highres_imu_encode(10**9, 30, 30, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0x1A3F, 0),
    ]
    out = [x.pack(mav) for x in msgs]
    out.append(os.urandom(200))
    out.append(b"\xfd" + os.urandom(40))
    return out


@pytest.mark.timeout(240)
def test_nothing_from_a_ground_station_gets_in(tmp_path):
    gcs = GcsListener()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        tcp_port = s.getsockname()[1]
    out = tmp_path / "sim"
    with sim_vehicle(out, seed=12, start_s=START_S, duration_s=25.0) as (port, _):
        cfg = daemon_config(f"tcp:127.0.0.1:{port}",
                            [f"udpout:127.0.0.1:{gcs.port}", f"tcpin:127.0.0.1:{tcp_port}"],
                            output={"wind_cov_hz": 10})
        with DaemonThread(cfg) as d:
            dm = d.daemon
            assert wait_for(lambda: sum(w.valid for w in gcs.wind) >= 10, 15)
            assert wait_for(lambda: dm.request_results.get("ESC_TELEMETRY_1_TO_4"), 5)
            before = dict(dm.counters)
            imu0 = dm.decoder.stats.accepted["HIGHRES_IMU"]
            t_inject = time.monotonic()
            n_before = len(gcs.wind)
            tcp = socket.create_connection(("127.0.0.1", tcp_port), timeout=2)
            sent = 0
            for _ in range(20):
                for sysid, compid in ((255, 190), (1, 1), (1, 191)):  # own ids, spoofed ids
                    for fr in _hostile_frames(sysid, compid):
                        gcs.conn.write(fr)  # back to the daemon's udpout socket
                        tcp.sendall(fr)
                        sent += 2
                time.sleep(0.1)
            time.sleep(1.0)
            imu1 = dm.decoder.stats.accepted["HIGHRES_IMU"]
            dt = time.monotonic() - t_inject
            snap = dm.snapshot()
            tcp.close()
    gcs.close()
    links = snap["links"]
    assert links["gcs0"]["rx_msgs"] > 0  # the frames did arrive at the daemon ...
    assert links["gcs1"]["rx_bytes_discarded"] > 0
    # ... and changed nothing: identity, requests, estimator, rates
    assert snap["system_id"] == 1 and dm.target_component == 1
    for k in ("request_rounds", "interval_requests_sent", "autopilot_reboots",
              "estimator_resets"):
        assert snap["counters"].get(k, 0) == before.get(k, 0), k
    assert (imu1 - imu0) / dt > 80  # HIGHRES_IMU still ~100 Hz: no request got through
    after = [w for w in gcs.wind[n_before:] if w.valid]
    assert len(after) > 0.8 * 10 * dt
    w_before = np.array([w.wind for w in gcs.wind[:n_before] if w.valid])
    w_after = np.array([w.wind for w in after])
    assert np.abs(w_after.mean(0) - w_before[-10:].mean(0)).max() < 1.5
    assert np.abs(w_after).max() < MARK_WIND / 2
    # the autopilot's own log of everything it received: only the daemon's frames
    log = connect(str(out / "flight.tlog"))
    seen = []
    while (m := log.recv_match()) is not None:
        if m.get_type() == "BAD_DATA":
            continue
        if m.get_srcComponent() != 1:  # frames received from the companion side
            seen.append(m)
    assert seen and {(m.get_srcSystem(), m.get_srcComponent()) for m in seen} == {(1, 191)}
    types = {m.get_type() for m in seen}
    assert types <= {"HEARTBEAT", "COMMAND_LONG", "WIND_COV"}, types
    for m in seen:
        if m.get_type() == "COMMAND_LONG":
            if m.command == 512:  # the daemon's own HEARTBEAT request at link-up
                assert m.param1 == 0
                continue
            assert m.command == 511 and m.param2 != MARK_INTERVAL_US and m.param2 > 0
        if m.get_type() == "WIND_COV":
            assert not np.isclose(m.wind_x, MARK_WIND)
        if m.get_type() == "HEARTBEAT":
            assert m.type == 18  # the daemon's own onboard-controller heartbeat
