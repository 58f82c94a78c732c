"""The windd daemon: autopilot telemetry in, WIND_COV out, one fixed-rate estimator tick.

Data flow (one way): autopilot link → pymavlink messages → :class:`MavlinkDecoder` (inputs
in the autopilot's time base, rejections counted by kind) → :class:`TickAligner` → at each
tick :meth:`WindEstimator.step` → WIND_COV (and optionally WIND, and
MAV_CMD_EXTERNAL_WIND_ESTIMATE) to the autopilot and every ground-station output.

Identity: the vehicle is locked once, on the first flight controller's HEARTBEAT (within
the configured system/component id; :mod:`windd.service.vehicle_lock`); other systems are
counted and ignored. The daemon speaks as that system id and component 191 (onboard
computer), with a HEARTBEAT as MAV_TYPE_ONBOARD_CONTROLLER / MAV_AUTOPILOT_INVALID at 1 Hz.
Input rates are requested with MAV_CMD_SET_MESSAGE_INTERVAL until each stream arrives, and
again when one stops or the autopilot reboots (:mod:`windd.service.stream_requests`).

Each tick has an autopilot-time stamp (:class:`AutopilotClock`, a consensus of the input
streams) that never steps back except across an autopilot reboot. An estimate that is not
valid (stale or missing inputs, warming up, no model, beyond physical bounds) is sent as
WIND_COV with NaN fields: a number is only ever sent in the tick that computed it.

Tasks run in an :class:`asyncio.TaskGroup`: a task that fails stops the daemon, logged
with its traceback, and :meth:`Daemon.run` returns 70 (EX_SOFTWARE) so systemd restarts
it. Signal handlers only set the stop event; everything closes within a second.

Parts, composed by :class:`Daemon`: the input path (:mod:`windd.service.inputs`), the tick
and its outputs (:mod:`windd.service.output`), operator commands and the bias-trim
COMMAND_LONG (:mod:`windd.service.commands`), the stream-request protocol
(:mod:`windd.service.stream_requests`) and message signing (:mod:`windd.service.signing`).
Tests and tools drive a daemon that is built but not started through
:meth:`Daemon.feed` (frames in at a local time) and :meth:`Daemon.tick` (one tick).
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import math
import signal
import time
import traceback
from collections import Counter, deque
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from windd.config import VehicleConfig, load_vehicle
from windd.core.alignment import TickAligner
from windd.core.estimator import Estimate, WindEstimator
from windd.core.offset import AT_BOUND_HINT
from windd.mavlink.decode import MavlinkDecoder
from windd.mavlink.dialect import MAV_CMD_EXTERNAL_WIND_ESTIMATE, dialect, loaded_from
from windd.model_file import load_model
from windd.service.clock import AutopilotClock
from windd.service.commands import Commands
from windd.service.config import DaemonConfig, ticks_per_output
from windd.service.control import ControlServer
from windd.service.identity import Identity, now_us
from windd.service.inputs import AutopilotInput
from windd.service.links import PymavlinkLink
from windd.service.logsetup import get_logger
from windd.service.output import TickOutput
from windd.service.rejections import CHECK_S, RejectionMonitor
from windd.service.sdnotify import Notifier
from windd.service.signing import from_config as signing_from_config
from windd.service.signing import keep_saved
from windd.service.stream_requests import (
    LINK_ALIVE_US,
    StreamRequests,
    interval_request,
    stream_plan,
)
from windd.service.tcp_output import TcpServerOutput
from windd.service.ticker import PhaseLock, Ticker
from windd.service.vehicle_lock import VehicleLock

EX_SOFTWARE = 70
TIME_JUMP_CONFIRM = 3
"""Agreeing messages (at least; of two streams, over decode.REBOOT_CONFIRM_US, none of the
old time base between them) that make a step back a new time base (a reboot)."""


@dataclass
class LatestEstimate:
    """The last tick's estimate and its autopilot-time stamp (for status, demo, tests)."""

    estimate: Estimate | None = None
    stamp_us: int | None = None


class Daemon:
    """One running windd: build with a config, ``await run(stop)``."""

    def __init__(self, cfg: DaemonConfig, vehicle: VehicleConfig | None = None,
                 notifier: Notifier | None = None) -> None:
        self.cfg = cfg
        self.log = get_logger("windd")
        dialect()  # loaded (generated, if not shipped) now: never on the loop once it runs
        vpath = cfg.resolve(cfg.vehicle)
        self.vehicle = vehicle or load_vehicle(vpath)  # type: ignore[arg-type]
        mpath = cfg.resolve(cfg.model) if cfg.model else self.vehicle.model_path()
        self.model_path = Path(mpath) if mpath else None
        model = load_model(self.model_path, vehicle=self.vehicle.name,
                           fingerprint=self.vehicle.fingerprint(),
                           warn=lambda text: self.log.warning("model_unchecked", detail=text)
                           ) if mpath else None
        self.estimator = WindEstimator(self.vehicle.estimator_params(), model)
        self.rate_hz = self.vehicle.filter.rate_hz
        self.aligner = TickAligner(cfg.max_age.aligner_params(),
                                   thrust_kind=self.vehicle.thrust.source,
                                   thrust_width=1 if self.vehicle.thrust.source == "thrust"
                                   else self.vehicle.rotors)
        self.decoder = MavlinkDecoder(thrust_source=self.vehicle.thrust.source,
                                      rotors=self.vehicle.rotors,
                                      system_id=cfg.autopilot.system_id,
                                      confirm_jumps=TIME_JUMP_CONFIRM,
                                      limits=self.vehicle.input_limits())
        self.clock = AutopilotClock()
        self.identity = Identity(cfg.autopilot.system_id)
        self.lock = VehicleLock(cfg.autopilot.system_id, cfg.autopilot.component_id)
        self.target_component = cfg.autopilot.component_id or 1
        self.autopilot_type: int | None = None
        self.offset_at_bound = False
        self.signing_rejected: Counter[tuple[int, str]] = Counter()
        """Frames refused by signing, per (sending system id, "bad signature"|"unsigned")."""
        self.notifier = notifier or Notifier()
        ap = cfg.autopilot
        self.signing = signing_from_config(ap.signing, cfg.resolve, cfg.source)
        self.inputs = AutopilotInput(self)
        self.output = TickOutput(self)
        self.commands = Commands(self)
        self._parser: Any = None
        self.autopilot = PymavlinkLink(
            "autopilot", ap.endpoint(), self.identity, self.log, self._autopilot_messages,
            ap.reconnect_min_s, ap.reconnect_max_s, ap.silence_timeout_s,
            signing=self.signing, on_up=self.inputs.link_up)
        self.outputs: list[Any] = []
        for i, ep in enumerate(cfg.gcs_endpoints()):
            name = f"gcs{i}"
            if ep.kind == "tcpin":
                self.outputs.append(TcpServerOutput(name, ep, self.identity, self.log))
            else:
                self.outputs.append(PymavlinkLink(name, ep, self.identity, self.log, None))
        self.ticker = Ticker(self.rate_hz, self.output.tick)
        self.phase = PhaseLock(self.ticker.period)
        self.out_every = ticks_per_output(self.rate_hz, cfg.output.wind_cov_hz,
                                          "output.wind_cov_hz", cfg.source)
        self.ext_every = ticks_per_output(self.rate_hz, cfg.output.external_wind_hz,
                                          "output.external_wind_hz", cfg.source)
        self.counters: Counter[str] = Counter()
        self.invalid_reasons: Counter[str] = Counter()
        self.request_results: dict[str, str] = {}
        self.streams = StreamRequests(
            self._stream_plan, self._send_interval_request, self.decoder.stats.received,
            self._requests_ready, ack_timeout_s=cfg.streams.ack_timeout_s,
            retries=cfg.streams.retries, retry_max_s=cfg.streams.retry_max_s, log=self.log,
            counters=self.counters, results=self.request_results)
        self.rejections = RejectionMonitor(self.log, cfg.logging.rejections_per_s,
                                           cfg.logging.rejection_warn_interval_s)
        self.latest = LatestEstimate()
        self.latency_ms: deque[float] = deque(maxlen=3000)
        """Local time (ms) from the last input's arrival to a valid WIND_COV going out."""
        self.failure: BaseException | None = None
        """The exception of the task that stopped the daemon, if one did."""
        self._stop: asyncio.Event | None = None
        self.started = time.monotonic()
        self.trim: Any = None  # a windd.service.trim.TrimController when enabled
        if cfg.bias_trim.enabled and model is not None:
            from windd.service.trim import TrimController

            self.trim = TrimController(self.estimator, cfg.bias_trim.params(),
                                       self.commands.trim_event)
        self.control: ControlServer | None = None
        if cfg.control_socket:
            path = cfg.resolve(cfg.control_socket)
            assert path is not None
            self.control = ControlServer(path, self.command, self.log)

    # ------------------------------------------------------------------ public seam
    def feed(self, frames: Iterable[Any], t_us: int) -> None:
        """Frames from the autopilot received at local monotonic time ``t_us`` (µs), as the
        autopilot link delivers them: pymavlink messages, or raw bytes parsed here as the
        link parses them (robust parsing; a parser error counted as ``parse_errors``).
        An exception of the input path propagates (on the live link it stops the daemon)."""
        msgs: list[Any] = []
        for fr in frames:
            if isinstance(fr, bytes | bytearray | memoryview):
                if self._parser is None:
                    self._parser = dialect().MAVLink(None)
                    self._parser.robust_parsing = True
                try:
                    msgs.extend(self._parser.parse_buffer(bytes(fr)) or [])
                except Exception:  # as the link: counted, never escapes
                    self.counters["parse_errors"] += 1
            else:
                msgs.append(fr)
        if msgs:
            self.inputs.messages(msgs, t_us)

    def tick(self, t: float, woke_s: float | None = None) -> None:
        """Run one estimator tick due at loop time ``t`` (s; monotonic, the ticker's clock)
        and send its outputs; ``woke_s``: when it actually ran (default ``t``)."""
        self.output.tick(t, t if woke_s is None else woke_s)

    def command(self, cmd: str) -> dict[str, Any]:
        """One operator command (control socket or MAVLink): ``{"ok", "text", ...}``
        (:mod:`windd.service.commands`)."""
        return self.commands.command(cmd)

    def start_requests(self, why: str) -> None:
        """Ask for every input stream afresh (vehicle found, reboot), when configured to."""
        if self.cfg.streams.request:
            self.streams.restart(why)

    # ------------------------------------------------------------------ link callbacks
    def _autopilot_messages(self, msgs: list[Any], t_us: int) -> None:
        """The link's callback: a failure in the input path stops the daemon (exit 70)
        rather than being logged by the event loop and repeated for every message."""
        try:
            self.inputs.messages(msgs, t_us)
        except Exception as exc:
            self.fail("autopilot_input", exc)

    def _requests_ready(self) -> bool:
        return (self.lock.locked is not None and self.autopilot.up
                and now_us() - self.autopilot.last_rx_us < LINK_ALIVE_US)

    def _stream_plan(self) -> list[tuple[str, int, float]]:
        return stream_plan(self.cfg.streams, self.vehicle.thrust.source, self.vehicle.rotors,
                           self.autopilot_type)

    def _send_interval_request(self, msg_id: int, interval_us: float, attempt: int) -> None:
        self.autopilot.send(interval_request(dialect(), self.identity.system_id or 1,
                                             self.target_component, msg_id, interval_us,
                                             attempt))

    def _debug_stall(self, seconds: float) -> None:
        """Test hook (debug.stall_on_sigusr2_s): block the event loop, as a hung loop would."""
        self.log.warning("debug_stall", seconds=seconds)
        time.sleep(seconds)

    def snapshot(self) -> dict[str, Any]:
        """Counters and timing figures as one JSON-friendly dict."""
        t = self.ticker
        lat = np.fromiter(self.latency_ms, float) if self.latency_ms else np.zeros(0)
        links = {self.autopilot.name: dict(self.autopilot.counters)}
        if self.signing is not None:
            links[self.autopilot.name]["signing"] = self.signing.counters()
        links.update({o.name: dict(o.counters) for o in self.outputs})
        return {
            "uptime_s": round(time.monotonic() - self.started, 1),
            "ticks": t.ticks, "missed_ticks": t.missed, "overruns": t.overruns,
            "missed_ticks_by_cause": dict(t.missed_by),
            "rephased": t.rephased,
            "jitter_p99_ms": round(t.jitter_ms(99), 3),
            "jitter_max_ms": round(t.max_lateness_s * 1e3, 3),
            "latency_p50_ms": round(float(np.percentile(lat, 50)), 3) if len(lat) else None,
            "latency_p99_ms": round(float(np.percentile(lat, 99)), 3) if len(lat) else None,
            "counters": dict(self.counters),
            "invalid_reasons": dict(self.invalid_reasons),
            "decoder": self.decoder.stats.as_dict(),
            "aligner": dict(self.aligner.dropped),
            "links": links,
            "system_id": self.identity.system_id,
            "requests": dict(self.request_results),
            "offset": self._offset_report(),
        }

    def _offset_report(self) -> dict[str, Any]:
        """The force offset in use: what was learnt in flight or trimmed (N, map frame),
        its 1-σ, whether the heading turned enough to learn, and the updates so far."""
        return {**self.estimator.offset_state().report(),
                "enabled": self.estimator.params.learns_offset}

    def status_text(self) -> str:
        e = self.latest.estimate
        if self.identity.system_id is None:
            return "waiting for the autopilot's HEARTBEAT"
        if e is None or not e.valid:
            return f"vehicle {self.identity.system_id}: no valid estimate"
        return (f"vehicle {self.identity.system_id}: wind {e.speed_h:.1f} m/s from "
                f"{e.dir_from_deg:.0f} deg, sigma {e.sigma_h:.2f} m/s")

    def _log_stalls(self) -> None:
        """One warning per late wake-up since the last report (logged here, not in the tick:
        a late tick must not be made later by its own log line)."""
        stalls = self.ticker.stalls
        while stalls:
            s = stalls.popleft()
            self.log.warning("late_tick", late_ms=round(s.late_s * 1e3, 1), skipped=s.skipped,
                             cause=s.cause, cpu_share=round(s.cpu_share, 2),
                             wait_share=None if math.isnan(s.wait_share)
                             else round(s.wait_share, 2),
                             gc_ms=round(s.gc_s * 1e3, 1),
                             uptime_s=round(s.at_s - self.started, 1))  # loop.time() is monotonic

    async def _report(self, stop: asyncio.Event) -> None:
        period = self.cfg.logging.counters_interval_s
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), period)
            if stop.is_set():
                return
            self._log_stalls()
            self.log.info("counters", **self.snapshot())
            self._warn_offset_at_bound()
            self.notifier.status(self.status_text())

    def _warn_offset_at_bound(self) -> None:
        """One warning each time the learnt force offset reaches its bound."""
        off = self.estimator.offset_state()
        if off.at_bound and not self.offset_at_bound:
            self.log.warning("offset_at_bound", b_n=[round(x, 3) for x in off.b],
                             bound_n=round(off.bound_n, 3), hint=AT_BOUND_HINT)
        self.offset_at_bound = off.at_bound

    async def _watch_rejections(self, stop: asyncio.Event) -> None:
        """Every CHECK_S: warn (rate-limited) when a kind of rejected frame spikes."""
        st = self.decoder.stats
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), CHECK_S)
            self.rejections.check(time.monotonic(), st.rejected, st.rejected_by_type,
                                  self.autopilot.counters, self.signing_rejected)

    # ------------------------------------------------------------------ lifecycle
    def _tasks(self, stop: asyncio.Event) -> list[tuple[str, Any]]:
        tasks: list[tuple[str, Any]] = [("autopilot_link", self.autopilot.run(stop))]
        tasks += [(f"{o.name}_link", o.run(stop)) for o in self.outputs]
        tasks += [("ticker", self.ticker.run()), ("heartbeats", self.output.heartbeats(stop)),
                  ("report", self._report(stop)), ("rejections", self._watch_rejections(stop)),
                  ("stream_requests", self.streams.run(stop))]
        if self.signing is not None:
            tasks.append(("signing_timestamp",
                          keep_saved(self.signing, stop, self.counters, self.log)))
        return tasks

    def fail(self, where: str, exc: BaseException) -> None:
        """A part of the daemon failed: log it with its traceback and stop (exit 70)."""
        if self.failure is None:
            self.failure = exc
            self.log.error("task_failed", task=where, error=repr(exc),
                           traceback="".join(traceback.format_exception(exc)))
        if self._stop is not None:
            self._stop.set()

    async def _guarded(self, name: str, coro: Any) -> None:
        try:
            await coro
        except asyncio.CancelledError:
            raise
        except Exception as exc:
            self.fail(name, exc)
            raise

    async def run(self, stop: asyncio.Event) -> int:
        """Run until ``stop`` is set; returns the exit code: 0, or 70 (EX_SOFTWARE) when a
        task failed (its traceback logged as ``task_failed``). A ``stop`` set before the
        daemon is ready returns 0 without READY."""
        self._stop = stop
        await asyncio.sleep(0)  # a SIGTERM that came during start-up has set stop by now
        if stop.is_set():
            self.log.info("stopped", during="start-up")
            return 0
        how, where, took_s = loaded_from()
        self.log.info("starting", vehicle=self.vehicle.name, rate_hz=self.rate_hz,
                      model=str(self.model_path) if self.model_path else None,
                      autopilot=str(self.autopilot.ep),
                      gcs=[str(o.ep) for o in self.outputs], dialect=how,
                      dialect_path=where, dialect_s=round(took_s, 3))
        if self.estimator.model is None:
            self.log.warning("no_model", hint="estimates stay invalid (NaN) until a model "
                             "is configured")
        # Everything loaded so far (numpy, scipy, the 2 MB dialect, the model) lives for the
        # whole run: keep it out of the cyclic GC, whose full pass over it takes ~25 ms
        # (> one 20 ms tick: a missed tick each time it runs).
        gc.collect()
        gc.freeze()
        stall = self.cfg.debug.stall_on_sigusr2_s
        if stall > 0:
            self.log.warning("debug_stall_hook", signal="SIGUSR2", seconds=stall)
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                asyncio.get_running_loop().add_signal_handler(
                    signal.SIGUSR2, self._debug_stall, stall)
        try:
            async with asyncio.TaskGroup() as tg:
                for name, coro in self._tasks(stop):
                    tg.create_task(self._guarded(name, coro), name=name)
                if self.control is not None:
                    try:
                        await self.control.start()
                    except OSError as exc:  # a convenience, never a failed start
                        self.log.warning("control_socket_unavailable",
                                         path=str(self.control.path), error=str(exc))
                        self.control = None
                self.notifier.ready(self.status_text())
                self.log.info("ready")
                await stop.wait()
                raise _Stopped
        except* _Stopped:
            pass
        except* Exception:  # logged by _guarded (task_failed)
            pass
        finally:
            self.notifier.stopping()
            self.autopilot.close()
            for o in self.outputs:
                o.close()
            if self.control is not None:
                self.control.close()
            self._log_stalls()
            self.log.info("stopped", **self.snapshot())
            self.notifier.close()
        return EX_SOFTWARE if self.failure is not None else 0


class _Stopped(Exception):
    """Raised in the task group's body once ``stop`` is set: the group cancels its tasks."""


def install_signal_handlers(stop: asyncio.Event) -> None:
    """SIGTERM and SIGINT only set ``stop``."""
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGTERM, signal.SIGINT):
        loop.add_signal_handler(sig, stop.set)


async def serve(cfg: DaemonConfig, stop: asyncio.Event | None = None,
                on_started: Any = None) -> int:
    """Build the daemon and run it until SIGTERM/SIGINT (or ``stop``).

    The loop's signal handlers go in once the daemon is built: building blocks (files, the
    model, the dialect), and until then the caller's handlers must be able to interrupt it
    (``windd run`` exits 0 on a SIGTERM during start-up)."""
    stop = stop or asyncio.Event()
    daemon = Daemon(cfg)
    with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
        install_signal_handlers(stop)
    if on_started is not None:
        on_started(daemon)
    return await daemon.run(stop)


__all__ = ["MAV_CMD_EXTERNAL_WIND_ESTIMATE", "Daemon", "serve"]
