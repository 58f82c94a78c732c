"""MAVLink endpoints on the event loop: the autopilot link and the ground-station outputs.

Reads never block: the pymavlink connection's file descriptor is watched with
``loop.add_reader`` and drained with non-blocking reads, the bytes parsed by the connection's
own ``MAVLink`` object. Each connection has exactly one writer (its own ``MAVLink`` packer:
sequence numbers, and later signing state, belong to the connection). Opening a connection
that may block (TCP connect, serial open) runs in a worker thread. A link that is down or
absent is retried with exponential backoff and logged once per interval; it is never a
failed start.

A UDP autopilot link hears whoever sends to its port. Until the vehicle is known a
``udpin`` link writes to the :data:`UDP_SENDERS_KEPT` most recent senders; once the daemon
has locked onto the vehicle (:meth:`PymavlinkLink.vehicle_heartbeat`) the link knows the
vehicle's address (the one its HEARTBEATs come from): it writes only there, and of what
other addresses send it passes on only HEARTBEATs (so other systems are still seen) and
counts the rest as ``foreign_frames`` — a flood or a spoofer on another address neither
reaches the estimator nor receives the daemon's requests and estimates. The vehicle's
address moves only when its HEARTBEATs come from another one after ``silence_timeout_s``
without one from the old (an autopilot or router restarted on a new port).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from windd.mavlink.dialect import connect, dialect
from windd.service.endpoint_url import EndpointUrl

COMPANION_COMPONENT = 191
"""MAV_COMP_ID_ONBOARD_COMPUTER."""
TCP_CLIENT_BUFFER_LIMIT = 64 * 1024
"""A ground-station TCP client whose unsent backlog exceeds this (bytes) is dropped."""

OnMessages = Callable[[list[Any], int], None]
"""Callback: (pymavlink messages, local arrival time µs)."""


_HEADER_V1 = 6
"""MAVLink 1 header length: a fresh parser's expected length is this + 2."""
READ_SIZE = 65536
"""Bytes asked of one TCP recv."""
_UDP = ("udpin", "udpout")
UDP_SENDERS_KEPT = 8
"""A ``udpin`` link writes to at most this many recent senders before the vehicle is known."""


def now_us() -> int:
    """Local monotonic time, µs (the event loop's clock)."""
    return time.monotonic_ns() // 1000


class Identity:
    """Who the daemon speaks as: the vehicle's system id and component 191."""

    def __init__(self, system_id: int | None) -> None:
        self.system_id = system_id
        self.configured = system_id is not None
        self._links: list[Any] = []

    def attach(self, mav: Any) -> None:
        mav.srcSystem = self.system_id or 1
        mav.srcComponent = COMPANION_COMPONENT
        self._links.append(mav)

    def detach(self, mav: Any) -> None:
        with contextlib.suppress(ValueError):
            self._links.remove(mav)

    def learn(self, system_id: int) -> bool:
        """Adopt the vehicle's id (unless configured); True if it changed."""
        if self.configured or system_id == self.system_id:
            return False
        self.system_id = system_id
        for mav in self._links:
            mav.srcSystem = system_id
        return True


class _Backoff:
    def __init__(self, lo: float, hi: float) -> None:
        self.lo, self.hi = lo, hi
        self.delay = lo

    def next(self) -> float:
        d = self.delay
        self.delay = min(self.delay * 2.0, self.hi)
        return d

    def reset(self) -> None:
        self.delay = self.lo


class PymavlinkLink:
    """One pymavlink connection (autopilot, or a UDP ground-station output) with reconnect.

    ``on_messages`` gets every parsed message (None: read and discard, as outputs do).
    """

    def __init__(self, name: str, ep: EndpointUrl, identity: Identity, log: Any,
                 on_messages: OnMessages | None = None, reconnect_min_s: float = 0.5,
                 reconnect_max_s: float = 10.0, silence_timeout_s: float | None = None,
                 signing: Any = None, on_up: Callable[[], None] | None = None) -> None:
        self.name, self.ep, self.identity, self.log = name, ep, identity, log
        self.on_up = on_up
        """Called each time the connection (re)opens."""
        self.signing = signing
        """A :class:`windd.service.signing.Signing`, or None (unsigned link)."""
        self.on_messages = on_messages
        self.backoff = _Backoff(reconnect_min_s, reconnect_max_s)
        self.silence_timeout_s = silence_timeout_s
        self.conn: Any = None
        self.counters: Counter[str] = Counter()
        self.last_rx_us = 0
        self._closed: asyncio.Event | None = None
        self._fd = -1
        self._down_since: float | None = None
        self._last_down_log = 0.0
        self._attempts = 0
        self.rx_addr: Any = None
        """Source address of the messages being delivered (``udpin`` only)."""
        self.peer: Any = None
        """The vehicle's address once known (``udpin`` only): the only one written to."""
        self._peer_seen = 0.0
        self._senders: dict[Any, None] = {}

    @property
    def up(self) -> bool:
        return self.conn is not None

    def _open(self) -> Any:
        ep = self.ep
        if ep.kind == "serial":
            conn = connect(ep.device, baud=ep.baud or 115200)
            port = getattr(conn, "port", None)
            if port is not None and hasattr(port, "write_timeout"):
                port.write_timeout = 0
        elif ep.kind == "tcp":
            conn = connect(ep.pymavlink, retries=0)
        else:
            conn = connect(ep.pymavlink)
        return conn

    async def run(self, stop: asyncio.Event) -> None:
        """Keep the connection open until ``stop`` is set."""
        loop = asyncio.get_running_loop()
        while not stop.is_set():
            try:
                conn = await asyncio.to_thread(self._open)
            except Exception as exc:  # OSError, serial errors, ...: all mean "down, retry"
                self._attempts += 1
                self.counters["open_failures"] += 1
                delay = self.backoff.next()
                mono = time.monotonic()
                if self._down_since is None:
                    self._down_since = mono
                if mono - self._last_down_log >= self.backoff.hi or self._attempts == 1:
                    self._last_down_log = mono
                    self.log.warning("link_down", link=self.name, url=str(self.ep),
                                     error=str(exc), attempts=self._attempts,
                                     retry_in_s=round(delay, 2))
                await _wait(stop, delay)
                continue
            self._attach(conn, loop)
            if self._down_since is not None:
                self.log.info("link_up", link=self.name, url=str(self.ep),
                              down_s=round(time.monotonic() - self._down_since, 2))
            else:
                self.log.info("link_up", link=self.name, url=str(self.ep))
            self._down_since, self._attempts = None, 0
            self.backoff.reset()
            if self.on_up is not None:
                self.on_up()
            assert self._closed is not None
            silence = asyncio.ensure_future(self._watch_silence()) if (
                self.silence_timeout_s and self.ep.kind in ("tcp", "serial")) else None
            stopper = asyncio.ensure_future(stop.wait())
            closer = asyncio.ensure_future(self._closed.wait())
            await asyncio.wait({stopper, closer}, return_when=asyncio.FIRST_COMPLETED)
            for t in (stopper, closer, silence):
                if t is not None:
                    t.cancel()
            self._detach(loop)
            if not stop.is_set():
                self._down_since = time.monotonic()
                self._last_down_log = self._down_since
                self.log.warning("link_lost", link=self.name, url=str(self.ep))
                await _wait(stop, self.backoff.next())

    async def _watch_silence(self) -> None:
        assert self.silence_timeout_s is not None and self._closed is not None
        while True:
            await asyncio.sleep(self.silence_timeout_s / 4)
            if now_us() - self.last_rx_us > self.silence_timeout_s * 1e6:
                self.counters["silence_reopen"] += 1
                self._closed.set()
                return

    def _attach(self, conn: Any, loop: asyncio.AbstractEventLoop) -> None:
        self.conn = conn
        self.identity.attach(conn.mav)
        conn.mav.robust_parsing = True
        if self.signing is not None:
            self.signing.apply(conn)
        self._closed = asyncio.Event()
        self.last_rx_us = now_us()
        fd = conn.fd if self.ep.kind != "serial" else conn.port.fileno()
        self._fd = fd
        loop.add_reader(fd, self._readable)
        self.counters["opened"] += 1

    def _detach(self, loop: asyncio.AbstractEventLoop) -> None:
        conn, self.conn = self.conn, None
        if conn is None:
            return
        with contextlib.suppress(Exception):
            loop.remove_reader(self._fd)
        self.identity.detach(conn.mav)
        if self.signing is not None:
            try:
                self.signing.release()
            except OSError as exc:
                self.log.warning("signing_timestamp_not_saved", link=self.name, error=str(exc))
        with contextlib.suppress(Exception):
            conn.close()

    def close(self) -> None:
        """Close now (shutdown)."""
        with contextlib.suppress(RuntimeError):
            self._detach(asyncio.get_running_loop())

    def vehicle_heartbeat(self) -> None:
        """The locked vehicle's HEARTBEAT is being delivered: on UDP, its address is the
        vehicle's from now on (moved only after ``silence_timeout_s`` without one from the
        old address)."""
        if self.ep.kind not in _UDP or self.rx_addr is None:
            return
        mono = time.monotonic()
        if self.rx_addr == self.peer:
            self._peer_seen = mono
            return
        if self.peer is None or mono - self._peer_seen > (self.silence_timeout_s or 5.0):
            if self.peer is not None:
                self.log.warning("vehicle_address_moved", link=self.name, old=str(self.peer),
                                 new=str(self.rx_addr))
            self.peer, self._peer_seen = self.rx_addr, mono
            self._set_clients()
        else:
            self.counters["heartbeats_from_other_address"] += 1

    def _set_clients(self) -> None:
        conn = self.conn
        if conn is not None and hasattr(conn, "clients"):
            conn.clients = {self.peer} if self.peer is not None else set(self._senders)

    def _read_chunk(self) -> bytes | None:
        """One non-blocking read: bytes (maybe empty = nothing more), None = closed."""
        conn = self.conn
        kind = self.ep.kind
        if kind in _UDP:
            try:
                data, addr = conn.port.recvfrom(READ_SIZE)
            except (BlockingIOError, InterruptedError):
                return b""
            except OSError:
                return b""
            if addr != self.rx_addr:
                self.rx_addr = addr
                if kind == "udpin" and self.peer is None and addr not in self._senders:
                    self._senders[addr] = None
                    while len(self._senders) > UDP_SENDERS_KEPT:
                        del self._senders[next(iter(self._senders))]
                    self._set_clients()
            return data
        if kind == "tcp":
            try:
                data = conn.port.recv(READ_SIZE)
            except (BlockingIOError, InterruptedError):
                return b""
            except OSError:
                return None
            return data if data else None
        if kind == "serial":
            port = conn.port
            try:
                return port.read(max(1, port.in_waiting))
            except Exception:  # serial.SerialException: device gone
                return None
        try:
            data = conn.recv()
        except OSError:
            return b""
        return data if isinstance(data, bytes | bytearray) else b""

    def _readable(self) -> None:
        if self.conn is None:
            return
        mav = self.conn.mav
        t = now_us()
        msgs: list[Any] = []
        addr = self.rx_addr
        udp = self.ep.kind in _UDP
        for _ in range(64):  # bounded: other work (the ticker) must not starve
            data = self._read_chunk()
            if data is None:
                self.counters["closed_by_peer"] += 1
                if self._closed is not None:
                    self._closed.set()
                with contextlib.suppress(Exception):
                    asyncio.get_running_loop().remove_reader(self._fd)
                break
            if not data:
                break
            if self.rx_addr != addr:  # udpin: deliver each sender's messages as its own
                new = self.rx_addr
                self.rx_addr = addr
                self._deliver(msgs, t)
                msgs, addr, self.rx_addr = [], new, new
            self.counters["rx_bytes"] += len(data)
            if udp and mav.buf_len():
                # A datagram holds whole frames: what a previous one left unfinished is junk,
                # and must not swallow the frames of this one as its "payload".
                self.counters["udp_partial_frames"] += 1
                mav.buf, mav.buf_index = bytearray(), 0
                mav.expected_length = _HEADER_V1 + 2
            try:
                got = mav.parse_buffer(data)
            except Exception:  # a parser error must never escape into the loop
                self.counters["parse_errors"] += 1
                got = None
            if got:
                msgs.extend(got)
            # A short TCP read has emptied the socket (no second recv just to meet EAGAIN: ~1/3
            # of the reader's syscalls); if more arrived meanwhile the reader fires again.
            if self.ep.kind == "serial" or (self.ep.kind == "tcp" and len(data) < READ_SIZE):
                break
        self._deliver(msgs, t)

    def _deliver(self, msgs: list[Any], t: int) -> None:
        peer = self.peer
        if peer is not None and msgs and self.rx_addr != peer:
            keep = [m for m in msgs if m.get_type() == "HEARTBEAT"]
            self.counters["foreign_frames"] += len(msgs) - len(keep)
            msgs = keep
        if msgs:
            self.last_rx_us = t
            self.counters["rx_msgs"] += len(msgs)
            if self.on_messages is not None:
                self.on_messages(msgs, t)

    def send(self, msg: Any) -> bool:
        """Pack ``msg`` with this connection's packer and write it; False when down/failed."""
        conn = self.conn
        if conn is None:
            self.counters["tx_dropped_down"] += 1
            return False
        try:
            conn.mav.send(msg)
        except (OSError, ValueError) as exc:
            self.counters["tx_errors"] += 1
            if self.ep.kind in ("tcp", "serial") and self._closed is not None:
                self.log.warning("write_failed", link=self.name, error=str(exc))
                self._closed.set()
            return False
        except Exception:  # serial write timeout and similar
            self.counters["tx_errors"] += 1
            return False
        self.counters["tx_msgs"] += 1
        return True


class TcpServerOutput:
    """A ground-station TCP server: every connected client gets every message.

    Input from clients is read and discarded (ground-station endpoints are output-only).
    """

    def __init__(self, name: str, ep: EndpointUrl, identity: Identity, log: Any) -> None:
        self.name, self.ep, self.identity, self.log = name, ep, identity, log
        self.mav = dialect().MAVLink(None)
        identity.attach(self.mav)
        self.clients: set[asyncio.StreamWriter] = set()
        self.counters: Counter[str] = Counter()
        self.server: asyncio.Server | None = None
        self.bound: tuple[str, int] | None = None

    @property
    def up(self) -> bool:
        return self.server is not None

    async def run(self, stop: asyncio.Event) -> None:
        backoff = _Backoff(0.5, 10.0)
        while not stop.is_set() and self.server is None:
            try:
                self.server = await asyncio.start_server(self._client, self.ep.host,
                                                         self.ep.port)
            except OSError as exc:
                self.counters["open_failures"] += 1
                delay = backoff.next()
                self.log.warning("link_down", link=self.name, url=str(self.ep),
                                 error=str(exc), retry_in_s=delay)
                await _wait(stop, delay)
        if self.server is None:
            return
        self.bound = self.server.sockets[0].getsockname()[:2]
        self.log.info("listening", link=self.name, url=str(self.ep), port=self.bound[1])
        await stop.wait()

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter
                      ) -> None:
        peer = writer.get_extra_info("peername")
        self.clients.add(writer)
        self.counters["clients_connected"] += 1
        self.log.info("gcs_client_connected", link=self.name, peer=str(peer))
        try:
            while True:
                data = await reader.read(4096)
                if not data:
                    break
                self.counters["rx_bytes_discarded"] += len(data)
        except (ConnectionError, OSError):
            pass
        finally:
            self.clients.discard(writer)
            with contextlib.suppress(Exception):
                writer.close()
            self.log.info("gcs_client_gone", link=self.name, peer=str(peer))

    def send(self, msg: Any) -> bool:
        if not self.clients:
            self.counters["tx_no_client"] += 1
            return False
        try:
            buf = msg.pack(self.mav)
        except Exception:  # a value the wire cannot carry: count it, never stop the tick
            self.counters["tx_errors"] += 1
            return False
        self.mav.seq = (self.mav.seq + 1) & 0xFF
        for w in list(self.clients):
            if w.transport.is_closing() or (
                    w.transport.get_write_buffer_size() > TCP_CLIENT_BUFFER_LIMIT):
                self.counters["clients_dropped"] += 1
                self.clients.discard(w)
                w.close()
                continue
            w.write(buf)
        self.counters["tx_msgs"] += 1
        return True

    def close(self) -> None:
        for w in list(self.clients):
            w.close()
        self.clients.clear()
        if self.server is not None:
            self.server.close()


async def _wait(stop: asyncio.Event, seconds: float) -> None:
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(stop.wait(), seconds)
