"""Process faults: SIGKILL and an immediate restart; a stalled event loop stops the systemd
watchdog pings (a socket here plays systemd's notify socket)."""

from __future__ import annotations

import contextlib
import itertools
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.service.harness import MODEL, ROOT, VEHICLE, GcsListener, sim_vehicle, wait_for
from tests.timing import bound

RESTART_BOUND_S = bound(2.0)
"""From the new process being ready (config, vehicle and model loaded, links starting) to
the estimator stepping on fresh inputs. Python start-up, imports and the model load come
before that (≈ 0.5 s on a quiet machine: the model file carries the fitted TPS sums, so
neither scipy.interpolate nor a refit is needed; more on the busy shared test machine), bounded
by STARTUP_BOUND_S from exec."""
STARTUP_BOUND_S = bound(4.0)


class Proc:
    """``python -m windd run --config CFG`` with its JSON log lines time-stamped on arrival."""

    def __init__(self, cfg: Path, env: dict[str, str] | None = None) -> None:
        self.t0 = time.monotonic()
        self.p = subprocess.Popen([sys.executable, "-m", "windd", "run", "--config", str(cfg)],
                                  stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                                  env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
                                  cwd=ROOT)
        self.events: list[tuple[float, dict]] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.p.stderr is not None
        for line in self.p.stderr:
            with contextlib.suppress(ValueError):
                self.events.append((time.monotonic(), json.loads(line)))

    def first(self, event: str, **match) -> float | None:
        for t, e in list(self.events):
            if e.get("event") == event and all(e.get(k) == v for k, v in match.items()):
                return t - self.t0
        return None

    def end(self) -> None:
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGTERM)
            try:
                self.p.wait(5)
            except subprocess.TimeoutExpired:
                self.p.kill()
                self.p.wait(5)


def _config(tmp: Path, port: int, gcs_port: int, extra: str = "") -> Path:
    cfg = tmp / "windd.yaml"
    cfg.write_text(f"vehicle: {VEHICLE}\nmodel: {MODEL}\n"
                   f"autopilot: {{url: 'tcp:127.0.0.1:{port}', reconnect_min_s: 0.1}}\n"
                   f"gcs: ['udpout:127.0.0.1:{gcs_port}']\n"
                   "output: {wind_cov_hz: 25}\n"
                   "logging: {format: json, counters_interval_s: 60}\n" + extra)
    return cfg


@pytest.mark.timeout(240)
def test_restart_after_sigkill_estimates_within_2s(tmp_path):
    gcs = GcsListener()
    procs: list[Proc] = []
    try:
        with sim_vehicle(tmp_path / "sim", seed=31, start_s=225.0, duration_s=30.0) as (
                port, _):
            cfg = _config(tmp_path, port, gcs.port)
            first = Proc(cfg)
            procs.append(first)
            assert wait_for(lambda: first.first("estimate_state", state="valid"), 15), \
                first.events[-5:]
            first.p.send_signal(signal.SIGKILL)
            first.p.wait(5)
            assert first.p.returncode == -signal.SIGKILL
            n_wind = len(gcs.wind)
            second = Proc(cfg)  # what systemd's Restart=on-failure does (after RestartSec)
            procs.append(second)
            assert wait_for(lambda: second.first("estimate_state", state="valid"), 15)
            assert wait_for(lambda: any(w.valid for w in gcs.wind[n_wind:]), 5)
            est = second.first("estimate_state", state="warming_up")
            ready = second.first("ready")
            valid = second.first("estimate_state", state="valid")
    finally:
        for p in procs:
            p.end()
        gcs.close()
    print(f"\nFAULT sigkill_restart: ready_s={ready:.2f}, estimating_s={est:.2f}, "
          f"valid_s={valid:.2f}")
    # estimating = the estimator stepping on fresh inputs again (still warming up)
    assert est is not None and ready is not None
    assert est - ready < RESTART_BOUND_S and est < STARTUP_BOUND_S, (ready, est)
    # valid = estimating + the configured warm-up (filter.warmup_s = 2 s)
    assert valid - est < 2.0 + bound(0.5)
    after = [w for w in gcs.wind[n_wind:] if w.valid]
    assert after and {(w.sysid, w.compid) for w in after} == {(1, 191)}


@pytest.mark.timeout(240)
def test_stalled_loop_stops_watchdog_pings(tmp_path):
    sock_path = str(tmp_path / "notify.sock")
    nsock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    nsock.bind(sock_path)
    nsock.settimeout(0.05)
    pings: list[float] = []
    stall_s, watchdog_s = 3.0, 1.0
    gcs = GcsListener()
    proc = None
    try:
        with sim_vehicle(tmp_path / "sim", seed=32, start_s=225.0, duration_s=30.0) as (
                port, _):
            cfg = _config(tmp_path, port, gcs.port,
                          f"debug: {{stall_on_sigusr2_s: {stall_s}}}\n")
            proc = Proc(cfg, env={"NOTIFY_SOCKET": sock_path,
                                  "WATCHDOG_USEC": str(int(watchdog_s * 1e6))})

            def drain(until: float, enough: int | None = None) -> None:
                while time.monotonic() < until and (enough is None or len(pings) < enough):
                    with contextlib.suppress(TimeoutError):
                        if "WATCHDOG=1" in nsock.recv(4096).decode():
                            pings.append(time.monotonic())

            # a loaded machine starts the daemon late: wait for its pings, not a fixed time
            drain(time.monotonic() + 90.0, enough=4)
            assert len(pings) >= 4, "no watchdog pings before the stall"
            drain(time.monotonic() + 1.0)
            t_stall = time.monotonic()
            proc.p.send_signal(signal.SIGUSR2)
            drain(t_stall + stall_s + 2.0)
            assert proc.p.poll() is None  # stalled, not dead
    finally:
        if proc is not None:
            proc.end()
        gcs.close()
        nsock.close()
    gaps = [b - a for a, b in itertools.pairwise(pings)]
    before = [g for a, g in zip(pings, gaps, strict=False) if a < t_stall - 0.5]
    assert max(before) < bound(watchdog_s / 2)  # pinged every WatchdogSec/4 while healthy
    worst = max(gaps)
    print(f"\nFAULT loop_stall: stall_s={stall_s}, longest_ping_gap_s={worst:.2f}, "
          f"watchdog_s={watchdog_s}")
    # no ping for longer than WatchdogSec: systemd would have killed and restarted it
    assert worst > watchdog_s and worst > stall_s - 0.5
    assert pings[-1] > t_stall + stall_s  # and the pings resume once the loop runs again
    assert proc.first("debug_stall") is not None
