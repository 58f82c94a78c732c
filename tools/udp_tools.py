"""Real UDP sockets between the simulated vehicle and the daemon, for attacks and faults.

:class:`UdpRelay` sits between a vehicle that sends to it (``windd sim --link
udpout:127.0.0.1:<relay.port>``) and a daemon on ``udpin``: it forwards both ways, can drop
the uplink (daemon → vehicle) while ``uplink_down`` is set, can inject frames towards
the vehicle (as a ground station would), and follows the vehicle's clock
(``vehicle_time_us``, from the ATTITUDE frames it forwards: what an eavesdropper knows).
:class:`Sender` sends frames from its own socket (another address: an attacker, a second
vehicle) to the daemon's port on a schedule.
:func:`second_vehicle` builds another vehicle's telemetry (its own system id and clock).
"""

from __future__ import annotations

import math
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from windd.mavlink.dialect import connect, dialect, encoder


class UdpRelay:
    """vehicle ⇄ relay ⇄ daemon (udpin at ``daemon_port``), in a thread."""

    def __init__(self, daemon_port: int, host: str = "127.0.0.1") -> None:
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind((host, 0))
        self.port = self.vehicle_side.getsockname()[1]
        self.daemon_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.daemon_side.bind((host, 0))
        self.daemon_addr = (host, daemon_port)
        self.vehicle_addr: tuple[str, int] | None = None
        self.uplink_down = threading.Event()
        self.up_dropped = self.up_sent = self.down_sent = 0
        self.vehicle_time_us: int | None = None
        self._parser = dialect().MAVLink(None)
        self._parser.robust_parsing = True
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True, name="udp-relay")
        self._th.start()

    def to_vehicle(self, frame: bytes) -> None:
        """Inject one frame towards the vehicle (from the relay's address)."""
        if self.vehicle_addr is not None:
            self.vehicle_side.sendto(frame, self.vehicle_addr)

    def _run(self) -> None:
        socks = [self.vehicle_side, self.daemon_side]
        while not self._stop.is_set():
            r, _, _ = select.select(socks, [], [], 0.05)
            for s in r:
                try:
                    data, addr = s.recvfrom(65536)
                except OSError:
                    continue
                if s is self.vehicle_side:
                    self.vehicle_addr = addr
                    self.daemon_side.sendto(data, self.daemon_addr)
                    self.down_sent += 1
                    self._follow_clock(data)
                elif self.uplink_down.is_set() or self.vehicle_addr is None:
                    self.up_dropped += 1
                else:
                    self.vehicle_side.sendto(data, self.vehicle_addr)
                    self.up_sent += 1

    def _follow_clock(self, data: bytes) -> None:
        try:
            msgs = self._parser.parse_buffer(data) or []
        except Exception:
            return
        for m in msgs:
            if m.get_type() == "ATTITUDE":
                self.vehicle_time_us = m.time_boot_ms * 1000

    def close(self) -> None:
        self._stop.set()
        self._th.join(2)
        self.vehicle_side.close()
        self.daemon_side.close()


FrameSource = Callable[[float], list[bytes]]
"""frames(elapsed_s) → the frames to send now."""


class Sender:
    """Sends ``source(elapsed)`` every ``period_s`` from its own UDP socket to ``target`` —
    or, given ``sock`` (a relay's ``daemon_side``), from that socket's address: as if from
    the vehicle (a router merging streams, or a spoofed source address)."""

    def __init__(self, target: tuple[str, int], source: FrameSource, period_s: float = 0.02,
                 duration_s: float | None = None, sock: socket.socket | None = None) -> None:
        self._own = sock is None
        if sock is None:
            sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            sock.bind(("127.0.0.1", 0))
        self.sock = sock
        self.target, self.source, self.period_s = target, source, period_s
        self.duration_s = duration_s
        self.sent = 0
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True, name="udp-sender")

    def start(self) -> Sender:
        self._th.start()
        return self

    def _run(self) -> None:
        t0 = time.monotonic()
        k = 0
        while not self._stop.is_set():
            el = time.monotonic() - t0
            if self.duration_s is not None and el >= self.duration_s:
                return
            for fr in self.source(el):
                try:
                    self.sock.sendto(fr, self.target)
                    self.sent += 1
                except OSError:
                    pass
            k += 1
            self._stop.wait(max(0.0, t0 + k * self.period_s - time.monotonic()))

    @property
    def done(self) -> bool:
        return not self._th.is_alive()

    def close(self) -> None:
        self._stop.set()
        if self._th.is_alive():
            self._th.join(2)
        if self._own:
            self.sock.close()


def second_vehicle(system_id: int = 9, boot_s: float = 3.0, heartbeat: bool = True
                   ) -> FrameSource:
    """Another quadrotor's telemetry (ArduPilot flavour) with its own clock, which starts at
    ``boot_s`` s since its boot: HEARTBEAT at 1 Hz, ATTITUDE, LOCAL_POSITION_NED,
    HIGHRES_IMU and ESC_TELEMETRY_1_TO_4 at 50 Hz (one set per call)."""
    m, mav = dialect(), encoder(system_id, 1)
    state = {"hb": -1.0}

    def frames(el: float) -> list[bytes]:
        t = round((boot_s + el) * 1e6)
        out = []
        if heartbeat and el - state["hb"] >= 1.0:
            state["hb"] = el
            out.append(m.MAVLink_heartbeat_message(2, 3, 217, 4, 4, 3).pack(mav))
        out.append(m.MAVLink_attitude_message(t // 1000, 0.05, -0.03, 1.0 + 0.1 * math.sin(el),
                                              0, 0, 0).pack(mav))
        out.append(m.MAVLink_local_position_ned_message(t // 1000, 0, 0, -5, 2.0, -1.0,
                                                        0.1).pack(mav))
        out.append(m.MAVLink_highres_imu_message(t, 0.4, -0.2, -9.7, 0, 0, 0, 0, 0, 0, 1013.0,
                                                 0, 5.0, 25.0, 0x1A3F, 0).pack(mav))
        out.append(m.MAVLink_esc_telemetry_1_to_4_message([30] * 4, [2400] * 4, [900] * 4,
                                                          [0] * 4, [3100] * 4,
                                                          [0] * 4).pack(mav))
        return out

    return frames


@dataclass
class WindRx:
    """One WIND_COV as a ground station received it."""

    t_local: float
    sysid: int
    compid: int
    time_usec: int
    wind: tuple[float, float, float]
    sigma_h: float
    sigma_v: float

    @property
    def valid(self) -> bool:
        return all(math.isfinite(v) for v in self.wind)


@dataclass
class GcsListener:
    """A UDP ground station on a free port, collecting what arrives (in a thread)."""

    port: int = 0
    wind: list[WindRx] = field(default_factory=list)
    heartbeats: list[tuple[int, int, int, int]] = field(default_factory=list)
    types: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.conn = connect(f"udpin:127.0.0.1:{self.port}")
        self.port = self.conn.port.getsockname()[1]
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True, name="gcs")
        self._th.start()

    def _run(self) -> None:
        import select

        while not self._stop.is_set():
            r, _, _ = select.select([self.conn.fd], [], [], 0.05)
            if not r:
                continue
            while (m := self.conn.recv_msg()) is not None:
                t = m.get_type()
                self.types[t] = self.types.get(t, 0) + 1
                if t == "WIND_COV":
                    self.wind.append(WindRx(time.monotonic(), m.get_srcSystem(),
                                            m.get_srcComponent(), m.time_usec,
                                            (m.wind_x, m.wind_y, m.wind_z), m.var_horiz,
                                            m.var_vert))
                elif t == "HEARTBEAT":
                    self.heartbeats.append((m.get_srcSystem(), m.get_srcComponent(), m.type,
                                            m.autopilot))

    def close(self) -> None:
        self._stop.set()
        self._th.join(2)
        self.conn.close()


def free_udp_port() -> int:
    """A UDP port nobody uses on 127.0.0.1 right now."""
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
