"""The MAVLink dialect is never generated on the daemon's running event loop: a real
``pip install`` ships it (generated at build time), and without it (a source checkout) it is
generated before READY, not after."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests import subproc
from tests.service.harness import ROOT, VEHICLE, sim_vehicle


def _run_daemon(tmp: Path, env: dict[str, str], port: int, seconds: float
                ) -> tuple[list[dict], list[str]]:
    """``python -m windd run`` for ``seconds`` after READY=1 (a socket plays systemd's
    notify socket); returns its JSON log events and the notify messages."""
    sock_path = str(tmp / "notify.sock")
    nsock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    nsock.bind(sock_path)
    nsock.settimeout(0.1)
    cfg = tmp / "windd.yaml"
    cfg.write_text(f"vehicle: {VEHICLE}\nautopilot: {{url: 'tcp:127.0.0.1:{port}'}}\n"
                   "logging: {format: json, counters_interval_s: 60}\n")
    p = subprocess.Popen([sys.executable, "-m", "windd", "run", "--config", str(cfg)],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, **env, "NOTIFY_SOCKET": sock_path},
                         cwd=tmp, start_new_session=True)
    notes: list[str] = []
    try:
        ready_at = None
        end = time.monotonic() + 240
        while time.monotonic() < end and p.poll() is None:
            with contextlib.suppress(TimeoutError):
                notes.append(nsock.recv(4096).decode())
            if ready_at is None and any("READY=1" in n for n in notes):
                ready_at = time.monotonic()
            if ready_at is not None and time.monotonic() - ready_at > seconds:
                break
        assert ready_at is not None, "never ready"
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)
        nsock.close()
    events = []
    for line in err.splitlines():
        with contextlib.suppress(ValueError):
            events.append(json.loads(line))
    return events, notes


def _first(events: list[dict], name: str) -> dict:
    return next(e for e in events if e.get("event") == name)


@pytest.mark.timeout(900)
def test_pip_install_ships_the_dialect(tmp_path):
    """``pip install --target`` (the package built as a wheel, not editable): the daemon
    loads the shipped dialect and writes nothing to its cache."""
    site = tmp_path / "site"
    r = subproc.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target",
                     str(site), str(ROOT)], timeout=780)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (site / "windd" / "mavlink" / "generated" / "windd.py").exists()
    cache = tmp_path / "cache"
    cache.mkdir()
    with sim_vehicle(tmp_path / "sim", duration_s=60.0) as (port, _):
        events, _ = _run_daemon(tmp_path, {"PYTHONPATH": str(site),
                                           "WINDD_CACHE_DIR": str(cache)}, port, 2.0)
    start = _first(events, "starting")
    assert start["dialect"] == "shipped" and start["dialect_path"].startswith(str(site))
    assert list(cache.iterdir()) == []


@pytest.mark.timeout(900)
def test_without_a_shipped_dialect_it_is_generated_before_ready(tmp_path):
    cache = tmp_path / "cache"
    cache.mkdir()
    with sim_vehicle(tmp_path / "sim", duration_s=60.0) as (port, _):
        events, _ = _run_daemon(tmp_path, {"PYTHONPATH": str(ROOT),
                                           "WINDD_CACHE_DIR": str(cache)}, port, 3.0)
    start = _first(events, "starting")
    assert start["dialect"] == "generated" and start["dialect_s"] > 0
    names = [e.get("event") for e in events]
    assert names.index("starting") < names.index("ready")
    # nothing blocks the running loop: no late wake-up of its own or blocked (a CPU-busy
    # machine may delay a tick — cause "host" — which is not the daemon's doing)
    own = [e for e in events if e.get("event") == "late_tick" and e["cause"] != "host"
           and e["skipped"] >= 10]
    assert not own, own
