"""Another system on the autopilot link: the daemon locks onto the first flight controller,
ignores (and counts) every other one — no identity switch, no false reboot, WIND_COV only
under the locked system id and in its time base.

Live over real UDP: the simulated vehicle sends to the daemon's ``udpin`` port through a
relay; a second vehicle (its own system id, clock and telemetry) sends to the same port from
another address, or — as a router merging two vehicles would — from the vehicle's address."""

from __future__ import annotations

import itertools

import pytest
from udp_tools import Sender, UdpRelay, second_vehicle

from tests.service.harness import (
    DaemonThread,
    GcsListener,
    daemon_config,
    free_udp_port,
    log_events,
    sim_vehicle,
    wait_for,
)
from windd.service.vehicle_lock import VehicleLock

START_S = 225.0  # tunnel-validation, steady 8 m/s




@pytest.mark.timeout(480)
@pytest.mark.parametrize("via", ["another address", "the vehicle's address"])
def test_a_second_vehicle_on_the_link_is_ignored(tmp_path, via):
    port = free_udp_port()
    relay = UdpRelay(port)
    gcs = GcsListener()
    log = tmp_path / "daemon.log"
    try:
        with sim_vehicle(tmp_path / "sim", seed=41, start_s=START_S, duration_s=60.0,
                         link=f"udpout:127.0.0.1:{relay.port}") as (_, box):
            cfg = daemon_config(f"udpin:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 25})
            with DaemonThread(cfg, log_path=log) as d:
                assert wait_for(lambda: sum(w.valid for w in gcs.wind) > 25, 60)
                n_before = len(gcs.wind)
                sock = relay.daemon_side if via == "the vehicle's address" else None
                other = Sender(("127.0.0.1", port), second_vehicle(9, boot_s=3.0),
                               duration_s=6.0, sock=sock).start()
                try:
                    assert wait_for(lambda: other.done, 60)
                    wait_for(lambda: len(gcs.wind) > n_before + 25 * 7, 30)
                finally:
                    other.close()
                snap = d.daemon.snapshot()
                assert d.thread.is_alive()
    finally:
        gcs.close()
        relay.close()
    assert other.sent > 1000
    assert snap["system_id"] == 1
    c = snap["counters"]
    assert c.get("autopilot_reboots", 0) == 0
    assert c.get("estimator_resets", 0) == 1  # the start, nothing since
    assert c["other_vehicle_heartbeats"] >= 5
    if via == "another address":  # dropped by the link: only its HEARTBEATs get through
        assert snap["links"]["autopilot"]["foreign_frames"] > 1000
    else:  # the same address: the decoder refuses the other system's telemetry
        assert snap["decoder"]["rejected"]["other_system"] > 1000
    assert {(w.sysid, w.compid) for w in gcs.wind} == {(1, 191)}
    stamps = [w.time_usec for w in gcs.wind if w.time_usec]
    assert all(b >= a for a, b in itertools.pairwise(stamps)), "time stepped back"
    assert stamps[-1] > box["boot_us"]  # the vehicle's clock (225 s in), not the intruder's 3 s
    during = gcs.wind[n_before:]
    assert sum(w.valid for w in during) > 0.95 * len(during)
    locked = log_events(log.read_text(), "vehicle_locked")
    assert len(locked) == 1 and locked[0]["system_id"] == 1 and "first" in locked[0]["why"]
    ignored = log_events(log.read_text(), "other_vehicle_ignored")
    assert len(ignored) == 1 and ignored[0]["system_id"] == 9


@pytest.mark.parametrize("hb, verdict", [
    ((6, 8), "not_vehicle"),    # a ground station (MAV_TYPE_GCS, autopilot invalid)
    ((18, 8), "not_vehicle"),   # another companion computer
    ((26, 3), "not_vehicle"),   # a gimbal
    ((2, 8), "not_vehicle"),    # a quadrotor type but MAV_AUTOPILOT_INVALID
    ((2, 3), "locked"),         # ArduCopter
])
def test_only_a_flight_controller_is_locked(hb, verdict):
    lock = VehicleLock()
    assert lock.offer(1, 1, *hb) == verdict


def test_the_lock_never_moves_and_honours_the_configured_ids():
    lock = VehicleLock()
    assert lock.offer(7, 1, 2, 12) == "locked"
    assert lock.offer(9, 1, 2, 3) == "other"
    assert lock.offer(7, 2, 2, 12) == "other"  # same system, another component
    assert lock.offer(7, 1, 2, 12) == "same"
    assert lock.locked.system_id == 7 and lock.ignored["9"] == 1
    conf = VehicleLock(system_id=5)
    assert conf.offer(1, 1, 2, 3) == "other"
    assert conf.offer(5, 1, 13, 3) == "locked" and "configured system_id 5" in conf.why()
    many = VehicleLock()
    many.offer(1, 1, 2, 3)
    for sysid in range(2, 200):
        many.offer(sysid, 1, 2, 3)
    assert len(many.ignored) <= 33 and sum(many.ignored.values()) == 198
