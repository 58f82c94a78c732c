"""Fly a scenario in (scaled) real time and serve it as a MAVLink vehicle on a link.

``url`` is a pymavlink connection string for the vehicle's end: ``tcpin:HOST:PORT`` (it
listens, like ArduPilot SITL's 5760; port 0 picks a free one, reported to ``on_ready``),
``udpout:HOST:PORT`` (it sends there and answers whoever replies), ``udpin:HOST:PORT``.
Simulated time runs at wall clock × ``time_scale``; frames leave when their (faulted)
delivery time comes. Outputs as offline (flight.tlog with real receive-side Unix times,
truth.csv flushed about once a second, anemometer.csv, companion_wind.csv).
"""

from __future__ import annotations

import select
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pymavlink import mavutil

from windd.mavlink.dialect import connect
from windd.sim.faults import FaultConfig
from windd.sim.offline import FlightRunner, FlightSummary, ScriptedCompanion, make_vehicle
from windd.sim.seeding import DEFAULT_CONTROLLER

MAX_SLEEP_S = 0.005


def bound_address(conn: Any) -> tuple[str, int] | None:
    """The local (host, port) a tcpin/udpin connection listens on, if any."""
    sock = getattr(conn, "listen", None) or getattr(conn, "port", None)
    try:
        return sock.getsockname() if sock is not None else None
    except OSError:
        return None


def _drop_closed_tcp_client(conn: Any) -> None:
    """Let a ``tcpin`` vehicle accept a new GCS after the old one hung up.

    pymavlink's ``mavtcpin`` cannot tell an orderly close (recv returns b"") from "no
    data", so it would keep the dead socket forever; SITL accepts the next client.
    """
    if not isinstance(conn, mavutil.mavtcpin) or conn.port is None:
        return
    readable, _, _ = select.select([conn.port], [], [], 0)
    if not readable:
        return
    try:
        data = conn.port.recv(1, socket.MSG_PEEK)
    except BlockingIOError:
        return
    except OSError:
        data = b""
    if data == b"":
        conn.port.close()
        conn.port = None
        conn.fd = conn.listen.fileno()


def run_live(
    scenario: str,
    url: str,
    out_dir: Path | str,
    *,
    seed: int = 0,
    flavour: str = "ardupilot",
    airframe: str = "m300",
    flight: int = 0,
    controller: str = DEFAULT_CONTROLLER,
    faults: FaultConfig | None = None,
    time_scale: float = 1.0,
    requests_hz: dict[str, float] | None = None,
    truth_hz: float = 50.0,
    duration_s: float | None = None,
    vehicle: Any = None,
    stop: threading.Event | None = None,
    on_ready: Callable[[tuple[str, int] | None], None] | None = None,
    signing_key: bytes | None = None,
    allow_unsigned: bool = False,
    signing_timestamp: int | None = None,
) -> FlightSummary:
    """Serve the simulated vehicle on ``url`` until the scenario ends or ``stop`` is set.

    ``signing_key`` (32 bytes): MAVLink 2 signing as an autopilot does it — every frame it
    sends is signed, unsigned incoming frames are dropped unless ``allow_unsigned``;
    ``signing_timestamp`` (10 µs units since 2015) starts its signing clock (default: now).
    """
    if time_scale <= 0:
        raise ValueError("time_scale must be > 0")
    if vehicle is None:
        vehicle = make_vehicle(scenario, airframe, seed, flight, controller)
    stop = stop or threading.Event()
    companion = ScriptedCompanion(flavour, requests_hz or {})
    runner = FlightRunner(vehicle, Path(out_dir), flavour, faults, seed, truth_hz,
                          duration_s, unix_time_us=lambda: time.time_ns() // 1000)
    try:
        conn = connect(url, source_system=1, source_component=1)
    except BaseException:
        runner.close()
        raise
    if signing_key is not None:
        conn.setup_signing(signing_key, sign_outgoing=False,
                           allow_unsigned_callback=lambda *_: allow_unsigned)
        mav = runner.autopilot.mav
        mav.signing.secret_key = signing_key
        mav.signing.sign_outgoing = True
        mav.signing.link_id = 0
        mav.signing.timestamp = (conn.mav.signing.timestamp if signing_timestamp is None
                                 else signing_timestamp)
    try:
        if on_ready is not None:
            on_ready(bound_address(conn))
        for msg, frame in companion.messages():
            runner.receive(msg, frame)
        wall0 = time.monotonic()
        last_flush = wall0
        while not runner.done and not stop.is_set():
            wall = time.monotonic()
            now_el = int((wall - wall0) * time_scale * 1e6)
            runner.run_until(now_el)
            for frame in runner.deliver(now_el):
                conn.write(frame)
            while (msg := conn.recv_msg()) is not None:
                if msg.get_type() != "BAD_DATA":
                    runner.receive(msg, bytes(msg.get_msgbuf()))
            _drop_closed_tcp_client(conn)
            if wall - last_flush > 1.0:
                runner.truth.flush()
                if runner.mocap is not None:
                    runner.mocap.flush()
                runner.tlog.flush()
                last_flush = wall
            nxt = runner.next_event_elapsed_us()
            wait = max(0.0, min(MAX_SLEEP_S, (nxt - now_el) / 1e6 / time_scale))
            fd = getattr(conn, "fd", None)
            if fd is not None and fd >= 0:
                select.select([fd], [], [], wait)
            elif wait:
                time.sleep(wait)
    finally:
        summary = runner.close()
        conn.close()
    return summary
