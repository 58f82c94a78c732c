"""A ground-station TCP server output: every connected client gets every message.

Output only: what clients send is read and discarded. A client whose unsent backlog exceeds
:data:`TCP_CLIENT_BUFFER_LIMIT` is dropped (a stalled ground station never stalls the
daemon); a message the wire cannot carry is counted as ``tx_errors``, never raised.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections import Counter
from typing import Any

from windd.mavlink.dialect import dialect
from windd.service.endpoint_url import EndpointUrl
from windd.service.identity import Identity
from windd.service.retry import Backoff, wait_or_stop

TCP_CLIENT_BUFFER_LIMIT = 64 * 1024
"""A ground-station TCP client whose unsent backlog exceeds this (bytes) is dropped."""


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
        backoff = Backoff(0.5, 10.0)
        while not stop.is_set() and self.server is None:
            try:
                self.server = await asyncio.start_server(self._client, self.ep.host,
                                                         self.ep.port)
            except OSError as exc:
                self.counters["open_failures"] += 1
                delay = backoff.next()
                self.log.warning("link_down", link=self.name, url=str(self.ep),
                                 error=str(exc), retry_in_s=delay)
                await wait_or_stop(stop, delay)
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
