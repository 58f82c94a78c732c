"""A real ground-station program decodes the daemon's WIND_COV: MAVProxy on a GCS output."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from tests.service.harness import DaemonThread, daemon_config, sim_vehicle
from windd.sim.scenarios import ROTATION_END_S

MAVPROXY = Path(sys.executable).with_name("mavproxy.py")
ROW = re.compile(r"WIND_COV \{.*?wind_x : ([-\d.e]+), wind_y : ([-\d.e]+)")


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.timeout(240)
@pytest.mark.skipif(not MAVPROXY.exists(), reason="MAVProxy not installed in this venv")
def test_mavproxy_decodes_wind_cov(tmp_path):
    port = _free_udp_port()
    proc = subprocess.Popen(
        [sys.executable, str(MAVPROXY), "--master", f"udpin:127.0.0.1:{port}",
         "--daemon", "--non-interactive", "--state-basedir", str(tmp_path / "mp"),
         "--cmd", "watch WIND_COV"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        env=dict(os.environ, MAVLINK20="1"), cwd=tmp_path, start_new_session=True)
    lines: list[str] = []
    threading.Thread(target=lambda: lines.extend(iter(proc.stdout.readline, "")),
                     daemon=True).start()
    try:
        with sim_vehicle(tmp_path / "sim", seed=8, start_s=ROTATION_END_S + 225.0,
                         duration_s=40.0) as (ap, _):
            cfg = daemon_config(f"tcp:127.0.0.1:{ap}", [f"udpout:127.0.0.1:{port}"])
            with DaemonThread(cfg):
                end = time.monotonic() + 30
                while time.monotonic() < end:
                    if len(ROW.findall("".join(lines))) >= 3:
                        break
                    time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
    text = "".join(lines)
    rows = ROW.findall(text)
    assert len(rows) >= 3, text[-3000:]
    # tunnel flow ~8 m/s towards north: MAVProxy shows what the daemon estimated
    wx = [float(r[0]) for r in rows[-3:]]
    assert all(6.0 < x < 10.0 for x in wx), rows[-3:]
