"""A pymavlink connection on the event loop: the autopilot link, or a UDP ground-station output.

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

The ground-station TCP server is :class:`windd.service.tcp_output.TcpServerOutput`, the
daemon's identity :class:`windd.service.identity.Identity` (both importable from here).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

from windd.mavlink.dialect import connect
from windd.service.endpoint_url import EndpointUrl
from windd.service.identity import COMPANION_COMPONENT, Identity, now_us
from windd.service.retry import Backoff, wait_or_stop
from windd.service.tcp_output import TCP_CLIENT_BUFFER_LIMIT, TcpServerOutput

OnMessages = Callable[[list[Any], int], None]
"""Callback: (pymavlink messages, local arrival time µs)."""


_HEADER_V1 = 6
"""MAVLink 1 header length: a fresh parser's expected length is this + 2."""
READ_SIZE = 65536
"""Bytes asked of one TCP recv."""
_UDP = ("udpin", "udpout")
UDP_SENDERS_KEPT = 8
"""A ``udpin`` link writes to at most this many recent senders before the vehicle is known."""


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
        self.backoff = Backoff(reconnect_min_s, reconnect_max_s)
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
                await wait_or_stop(stop, delay)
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
                await wait_or_stop(stop, self.backoff.next())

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


__all__ = ["COMPANION_COMPONENT", "TCP_CLIENT_BUFFER_LIMIT", "Identity", "OnMessages",
           "PymavlinkLink", "TcpServerOutput", "now_us"]
