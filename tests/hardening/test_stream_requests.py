"""Stream requests that are lost, and streams that stop: the daemon asks again until the
stream flows. Live over real UDP through a relay that can drop the uplink (daemon →
vehicle), against the simulated ArduPilot, which sends HIGHRES_IMU only when asked."""

from __future__ import annotations

import pytest
from udp_tools import UdpRelay

from tests.service.harness import (
    DaemonThread,
    GcsListener,
    daemon_config,
    free_udp_port,
    sim_vehicle,
    wait_for,
)
from tests.timing import bound
from windd.mavlink.dialect import dialect, encoder

START_S = 225.0  # tunnel-validation, steady 8 m/s
RECOVER_S = 2.0 + bound(2.0)  # the 2 s warm-up, a request (≤ 0.5 s back-off), slack


@pytest.mark.timeout(600)
def test_an_uplink_outage_at_connect_is_recovered(tmp_path):
    """Every request of the first 8 s is lost: the daemon never gets an ACK, keeps asking,
    and estimates within the warm-up plus one back-off once the uplink is back."""
    port = free_udp_port()
    relay = UdpRelay(port)
    relay.uplink_down.set()
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", seed=43, start_s=START_S, duration_s=90.0,
                         link=f"udpout:127.0.0.1:{relay.port}") as (_, box):
            cfg = daemon_config(f"udpin:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 25})
            veh = box["vehicle"]
            with DaemonThread(cfg) as d:
                c = d.daemon.counters
                assert wait_for(lambda: veh.time_us > box["boot_us"] + 8e6, 60)
                assert c["interval_ack_timeouts"] >= 5, dict(c)
                assert not any(w.valid for w in gcs.wind)  # no IMU: nothing to estimate
                t_back = veh.time_us
                relay.uplink_down.clear()
                assert wait_for(lambda: any(w.valid and w.time_usec > t_back
                                            for w in gcs.wind), 60)
                snap = d.daemon.snapshot()
    finally:
        gcs.close()
        relay.close()
    first = next(w for w in gcs.wind if w.valid and w.time_usec > t_back)
    rec = (first.time_usec - t_back) / 1e6
    print(f"\nFAULT uplink_outage_at_connect: recovery_s={rec:.2f}, "
          f"lost_requests={relay.up_dropped}")
    assert rec < RECOVER_S, rec
    cnt = snap["counters"]
    assert cnt["interval_timeouts"] >= 1 and cnt.get("interval_refused", 0) == 0
    assert snap["requests"]["HIGHRES_IMU"] == "accepted"


@pytest.mark.timeout(600)
def test_a_stream_that_stops_is_asked_for_again(tmp_path):
    """A ground station on the link turns HIGHRES_IMU off (SET_MESSAGE_INTERVAL −1): the
    daemon sees it missing, asks again, and estimates again."""
    port = free_udp_port()
    relay = UdpRelay(port)
    gcs = GcsListener()
    m = dialect()
    off = m.MAVLink_command_long_message(1, 1, 511, 0, 105.0, -1.0, 0, 0, 0, 0, 0).pack(
        encoder(255, 190))
    try:
        with sim_vehicle(tmp_path / "sim", seed=44, start_s=START_S, duration_s=90.0,
                         link=f"udpout:127.0.0.1:{relay.port}") as (_, box):
            cfg = daemon_config(f"udpin:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 25})
            veh = box["vehicle"]
            with DaemonThread(cfg) as d:
                assert wait_for(lambda: sum(w.valid for w in gcs.wind) > 25, 60)
                t_off = veh.time_us
                relay.to_vehicle(off)
                assert wait_for(lambda: d.daemon.counters["streams_recovered"] >= 1, 60)
                assert wait_for(lambda: any(w.valid and w.time_usec > t_off + 1.5e6
                                            for w in gcs.wind), 60)
                snap = d.daemon.snapshot()
    finally:
        gcs.close()
        relay.close()
    cnt = snap["counters"]
    assert cnt["streams_missing"] >= 1 and cnt["request_rounds"] == 1
    gap = [w for w in gcs.wind if t_off < w.time_usec < t_off + 1.5e6]
    assert gap and not all(w.valid for w in gap)  # the IMU really stopped
    back = next(w for w in gcs.wind if w.valid and w.time_usec > t_off + 1.5e6)
    print(f"\nFAULT imu_stream_turned_off: valid_again_s={(back.time_usec - t_off) / 1e6:.2f}")
    assert (back.time_usec - t_off) / 1e6 < 1.0 + 0.5 + RECOVER_S
