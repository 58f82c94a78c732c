"""Link and autopilot faults, live on loopback against the simulated vehicle.

For each fault: the daemon stays up; every WIND_COV a ground station receives is checked —
while the inputs are cut off (or late) no valid estimate is sent (time_usec compared with
the fault window, in the autopilot's time base), and a valid estimate returns within the
stated time after recovery. Lossy, duplicating and reordering links keep estimating, and
their valid estimates stay near the truth (no poisoned numbers).

Recovery bounds (s after the inputs are back): :data:`RECOVER_S` = the estimator's reset on
the gap + its 2 s warm-up + reconnect backoff (≤ 1 s in these configs) + slack.
Run with ``-s`` to see the measured times (docs/reliability.md).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import select
import socket
import threading
import tty
from pathlib import Path

import numpy as np
import pytest

from tests.service.harness import (
    DaemonThread,
    GcsListener,
    WindRx,
    daemon_config,
    sim_vehicle,
    truth_at,
    wait_for,
)
from tests.timing import bound
from windd.sim.faults import FaultConfig

START_S = 225.0  # tunnel-validation, steady 8 m/s: estimates valid and well inside range
MAX_AGE_MS = 100.0  # attitude and IMU (the tightest); velocity 200, thrust 250
SLACK_US = 60_000  # one output period + link and scheduling slack
RECOVER_S = 2.0 + bound(2.0)


def _report(name: str, **figures: float) -> None:
    print(f"\nFAULT {name}: " + ", ".join(f"{k}={v:.2f}" for k, v in figures.items()))


def check_outage(wind: list[WindRx], t0_us: float, t1_us: float, max_age_ms: float = 250.0
                 ) -> float:
    """Inputs cut off during [t0, t1) (autopilot µs): valid before, never valid from
    t0 + max age (+ slack) to t1, valid again after t1. Returns the recovery time (s)."""
    w = [x for x in wind if x.time_usec > 0]
    assert any(x.valid for x in w if x.time_usec < t0_us), "never valid before the fault"
    cut = t0_us + max_age_ms * 1e3 + SLACK_US
    stale = [x for x in w if cut < x.time_usec < t1_us and x.valid]
    assert not stale, f"{len(stale)} valid estimates inside the outage"
    assert any(not x.valid for x in w if cut < x.time_usec < t1_us), "outage not seen"
    back = next((x for x in w if x.time_usec >= t1_us and x.valid), None)
    assert back is not None, "never valid again"
    rec = (back.time_usec - t1_us) / 1e6
    assert rec < RECOVER_S, rec
    return rec


def _run(tmp_path: Path, faults: FaultConfig, until_s: float, seed: int,
         autopilot: dict | None = None, done=None):
    """Fly with ``faults`` until the GCS has WIND_COV stamped ``until_s`` after boot (or
    ``done(wind)``); returns (WIND_COV list, sim box, the daemon's final snapshot)."""
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", seed=seed, start_s=START_S, faults=faults,
                         duration_s=until_s + 3.0) as (port, box):
            cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 25})
            if autopilot:
                cfg = dataclasses.replace(cfg, autopilot=dataclasses.replace(
                    cfg.autopilot, **autopilot))
            with DaemonThread(cfg) as d:
                ok = wait_for(lambda: done(gcs.wind) if done else (
                    gcs.wind and gcs.wind[-1].time_usec > box["boot_us"] + until_s * 1e6),
                    until_s + 15)
                assert d.thread.is_alive()
                snap = d.daemon.snapshot()
            assert ok, "the run did not reach its end"
    finally:
        gcs.close()
    return gcs.wind, box, snap


def _accuracy(wind: list[WindRx], out: Path, t_from_us: float) -> tuple[float, float]:
    """(share of valid estimates from the first valid one after t_from, p99 horizontal
    error vs truth, m/s). Start-up (HEARTBEAT and stream requests over the faulty link) is
    not counted."""
    w = [x for x in wind if x.time_usec > t_from_us]
    w = w[next(i for i, x in enumerate(w) if x.valid):]
    valid = [x for x in w if x.valid]
    est = np.array([x.wind for x in valid])
    tru = truth_at(out, [x.time_usec for x in valid])
    err = np.hypot(*(est[:, :2] - tru[:, :2]).T)
    return len(valid) / max(1, len(w)), float(np.percentile(err, 99))


@pytest.mark.timeout(240)
def test_30pct_packet_loss_keeps_estimating(tmp_path):
    wind, box, snap = _run(tmp_path, FaultConfig(loss_pct=30.0), 9.0, seed=21)
    share, err99 = _accuracy(wind, tmp_path / "sim", box["boot_us"] + 4e6)
    _report("loss30", valid_share=share, err_p99_m_s=err99)
    assert share > 0.9
    assert err99 < 2.5  # the sim's σ at 8 m/s is ~0.5 m/s; a poisoned value would be far off
    assert snap["decoder"]["rejected"].get("nonfinite", 0) == 0


@pytest.mark.timeout(240)
def test_duplicated_and_reordered_packets(tmp_path):
    faults = FaultConfig(duplicate_pct=20.0, reorder_pct=20.0)
    wind, box, snap = _run(tmp_path, faults, 9.0, seed=22)
    share, err99 = _accuracy(wind, tmp_path / "sim", box["boot_us"] + 4e6)
    rej = snap["decoder"]["rejected"]
    _report("dup20_reorder20", valid_share=share, err_p99_m_s=err99,
            rejected_not_monotonic=rej.get("time_not_monotonic", 0))
    assert rej.get("time_not_monotonic", 0) > 100  # the duplicates and late ones, dropped
    assert share > 0.9 and err99 < 2.5
    assert snap["counters"].get("autopilot_reboots", 0) == 0


@pytest.mark.timeout(240)
def test_300ms_latency_spike(tmp_path):
    t0, n = 4.0, 2.0
    faults = FaultConfig(spike_at_s=t0, spike_for_s=n, spike_ms=300.0)
    wind, box, _ = _run(tmp_path, faults, t0 + n + 4.5, seed=23)
    b = box["boot_us"]
    # frames sent in the window arrive 300 ms late: stale (≥ 300 ms > max age 100 ms) from
    # t0 + 100 ms until the first prompt frame after the window, at t0 + n
    rec = check_outage(wind, b + t0 * 1e6, b + (t0 + n) * 1e6, MAX_AGE_MS)
    _report("latency_spike_300ms", recovery_s=rec)


@pytest.mark.timeout(240)
def test_10s_link_drop(tmp_path):
    t0, n = 5.0, 10.0
    wind, box, snap = _run(tmp_path, FaultConfig(drop_at_s=t0, drop_for_s=n), t0 + n + 4.5,
                           seed=24, autopilot={"silence_timeout_s": 2.0})
    b = box["boot_us"]
    rec = check_outage(wind, b + t0 * 1e6, b + (t0 + n) * 1e6, MAX_AGE_MS)
    _report("link_drop_10s", recovery_s=rec,
            reopened=snap["links"]["autopilot"].get("silence_reopen", 0))
    assert snap["links"]["autopilot"].get("silence_reopen", 0) >= 1  # silence ⇒ reconnect


@pytest.mark.timeout(240)
def test_esc_stream_stops_and_resumes(tmp_path):
    t0, t1 = 4.0, 7.0
    faults = FaultConfig(stop_stream="ESC", stop_at_s=t0, resume_at_s=t1)
    wind, box, _ = _run(tmp_path, faults, t1 + 4.5, seed=25)
    b = box["boot_us"]
    rec = check_outage(wind, b + t0 * 1e6, b + t1 * 1e6, 250.0)  # thrust max age
    _report("esc_stop_resume", recovery_s=rec)


@pytest.mark.timeout(240)
def test_autopilot_reboot_mid_flight(tmp_path):
    t_reboot = 4.0
    def done(wind: list[WindRx]) -> bool:
        t = [x.time_usec for x in wind if x.time_usec > 0]
        return len(t) > 2 and t[-1] < t[0] and t[-1] > 5e6  # new base, 5 s after boot

    wind, _, snap = _run(tmp_path, FaultConfig(reboot_at_s=t_reboot), 12.0, seed=26,
                           done=done)
    w = [x for x in wind if x.time_usec > 0]
    i = next(k for k in range(1, len(w)) if w[k].time_usec < w[k - 1].time_usec - 1e6)
    old, new = w[:i], w[i:]
    assert any(x.valid for x in old)
    assert not new[0].valid  # nothing carried across the reboot
    # the old time base never reappears as valid, and the new one is valid within the bound
    assert all(x.time_usec < old[-1].time_usec for x in new)
    back = next(x for x in new if x.valid)
    rec = (back.time_usec - new[0].time_usec) / 1e6
    _report("autopilot_reboot", recovery_s=rec)
    assert rec < RECOVER_S + 1.0  # + the stream requests repeated after the reboot
    assert snap["counters"]["autopilot_reboots"] == 1
    assert snap["counters"]["request_rounds"] == 2


# ------------------------------------------------------------------ serial device (pty)
class PtyRelay:
    """A serial device that can disappear: a pty whose master end relays to the simulated
    vehicle's TCP port. The daemon opens ``link`` (a stable symlink, as udev's
    /dev/serial/by-id names are); :meth:`unplug` closes the pty (the device node vanishes),
    :meth:`plug` makes a new one and points the symlink at it."""

    def __init__(self, sim_port: int, link: Path) -> None:
        self.link = link
        self.sock = socket.create_connection(("127.0.0.1", sim_port))
        self.sock.setblocking(False)
        self.master = -1
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.plug()
        self._th = threading.Thread(target=self._run, daemon=True, name="pty-relay")
        self._th.start()

    def plug(self) -> None:
        m, s = os.openpty()
        tty.setraw(s)
        os.set_blocking(m, False)
        name = os.ttyname(s)
        os.close(s)
        tmp = self.link.with_suffix(".new")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(name)
        os.replace(tmp, self.link)
        with self._lock:
            self.master = m

    def unplug(self) -> None:
        with self._lock:
            m, self.master = self.master, -1
        if m >= 0:
            os.close(m)
        self.link.unlink(missing_ok=True)

    def _run(self) -> None:
        while not self._stop.is_set():
            with self._lock:
                m = self.master
            fds = [self.sock] + ([m] if m >= 0 else [])
            try:
                r, _, _ = select.select(fds, [], [], 0.02)
            except (OSError, ValueError):
                continue
            for f in r:
                try:
                    if f is self.sock:
                        data = self.sock.recv(65536)
                        if not data:
                            return
                        with self._lock:
                            if self.master >= 0:
                                # nobody reading the line: the bytes are lost
                                with contextlib.suppress(OSError):
                                    os.write(self.master, data)
                    else:
                        data = os.read(f, 65536)
                        self.sock.sendall(data)
                except (BlockingIOError, InterruptedError):
                    pass
                except OSError:
                    pass  # the pty went away under us

    def close(self) -> None:
        self._stop.set()
        self._th.join(2)
        self.unplug()
        self.sock.close()


@pytest.mark.timeout(240)
def test_serial_device_disappears_and_returns(tmp_path):
    gcs = GcsListener()
    link = tmp_path / "ttyWINDD"
    try:
        with sim_vehicle(tmp_path / "sim", seed=27, start_s=START_S, duration_s=30.0) as (
                port, box):
            relay = PtyRelay(port, link)
            try:
                cfg = daemon_config(f"{link},921600", [f"udpout:127.0.0.1:{gcs.port}"],
                                    output={"wind_cov_hz": 25})
                with DaemonThread(cfg) as d:
                    assert wait_for(lambda: sum(w.valid for w in gcs.wind) > 10, 15)
                    veh = box["vehicle"]
                    t_gone = veh.time_us
                    relay.unplug()
                    assert wait_for(lambda: d.daemon.autopilot.counters["open_failures"]
                                    >= 2, 10)  # it keeps retrying the device
                    wait_for(lambda: veh.time_us > t_gone + 2.0e6, 5)  # gone for 2 s
                    t_back = veh.time_us
                    relay.plug()
                    assert wait_for(lambda: gcs.wind[-1].time_usec > t_back + 5e6, 15)
                    snap = d.daemon.snapshot()
                    assert d.thread.is_alive()
            finally:
                relay.close()
    finally:
        gcs.close()
    rec = check_outage(gcs.wind, t_gone, t_back, MAX_AGE_MS)
    ap = snap["links"]["autopilot"]
    _report("serial_unplugged", outage_s=(t_back - t_gone) / 1e6, recovery_s=rec,
            open_failures=ap["open_failures"])
    assert ap["opened"] == 2 and ap["closed_by_peer"] >= 1
