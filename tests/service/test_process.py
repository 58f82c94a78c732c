"""``windd run`` as a process: sd_notify, SIGTERM/SIGINT → exit 0 within 1 s, config errors."""

from __future__ import annotations

import contextlib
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

from tests.service.harness import ROOT, VEHICLE, GcsListener, sim_vehicle, wait_for
from tests.timing import bound
from windd.cli import main

EXAMPLE = ROOT / "configs" / "windd.example.yaml"


class Proc:
    """``python -m windd run ...`` with its stderr (JSON log lines) collected."""

    def __init__(self, args: list[str], env: dict[str, str] | None = None) -> None:
        self.p = subprocess.Popen([sys.executable, "-m", "windd", "run", *args],
                                  stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                                  env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
                                  cwd=ROOT)
        self.lines: list[str] = []
        self._th = threading.Thread(target=self._read, daemon=True)
        self._th.start()

    def _read(self) -> None:
        assert self.p.stderr is not None
        for line in self.p.stderr:
            self.lines.append(line)

    def events(self) -> list[dict]:
        out = []
        for ln in list(self.lines):
            with contextlib.suppress(ValueError):
                out.append(json.loads(ln))
        return out

    def has(self, event: str) -> bool:
        return any(e.get("event") == event for e in self.events())

    def stop(self, sig: int) -> tuple[int, float]:
        t0 = time.monotonic()
        self.p.send_signal(sig)
        rc = self.p.wait(5)
        return rc, time.monotonic() - t0

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.wait(5)


@pytest.mark.timeout(240)
def test_sd_notify_and_sigterm_exit_within_1s(tmp_path):
    sock_path = str(tmp_path / "notify.sock")
    nsock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    nsock.bind(sock_path)
    nsock.settimeout(0.2)
    got: list[str] = []
    gcs = GcsListener()
    try:
        with sim_vehicle(tmp_path / "sim", start_s=225.0, duration_s=30.0) as (port, _):
            proc = Proc(["--config", str(EXAMPLE), "--autopilot", f"tcp:127.0.0.1:{port}",
                         "--gcs", f"udpout:127.0.0.1:{gcs.port}"],
                        env={"NOTIFY_SOCKET": sock_path, "WATCHDOG_USEC": "1000000"})
            try:
                end = time.monotonic() + 20
                while time.monotonic() < end and not (
                        any("READY=1" in g for g in got)
                        and sum("WATCHDOG=1" in g for g in got) >= 3
                        and any(w.valid for w in gcs.wind)):
                    with contextlib.suppress(TimeoutError):
                        got.append(nsock.recv(4096).decode())
                assert any(w.valid for w in gcs.wind), proc.lines[-5:]
                rc, dt = proc.stop(signal.SIGTERM)
            finally:
                proc.kill()
            while True:
                try:
                    got.append(nsock.recv(4096).decode())
                except (TimeoutError, OSError):
                    break
    finally:
        gcs.close()
        nsock.close()
    assert rc == 0 and dt < bound(1.0), (rc, dt)  # exits within 1 s (scaled: slow machines)
    assert any(g.startswith("READY=1") and "STATUS=" in g for g in got), got
    assert sum("WATCHDOG=1" in g for g in got) >= 3
    assert "STOPPING=1" in got
    assert proc.has("stopped")


@pytest.mark.timeout(120)
def test_autopilot_absent_is_no_failed_start_and_sigint_exits_0(tmp_path):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        dead = s.getsockname()[1]
    proc = Proc(["--autopilot", f"tcp:127.0.0.1:{dead}", "--vehicle", str(VEHICLE),
                 "--log-format", "json"])
    try:
        assert wait_for(lambda: proc.has("ready"), 15), proc.lines
        time.sleep(2.5)  # retries at 0.5, 1, 2 s ...
        assert proc.p.poll() is None
        rc, dt = proc.stop(signal.SIGINT)
    finally:
        proc.kill()
    assert rc == 0 and dt < bound(1.0)
    downs = [e for e in proc.events() if e.get("event") == "link_down"]
    # logged once per interval (reconnect_max_s = 10 s), not once per attempt
    assert len(downs) == 1, downs
    stopped = next(e for e in proc.events() if e.get("event") == "stopped")
    assert stopped["links"]["autopilot"]["open_failures"] >= 3


def _write(p: Path, text: str) -> Path:
    p.write_text(text)
    return p


@pytest.mark.parametrize("body, key", [
    ("vehicle: v.yaml\nautopilot: {url: tcp:127.0.0.1:5760}\nbogus: 1\n", "bogus"),
    ("vehicle: v.yaml\n", "autopilot"),
    ("vehicle: v.yaml\nautopilot: {url: 'carrier-pigeon:1'}\n", "autopilot.url"),
    ("vehicle: v.yaml\nautopilot: {url: tcp:127.0.0.1:5760}\ngcs: [tcp:1.2.3.4:5]\n", "gcs[0]"),
    ("vehicle: v.yaml\nautopilot: {url: tcp:127.0.0.1:5760}\nmax_age: {imu_ms: -1}\n",
     "max_age.imu_ms"),
    ("vehicle: v.yaml\nautopilot: {url: tcp:127.0.0.1:5760, system_id: 300}\n",
     "autopilot.system_id"),
    ("vehicle: v.yaml\nautopilot: [\n", "syntax error"),
])
def test_config_errors_exit_78_naming_the_key(tmp_path, capsys, body, key):
    cfg = _write(tmp_path / "windd.yaml", body)
    assert main(["run", "--config", str(cfg)]) == 78
    err = capsys.readouterr().err
    assert key in err and str(cfg) in err, err


def test_model_for_another_vehicle_exit_78(tmp_path, capsys):
    other = _write(tmp_path / "other.yaml", VEHICLE.read_text().replace("name: sim-m300",
                                                                         "name: other"))
    cfg = _write(tmp_path / "windd.yaml",
                 f"vehicle: {other}\nmodel: {ROOT / 'windd/data/sim-m300.npz'}\n"
                 "autopilot: {url: tcp:127.0.0.1:5760}\n")
    assert main(["run", "--config", str(cfg)]) == 78
    assert "other" in capsys.readouterr().err


def test_example_config_loads():
    from windd.service.config import load_daemon_config

    cfg = load_daemon_config(EXAMPLE)
    assert cfg.resolve(cfg.vehicle).exists() and cfg.resolve(cfg.model).exists()
