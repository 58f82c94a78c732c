"""Input-rate requests (MAV_CMD_SET_MESSAGE_INTERVAL) that keep asking until the stream flows.

ArduPilot sends HIGHRES_IMU only when asked; a request lost on the uplink (an outage at
connect time, a busy radio) must not leave the daemon without it for the rest of the flight.
So every planned stream is watched by whether its messages arrive (the decoder's
``received`` counts), not only by the COMMAND_ACK:

* after the vehicle is found or reboots (:meth:`StreamRequests.restart`) every stream is
  asked for once at its rate;
* a stream that has not arrived for :data:`STREAM_STALE_S` (or five of its periods) is
  *missing*: it is asked for again and again until it arrives — the first attempt waits
  ``ack_timeout_s`` for the ACK, later ones back off from ``RETRY_MIN_S`` to
  ``streams.retry_max_s`` (one COMMAND_LONG of 41 bytes each);
* a stream that flows but whose rate request was not acknowledged is asked ``retries`` more
  times, then left as it is;
* an autopilot that answers with a refusal is asked again after :data:`REFUSED_RETRY_S`.

Only one request is in flight at a time (COMMAND_ACK does not say which stream it answers).
Counters: ``interval_requests_sent``, ``interval_accepted``, ``interval_refused`` (the
autopilot said no), ``interval_timeouts`` (no answer; ``interval_ack_timeouts`` per
attempt), ``streams_missing`` (a stream found missing), ``streams_recovered``.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

STREAM_STALE_S = 1.0
"""A stream with no message for this long (s; at least five of its periods) is missing."""
RETRY_MIN_S = 0.25
"""First back-off (s) between requests for a missing stream that got no answer."""
REFUSED_RETRY_S = 5.0
"""A missing stream the autopilot refused is asked for again after this long (s)."""
POLL_S = 0.05
"""How often (s) the arrivals are checked when no request is due."""
LINK_ALIVE_US = 2_000_000
"""Stream requests are sent only while the autopilot link delivered something this
recently (µs): a silent link cannot tell which stream is missing."""
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_AUTOPILOT_PX4 = 12
MSG_ID = {"ATTITUDE": 30, "LOCAL_POSITION_NED": 32, "SERVO_OUTPUT_RAW": 36,
          "HIGHRES_IMU": 105, "ESC_STATUS": 291, "ESC_TELEMETRY_1_TO_4": 11030,
          "ESC_TELEMETRY_5_TO_8": 11031, "ESC_TELEMETRY_9_TO_12": 11032}
"""MAVLink message ids of the streams the daemon asks for."""


def stream_plan(streams: Any, thrust_source: str, rotors: int,
                autopilot_type: int | None) -> list[tuple[str, int, float]]:
    """The streams to ask for, [(name, msg_id, Hz)], from the ``streams`` config section:
    attitude, IMU, velocity and the thrust source's messages (``rpm``: ESC_STATUS from PX4,
    else the ESC_TELEMETRY groups covering ``rotors``; ``pwm``: SERVO_OUTPUT_RAW). A rate of
    0 leaves a stream out."""
    s = streams
    plan = [("ATTITUDE", MSG_ID["ATTITUDE"], s.attitude_hz),
            ("HIGHRES_IMU", MSG_ID["HIGHRES_IMU"], s.imu_hz),
            ("LOCAL_POSITION_NED", MSG_ID["LOCAL_POSITION_NED"], s.position_hz)]
    if thrust_source == "rpm":
        if autopilot_type == MAV_AUTOPILOT_PX4:
            plan.append(("ESC_STATUS", MSG_ID["ESC_STATUS"], s.thrust_hz))
        else:
            groups = ("ESC_TELEMETRY_1_TO_4", "ESC_TELEMETRY_5_TO_8",
                      "ESC_TELEMETRY_9_TO_12")
            for g in groups[: (rotors + 3) // 4]:
                plan.append((g, MSG_ID[g], s.thrust_hz))
    elif thrust_source == "pwm":
        plan.append(("SERVO_OUTPUT_RAW", MSG_ID["SERVO_OUTPUT_RAW"], s.thrust_hz))
    return [p for p in plan if p[2] > 0]


def interval_request(mod: Any, target_system: int, target_component: int, msg_id: int,
                     interval_us: float, attempt: int) -> Any:
    """COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL for ``msg_id`` every ``interval_us`` µs
    (``mod``: the dialect module; the attempt number goes in the confirmation field)."""
    return mod.MAVLink_command_long_message(
        target_system, target_component, MAV_CMD_SET_MESSAGE_INTERVAL, min(attempt, 255),
        float(msg_id), interval_us, 0, 0, 0, 0, 0)


def is_interval_ack(m: Any, vehicle_system: int | None, own_system: int | None) -> bool:
    """True for a COMMAND_ACK of SET_MESSAGE_INTERVAL from the locked vehicle
    (``vehicle_system``; None: no vehicle yet) addressed to us (``own_system``) or to all."""
    if m.command != MAV_CMD_SET_MESSAGE_INTERVAL:
        return False
    if vehicle_system is None or m.get_srcSystem() != vehicle_system:
        return False
    return getattr(m, "target_system", 0) in (0, own_system)


@dataclass
class _Stream:
    name: str
    msg_id: int
    hz: float
    need: bool = True
    """Its rate request has not been acknowledged in this round."""
    seen_count: int = 0
    last_seen: float | None = None
    next_try: float = 0.0
    failures: int = 0
    result: str = "pending"
    missing_logged: bool = False

    def stale_s(self) -> float:
        return max(STREAM_STALE_S, 5.0 / self.hz)


class StreamRequests:
    """Asks for the streams of ``plan()`` until they arrive (see the module docstring).

    ``plan()`` → [(name, msg_id, hz)]; ``send(msg_id, interval_us, attempt)`` sends one
    request; ``received`` counts arrivals per message type; ``ready()`` is True while
    requests make sense (vehicle known, link up and alive).
    """

    def __init__(self, plan: Callable[[], list[tuple[str, int, float]]],
                 send: Callable[[int, float, int], None], received: Mapping[str, int],
                 ready: Callable[[], bool], *, ack_timeout_s: float, retries: int,
                 retry_max_s: float, log: Any, counters: Counter[str],
                 results: dict[str, str], clock: Callable[[], float] = time.monotonic) -> None:
        self.plan, self.send, self.received, self.ready = plan, send, received, ready
        self.ack_timeout_s, self.retries, self.retry_max_s = ack_timeout_s, retries, retry_max_s
        self.log, self.counters, self.results, self.clock = log, counters, results, clock
        self.streams: list[_Stream] = []
        self.why = "start"
        self._ack: asyncio.Future[int] | None = None
        self._kick = asyncio.Event()

    # ------------------------------------------------------------------ inputs
    def restart(self, why: str) -> None:
        """A new round: every stream of the plan is asked for afresh (vehicle found,
        autopilot reboot)."""
        old = {s.name: s for s in self.streams}
        self.streams = []
        for name, msg_id, hz in self.plan():
            s = _Stream(name, msg_id, hz)
            prev = old.get(name)
            if prev is not None:  # keep what was seen: a flowing stream is not missing
                s.seen_count, s.last_seen = prev.seen_count, prev.last_seen
            self.streams.append(s)
        self.why = why
        self.counters["request_rounds"] += 1
        self._kick.set()

    def ack(self, code: int) -> None:
        """A COMMAND_ACK for SET_MESSAGE_INTERVAL arrived with result ``code``."""
        fut = self._ack
        if fut is not None and not fut.done():
            fut.set_result(code)

    # ------------------------------------------------------------------ loop
    def _missing(self, s: _Stream, now: float) -> bool:
        return s.last_seen is None or now - s.last_seen > s.stale_s()

    def _update_arrivals(self, now: float) -> None:
        for s in self.streams:
            c = self.received.get(s.name, 0)
            if c != s.seen_count:
                s.seen_count, s.last_seen = c, now
                if s.missing_logged:
                    s.missing_logged = False
                    self.counters["streams_recovered"] += 1
                    self.log.info("stream_arrived", stream=s.name)

    def _due(self, now: float) -> _Stream | None:
        missing = [s for s in self.streams if self._missing(s, now) and now >= s.next_try]
        if missing:
            return missing[0]
        return next((s for s in self.streams if s.need and now >= s.next_try), None)

    async def run(self, stop: asyncio.Event) -> None:
        """Until ``stop``: check the arrivals, send what is due, one request at a time."""
        while not stop.is_set():
            now = self.clock()
            self._update_arrivals(now)
            s = self._due(now) if self.ready() else None
            if s is None:
                self._kick.clear()
                with contextlib.suppress(TimeoutError):
                    await asyncio.wait_for(self._kick.wait(), POLL_S)
                continue
            await self._request(s, now)

    def _backoff(self, failures: int) -> float:
        return min(RETRY_MIN_S * 2.0 ** max(failures - 1, 0), self.retry_max_s)

    async def _request(self, s: _Stream, now: float) -> None:
        missing = self._missing(s, now)
        if missing and s.last_seen is not None and not s.missing_logged:
            s.missing_logged = True
            self.counters["streams_missing"] += 1
            self.log.warning("stream_missing", stream=s.name,
                             silent_s=round(now - s.last_seen, 2))
        loop = asyncio.get_running_loop()
        fut: asyncio.Future[int] = loop.create_future()
        self._ack = fut
        self.send(s.msg_id, 1e6 / s.hz, s.failures)
        self.counters["interval_requests_sent"] += 1
        wait = self.ack_timeout_s if s.failures == 0 else min(self.ack_timeout_s,
                                                               self._backoff(s.failures))
        done, _ = await asyncio.wait({fut}, timeout=wait)
        self._ack = None
        now = self.clock()
        if not done:
            fut.cancel()
            self.counters["interval_ack_timeouts"] += 1
            s.failures += 1
            if s.failures == 1 or s.result != "timeout":
                self.counters["interval_timeouts"] += 1
                self._log(s, "timeout")
            s.result = "timeout"
            if not self._missing(s, now) and s.failures > self.retries:
                s.need = False  # it flows at some rate: leave it
            s.next_try = now if self._missing(s, now) else now + self._backoff(s.failures)
            self.results[s.name] = s.result
            return
        code = fut.result()
        accepted = code == 0  # MAV_RESULT_ACCEPTED
        s.need = False
        s.failures = 0
        s.result = "accepted" if accepted else f"result_{code}"
        self.counters["interval_accepted" if accepted else "interval_refused"] += 1
        self._log(s, s.result)
        # give it time to arrive before it is asked for again
        s.next_try = now + (s.stale_s() if accepted else REFUSED_RETRY_S)
        self.results[s.name] = s.result

    def _log(self, s: _Stream, result: str) -> None:
        level = self.log.info if result == "accepted" else self.log.warning
        level("message_interval", stream=s.name, hz=s.hz, result=result, why=self.why,
              attempt=s.failures)
