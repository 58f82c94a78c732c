"""A UDP autopilot link under injection: once the vehicle is known, what another address sends
(other than HEARTBEATs) never reaches the estimator and gets nothing back; junk datagrams
from the vehicle's own address cannot swallow the frames of the datagrams after them.

Live: the simulated vehicle → a relay → the daemon's ``udpin`` port; the attacker sends to
the same port."""

from __future__ import annotations

import numpy as np
import pytest
from udp_tools import Sender, UdpRelay

from tests.service.harness import (
    DaemonThread,
    GcsListener,
    daemon_config,
    free_udp_port,
    sim_vehicle,
    truth_at,
    wait_for,
)
from windd.mavlink.dialect import dialect, encoder

START_S = 225.0  # tunnel-validation, steady 8 m/s


def _run(tmp_path, source, seconds: float, from_vehicle: bool):
    port = free_udp_port()
    relay = UdpRelay(port)
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", seed=61, start_s=START_S, duration_s=60.0,
                         link=f"udpout:127.0.0.1:{relay.port}") as (_, box):
            cfg = daemon_config(f"udpin:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 25})
            with DaemonThread(cfg) as d:
                assert wait_for(lambda: sum(w.valid for w in gcs.wind) > 25, 60)
                n0 = len(gcs.wind)
                t0 = box["vehicle"].time_us
                s = Sender(("127.0.0.1", port), source(lambda: relay.vehicle_time_us),
                           duration_s=seconds,
                           sock=relay.daemon_side if from_vehicle else None).start()
                s.sock.setblocking(False)
                try:
                    assert wait_for(lambda: s.done, seconds + 30)
                    back = []
                    if not from_vehicle:
                        while True:
                            try:
                                back.append(s.sock.recv(65536))
                            except (BlockingIOError, OSError):
                                break
                finally:
                    s.close()
                snap = d.daemon.snapshot()
                during = [w for w in gcs.wind[n0:] if w.time_usec >= t0]
    finally:
        gcs.close()
        relay.close()
    return snap, during, s.sent, back, tmp_path / "sim"


def _velocity_spoof(now_us):
    """Plausible — inside every limit — but wrong: vx = 5 m/s, spoofing system 1."""
    m, mav = dialect(), encoder(1, 1)

    def frames(el: float) -> list[bytes]:
        t = now_us()
        if t is None:
            return []
        return [m.MAVLink_local_position_ned_message((t + 2_000) // 1000, 0, 0, -3, 5.0, 0.0,
                                                     0.0).pack(mav)]
    return frames


@pytest.mark.timeout(300)
def test_frames_from_another_address_never_reach_the_estimator(tmp_path):
    snap, during, sent, back, sim = _run(tmp_path, _velocity_spoof, 6.0, from_vehicle=False)
    assert sent > 200
    assert snap["links"]["autopilot"]["foreign_frames"] >= sent - 5
    valid = [w for w in during if w.valid]
    assert len(valid) > 0.95 * len(during)
    est = np.array([w.wind for w in valid])
    tru = truth_at(sim, [w.time_usec for w in valid])
    assert np.abs(est[:, :2] - tru[:, :2]).max() < 2.0  # a 5 m/s spoof would show as 5 m/s
    assert back == []  # the daemon answers only the vehicle's address


def _cutters(now_us):
    """Junk datagrams that end in a frame header promising 255 more bytes."""
    rng = np.random.default_rng(5)

    def frames(el: float) -> list[bytes]:
        junk = bytes(rng.integers(0, 256, 20, dtype=np.uint8))
        return [junk + bytes([0xFD, 0xFF, 0x00, 0x00])]
    return frames


@pytest.mark.timeout(300)
def test_junk_from_the_vehicles_address_swallows_no_frame(tmp_path):
    snap, during, sent, _, _ = _run(tmp_path, _cutters, 6.0, from_vehicle=True)
    assert sent > 200
    assert snap["links"]["autopilot"]["udp_partial_frames"] >= sent - 5
    assert sum(w.valid for w in during) > 0.95 * len(during)
