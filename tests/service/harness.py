"""Test harness: the simulated vehicle served on loopback, the daemon in a thread, a GCS.

Everything runs over real loopback sockets with free ports; nothing is mocked.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
import time
from pathlib import Path
from typing import Any

from udp_tools import GcsListener, WindRx, free_udp_port  # noqa: F401  (the tests' names)

from windd.schema import load
from windd.service.config import DaemonConfig
from windd.service.daemon import Daemon
from windd.service.logsetup import setup_logging
from windd.sim.faults import FaultConfig
from windd.sim.live import run_live

ROOT = Path(__file__).resolve().parents[2]
VEHICLE = ROOT / "configs" / "vehicles" / "sim-m300.yaml"
MODEL = ROOT / "windd" / "data" / "sim-m300.npz"


@contextlib.contextmanager
def sim_vehicle(out: Path, scenario: str = "tunnel-validation", *, seed: int = 3,
                flavour: str = "ardupilot", start_s: float = 0.0,
                faults: FaultConfig | None = None, duration_s: float = 120.0,
                link: str = "tcpin:127.0.0.1:0", **live: Any):
    """Serve a SimVehicle (pre-flown to scenario time ``start_s``) on ``link`` (default
    tcpin:127.0.0.1:<free>; ``udpout:HOST:PORT`` sends to a daemon's udpin port).

    Yields ``(port, box)``; ``box["vehicle"]`` is the SimVehicle, ``box["summary"]`` the
    FlightSummary after the context ends. ``live``: more keywords for ``run_live``
    (``time_scale``, ``signing_key``, ...).
    """
    from windd.sim.vehicle import SimVehicle

    vehicle = SimVehicle(scenario=scenario, airframe="m300", seed=seed)
    if start_s:
        vehicle.advance_to(vehicle.time_us + round(start_s * 1e6))
    ready, stop = threading.Event(), threading.Event()
    box: dict[str, Any] = {"vehicle": vehicle, "boot_us": vehicle.time_us}

    def on_ready(addr):
        box["addr"] = addr
        ready.set()

    def target():
        try:
            box["summary"] = run_live(scenario, link, out, seed=seed,
                                      flavour=flavour, faults=faults, vehicle=vehicle,
                                      duration_s=duration_s, stop=stop, on_ready=on_ready,
                                      **live)
        except BaseException as exc:
            box["error"] = exc
            ready.set()

    th = threading.Thread(target=target, daemon=True, name="sim")
    th.start()
    assert ready.wait(20)
    if "error" in box:
        raise box["error"]
    try:
        yield (box["addr"][1] if box.get("addr") else None), box
    finally:
        stop.set()
        th.join(10)
        if "error" in box:
            raise box["error"]


def daemon_config(autopilot: str, gcs: list[str], **sections: Any) -> DaemonConfig:
    data: dict[str, Any] = {"vehicle": str(VEHICLE), "model": str(MODEL),
                            "autopilot": {"url": autopilot, "reconnect_min_s": 0.2,
                                          "reconnect_max_s": 1.0},
                            "gcs": gcs, "logging": {"counters_interval_s": 2.0}}
    for k, v in sections.items():
        data[k] = {**data.get(k, {}), **v} if isinstance(v, dict) else v
    return load(DaemonConfig, data)


class DaemonThread:
    """The daemon on its own event loop in a thread (as ``windd run`` runs it)."""

    def __init__(self, cfg: DaemonConfig, log_path: Path | None = None) -> None:
        self.cfg = cfg
        self.daemon: Daemon | None = None
        self.loop: asyncio.AbstractEventLoop | None = None
        self.stop_event: asyncio.Event | None = None
        self.result: int | None = None
        self.error: BaseException | None = None
        self._ready = threading.Event()
        self._log = open(log_path, "w") if log_path else None  # noqa: SIM115
        if self._log:
            setup_logging("info", "json", stream=self._log)
        self.thread = threading.Thread(target=self._main, daemon=True, name="daemon")

    def _main(self) -> None:
        async def go():
            self.loop = asyncio.get_running_loop()
            self.stop_event = asyncio.Event()
            self.daemon = Daemon(self.cfg)
            self._ready.set()
            return await self.daemon.run(self.stop_event)

        try:
            self.result = asyncio.run(go())
        except BaseException as exc:
            self.error = exc
            self._ready.set()

    def __enter__(self) -> DaemonThread:
        self.thread.start()
        assert self._ready.wait(20)
        if self.error:
            raise self.error
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.loop is not None and self.stop_event is not None:
            with contextlib.suppress(RuntimeError):
                self.loop.call_soon_threadsafe(self.stop_event.set)
        self.thread.join(5)
        assert not self.thread.is_alive(), "daemon did not stop"
        if self._log:
            setup_logging("info", "json")  # back to stderr before the file goes
            self._log.close()
        if self.error:
            raise self.error


WAIT_SCALE = 4.0
"""``wait_for`` waits this many times its ``timeout``: the timeout only limits how long a
failing test hangs, and the machine may be several times slower or busier than the one the
timeout was chosen on."""


def wait_for(pred, timeout: float, step: float = 0.05) -> bool:
    """Poll ``pred`` until it is true (True) or ``timeout`` × :data:`WAIT_SCALE` s passed
    (False)."""
    end = time.monotonic() + timeout * WAIT_SCALE
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def truth_at(out: Path, time_us) -> Any:
    """True wind (N, 3) from the sim's truth.csv at autopilot times ``time_us``."""
    import numpy as np

    tr = np.loadtxt(out / "truth.csv", delimiter=",", skiprows=1, ndmin=2)
    t = np.asarray(time_us, float)
    return np.column_stack([np.interp(t, tr[:, 0] * 1e6, tr[:, 1 + j]) for j in range(3)])


def log_events(text: str, name: str) -> list[dict]:
    """The JSON log lines of ``text`` whose ``event`` is ``name`` (other lines skipped)."""
    import json

    out = []
    for line in text.splitlines():
        try:
            e = json.loads(line)
        except ValueError:
            continue
        if isinstance(e, dict) and e.get("event") == name:
            out.append(e)
    return out
