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
"""

from __future__ import annotations

import asyncio
import contextlib
import gc
import math
import os
import signal
import time
import traceback
from collections import Counter, deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from windd.config import VehicleConfig, load_vehicle
from windd.core.alignment import TickAligner
from windd.core.estimator import Estimate, EstimateFlag, WindEstimator
from windd.core.telemetry import SampleFlag
from windd.mavlink.decode import TIME_AHEAD_START_US, TIME_AHEAD_US, MavlinkDecoder
from windd.mavlink.dialect import MAV_CMD_EXTERNAL_WIND_ESTIMATE, dialect, loaded_from
from windd.mavlink.wind_messages import encode_external_wind_estimate, encode_wind, encode_wind_cov
from windd.model_file import load_model
from windd.schema import ConfigError
from windd.service.clock import AutopilotClock
from windd.service.config import DaemonConfig, ticks_per_output
from windd.service.control import ControlServer
from windd.service.links import (
    COMPANION_COMPONENT,
    Identity,
    PymavlinkLink,
    TcpServerOutput,
    now_us,
)
from windd.service.logsetup import get_logger
from windd.service.rejections import CHECK_S, RejectionMonitor
from windd.service.sdnotify import Notifier
from windd.service.signing import SAVE_INTERVAL_S, Signing, load_key
from windd.service.stream_requests import StreamRequests
from windd.service.ticker import PhaseLock, Ticker
from windd.service.vehicle_lock import VehicleLock

MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_MESSAGE = 512
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
MAV_AUTOPILOT_PX4 = 12
EX_SOFTWARE = 70
MSG_ID = {"ATTITUDE": 30, "LOCAL_POSITION_NED": 32, "SERVO_OUTPUT_RAW": 36,
          "HIGHRES_IMU": 105, "ESC_STATUS": 291, "ESC_TELEMETRY_1_TO_4": 11030,
          "ESC_TELEMETRY_5_TO_8": 11031, "ESC_TELEMETRY_9_TO_12": 11032}
NAN3 = (math.nan, math.nan, math.nan)
TIME_JUMP_CONFIRM = 3
"""Agreeing messages (at least; of two streams, over decode.REBOOT_CONFIRM_US, none of the
old time base between them) that make a step back a new time base (a reboot)."""
UINT64_MAX = (1 << 64) - 1
LINK_ALIVE_US = 2_000_000
"""Stream requests are sent only while the autopilot link delivered something this
recently (µs): a silent link cannot tell which stream is missing."""
_WARMING_UP, _RESET = int(EstimateFlag.WARMING_UP), int(EstimateFlag.RESET)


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
        self.signing_rejected: Counter[tuple[int, str]] = Counter()
        """Frames refused by signing, per (sending system id, "bad signature"|"unsigned")."""
        self.notifier = notifier or Notifier()
        ap = cfg.autopilot
        self.signing = self._signing()
        self.autopilot = PymavlinkLink(
            "autopilot", ap.endpoint(), self.identity, self.log, self._autopilot_messages,
            ap.reconnect_min_s, ap.reconnect_max_s, ap.silence_timeout_s,
            signing=self.signing, on_up=self._autopilot_up)
        self.outputs: list[Any] = []
        for i, ep in enumerate(cfg.gcs_endpoints()):
            name = f"gcs{i}"
            if ep.kind == "tcpin":
                self.outputs.append(TcpServerOutput(name, ep, self.identity, self.log))
            else:
                self.outputs.append(PymavlinkLink(name, ep, self.identity, self.log, None))
        self.ticker = Ticker(self.rate_hz, self._tick)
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
        self.alt_m = math.nan
        self._last_input_us: int | None = None
        self._last_stamp: int | None = None
        self._reboots_seen = 0
        self.failure: BaseException | None = None
        """The exception of the task that stopped the daemon, if one did."""
        self._stop: asyncio.Event | None = None
        self._last_wd = 0.0
        self._state = "none"
        """"valid", "warming_up" (stepping on fresh inputs), "invalid": logged on change."""
        self.started = time.monotonic()
        self.trim: Any = None  # a windd.service.trim.TrimController when enabled
        if cfg.bias_trim.enabled and model is not None:
            from windd.service.trim import TrimController

            self.trim = TrimController(self.estimator, cfg.bias_trim.params(),
                                       self._trim_event)
        self.control: ControlServer | None = None
        if cfg.control_socket:
            path = cfg.resolve(cfg.control_socket)
            assert path is not None
            self.control = ControlServer(path, self.command, self.log)

    def _signing(self) -> Signing | None:
        sc = self.cfg.autopilot.signing
        if sc is None:
            return None
        key_path = self.cfg.resolve(sc.key_file)
        assert key_path is not None
        try:
            key = load_key(key_path)
        except ConfigError as exc:  # name the config key and file as well as the key file
            raise ConfigError("autopilot.signing.key_file", exc.expected, str(key_path),
                              self.cfg.source) from None
        if sc.timestamp_file:
            ts = self.cfg.resolve(sc.timestamp_file)
        elif os.environ.get("STATE_DIRECTORY"):
            ts = Path(os.environ["STATE_DIRECTORY"].split(":")[0]) / "signing.timestamp"
        else:
            ts = key_path.with_name(key_path.name + ".timestamp")
        assert ts is not None
        return Signing(key, ts, sc.allow_unsigned, sc.link_id)

    async def _save_signing(self, stop: asyncio.Event) -> None:
        assert self.signing is not None
        while not stop.is_set():
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), SAVE_INTERVAL_S)
            try:
                self.signing.save()
            except OSError as exc:
                self.counters["signing_save_errors"] += 1
                self.log.warning("signing_timestamp_not_saved", error=str(exc),
                                 file=str(self.signing.timestamp_file))

    # ------------------------------------------------------------------ inputs
    def _autopilot_messages(self, msgs: list[Any], t_us: int) -> None:
        """The link's callback: a failure in the input path stops the daemon (exit 70)
        rather than being logged by the event loop and repeated for every message."""
        try:
            self._on_autopilot(msgs, t_us)
        except Exception as exc:
            self.fail("autopilot_input", exc)

    def _on_autopilot(self, msgs: list[Any], t_us: int) -> None:
        dec, al, clock = self.decoder, self.aligner, self.clock
        got_input = False
        now_ap = clock.to_autopilot(t_us)
        dec.horizon_us = None if now_ap is None else now_ap + (
            TIME_AHEAD_US if clock.settled else TIME_AHEAD_START_US)
        dec.now_local_us = t_us
        for m in msgs:
            mtype = m.get_type()
            if mtype == "HEARTBEAT":
                self._heartbeat_in(m)
                continue
            if mtype == "COMMAND_ACK":
                self._ack_in(m)
                continue
            if mtype == "COMMAND_LONG":
                self._command_in(m)
                continue
            if mtype == "BAD_DATA" and self.signing is not None:
                self._signing_rejection(m)
            if self.identity.system_id is None:
                self.counters["rx_before_heartbeat"] += 1
                continue
            if mtype == "GLOBAL_POSITION_INT" and m.get_srcSystem() == self.identity.system_id:
                self.alt_m = m.alt / 1000.0
            inp = dec.decode(m)
            if dec.stats.reboots != self._reboots_seen:
                self._reboots_seen = dec.stats.reboots
                self._on_reboot()
            cs = dec.clock_sample
            if cs is not None:
                clock.observe(t_us, cs[1], cs[0])
            if inp is None:
                continue
            al.push(inp)
            got_input = True
        if got_input:
            self._last_input_us = t_us
            if self.ticker.start is not None:
                self.phase.arrival(t_us / 1e6, self.ticker.start)

    def _autopilot_up(self) -> None:
        """Link (re)opened: ask for a HEARTBEAT now rather than wait up to its 1 s period
        (a restarted daemon estimates sooner). Broadcast while the vehicle is unknown."""
        if self.identity.system_id is not None:
            return
        msg = dialect().MAVLink_command_long_message(0, 0, MAV_CMD_REQUEST_MESSAGE, 0, 0.0,
                                                    0, 0, 0, 0, 0, 0)
        self.autopilot.send(msg)
        self.counters["heartbeat_requests_sent"] += 1

    def _heartbeat_in(self, m: Any) -> None:
        sysid, compid = m.get_srcSystem(), m.get_srcComponent()
        verdict = self.lock.offer(sysid, compid, m.type, m.autopilot)
        if verdict == "same":
            self.autopilot.vehicle_heartbeat()
        elif verdict == "locked":
            lk = self.lock.locked
            assert lk is not None
            self.identity.learn(lk.system_id)
            self.decoder.system_id = lk.system_id
            self.decoder.component_id = lk.component_id
            self.target_component = lk.component_id
            self.autopilot_type = lk.autopilot
            self.autopilot.vehicle_heartbeat()
            self.log.info("vehicle_locked", system_id=lk.system_id, component_id=lk.component_id,
                          autopilot=lk.autopilot, mav_type=lk.mav_type, why=self.lock.why())
            self._start_requests("vehicle_found")
        elif verdict == "other":
            self.counters["other_vehicle_heartbeats"] += 1
            if self.lock.ignored.get(str(sysid)) == 1:
                self.log.warning("other_vehicle_ignored", system_id=sysid, component_id=compid,
                                 mav_type=m.type, autopilot=m.autopilot,
                                 serving=self.identity.system_id)

    def _signing_rejection(self, m: Any) -> None:
        """Count a frame the signing refused by its sender and why (BAD_DATA "Invalid
        signature": its header says the system id and whether it was signed)."""
        if getattr(m, "reason", "") != "Invalid signature":
            return
        data = bytes(m.data)
        if len(data) >= 10 and data[0] == 0xFD:
            sysid, why = data[5], "bad signature" if data[2] & 1 else "unsigned"
        elif len(data) >= 6 and data[0] == 0xFE:
            sysid, why = data[3], "unsigned"
        else:
            return
        self.signing_rejected[(sysid, why)] += 1

    def _on_reboot(self) -> None:
        self.counters["autopilot_reboots"] += 1
        self.clock.reset()
        self._last_stamp = None  # the one place the stamps may step back
        self.log.warning("autopilot_reboot", reboots=self.counters["autopilot_reboots"])
        self._start_requests("reboot")

    def _ack_in(self, m: Any) -> None:
        if m.command != MAV_CMD_SET_MESSAGE_INTERVAL:
            return
        lk = self.lock.locked
        if lk is None or m.get_srcSystem() != lk.system_id:
            return
        ts = getattr(m, "target_system", 0)
        if ts not in (0, self.identity.system_id):
            return
        self.streams.ack(int(m.result))

    # ------------------------------------------------------------------ requests
    def _stream_plan(self) -> list[tuple[str, int, float]]:
        s = self.cfg.streams
        plan = [("ATTITUDE", MSG_ID["ATTITUDE"], s.attitude_hz),
                ("HIGHRES_IMU", MSG_ID["HIGHRES_IMU"], s.imu_hz),
                ("LOCAL_POSITION_NED", MSG_ID["LOCAL_POSITION_NED"], s.position_hz)]
        src = self.vehicle.thrust.source
        if src == "rpm":
            if self.autopilot_type == MAV_AUTOPILOT_PX4:
                plan.append(("ESC_STATUS", MSG_ID["ESC_STATUS"], s.thrust_hz))
            else:
                groups = ("ESC_TELEMETRY_1_TO_4", "ESC_TELEMETRY_5_TO_8",
                          "ESC_TELEMETRY_9_TO_12")
                for g in groups[: (self.vehicle.rotors + 3) // 4]:
                    plan.append((g, MSG_ID[g], s.thrust_hz))
        elif src == "pwm":
            plan.append(("SERVO_OUTPUT_RAW", MSG_ID["SERVO_OUTPUT_RAW"], s.thrust_hz))
        return [p for p in plan if p[2] > 0]

    def _start_requests(self, why: str) -> None:
        if self.cfg.streams.request:
            self.streams.restart(why)

    def _requests_ready(self) -> bool:
        return (self.lock.locked is not None and self.autopilot.up
                and now_us() - self.autopilot.last_rx_us < LINK_ALIVE_US)

    def _send_interval_request(self, msg_id: int, interval_us: float, attempt: int) -> None:
        self.autopilot.send(dialect().MAVLink_command_long_message(
            self.identity.system_id or 1, self.target_component, MAV_CMD_SET_MESSAGE_INTERVAL,
            min(attempt, 255), float(msg_id), interval_us, 0, 0, 0, 0, 0))

    # ------------------------------------------------------------------ commands
    def command(self, cmd: str) -> dict[str, Any]:
        """One operator command (control socket or MAVLink): ``{"ok", "text", ...}``."""
        if cmd == "status":
            return {"ok": True, "text": self.status_text(),
                    "trim": self.trim.status() if self.trim else None,
                    **{k: v for k, v in self.snapshot().items()
                       if k in ("uptime_s", "ticks", "missed_ticks", "system_id")}}
        if cmd not in ("trim-start", "trim-finish", "trim-revert"):
            return {"ok": False, "text": f"unknown command {cmd!r}: status, trim-start, "
                    "trim-finish, trim-revert"}
        if self.trim is None:
            why = ("no model" if self.estimator.model is None
                   else "bias_trim.enabled is false in the config")
            return {"ok": False, "text": f"bias trim is off ({why})"}
        stamp = self.latest.stamp_us
        if cmd == "trim-revert":
            ok, text = self.trim.revert()
        elif stamp is None:
            ok, text = False, "no autopilot time yet (no telemetry)"
        elif cmd == "trim-start":
            ok, text = self.trim.start(stamp)
        else:
            ok, text = self.trim.finish(stamp)
        return {"ok": ok, "text": text, "trim": self.trim.status()}

    def _command_in(self, m: Any) -> None:
        """COMMAND_LONG from the autopilot link (a ground station's, routed by the autopilot):
        only the bias-trim command, only addressed to this companion."""
        if (m.command != self.cfg.bias_trim.command
                or m.target_component != COMPANION_COMPONENT
                or m.target_system not in (0, self.identity.system_id)):
            return
        self.counters["commands_received"] += 1
        p1 = float(m.param1)
        action = ({1: "trim-start", 0: "trim-finish", -1: "trim-revert"}.get(round(p1))
                  if math.isfinite(p1) else None)
        reply = (self.command(action) if action else
                 {"ok": False, "text": "param1: 1 = start, 0 = finish, -1 = revert"})
        mod = dialect()
        result = (mod.MAV_RESULT_ACCEPTED if reply["ok"] else
                  mod.MAV_RESULT_UNSUPPORTED if self.trim is None else mod.MAV_RESULT_DENIED)
        self.autopilot.send(mod.MAVLink_command_ack_message(
            m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        text = ("windd: " + reply["text"])[:50]
        self.autopilot.send(mod.MAVLink_statustext_message(
            mod.MAV_SEVERITY_INFO if reply["ok"] else mod.MAV_SEVERITY_WARNING, text.encode()))

    def _trim_event(self, event: str, fields: dict[str, Any]) -> None:
        refused = event == "bias_trim" and not fields.get("accepted", True)
        level = self.log.warning if refused or event.endswith("failed") else self.log.info
        level(event, **fields)
        if event == "bias_trim_applied":
            self.counters["bias_trims_applied"] += 1

    # ------------------------------------------------------------------ tick
    def _tick(self, deadline_s: float, woke_s: float) -> None:
        t_local = round(deadline_s * 1e6)
        stamp = self.clock.to_autopilot(t_local)
        if stamp is not None:
            last = self._last_stamp
            if last is not None and stamp <= last:  # the clock's offset grew: hold, not back
                stamp = last + 1
            self._last_stamp = stamp
        sample = self.aligner.tick(stamp if stamp is not None else 0)
        if stamp is None:
            est = Estimate(0, NAN3, NAN3, NAN3, math.nan, math.nan, EstimateFlag.INPUT_INVALID)
            self.invalid_reasons["NO_CLOCK"] += 1
        else:
            est = self.estimator.step(sample)
        self.latest.estimate, self.latest.stamp_us = est, stamp
        eflags = int(est.flags)  # int arithmetic: IntFlag operators cost µs each
        valid = est.valid
        state = "valid" if valid else ("warming_up" if eflags & _WARMING_UP else "invalid")
        if state != self._state:
            self._state = state
            self.log.info("estimate_state", state=state, flags=int(est.flags),
                          inputs=int(sample.flags), autopilot_time_us=stamp)
        c = self.counters
        if eflags & _RESET:
            c["estimator_resets"] += 1
        if valid:
            c["valid"] += 1
        else:
            c["invalid"] += 1
            if stamp is not None:
                self._count_reasons(sample.flags, est.flags)
        k = self.ticker.ticks
        if k % self.out_every == 0 and self.identity.system_id is not None:
            self._send_wind(est, stamp or 0)
            if self._last_input_us is not None and valid:
                self.latency_ms.append((now_us() - self._last_input_us) / 1e3)
        if (self.cfg.output.external_wind_estimate and valid
                and k % self.ext_every == 0 and self.identity.system_id is not None):
            self.autopilot.send(encode_external_wind_estimate(
                self.identity.system_id, self.target_component, est.wind_n,
                est.sigma_h, math.nan))
            c["external_wind_sent"] += 1
        wd = self.notifier.watchdog_s
        if wd is not None and woke_s - self._last_wd >= wd / 4:
            self._last_wd = woke_s
            self.notifier.watchdog()
        # Phase advice 1 s after start (ticks follow the bursts before the warm-up ends), then
        # every 5 s (the autopilot's clock drifts against ours).
        if (k % round(5 * self.rate_hz) == round(5 * self.rate_hz) - 1
                or k == round(self.rate_hz) - 1):
            shift = self.phase.advice()
            if shift:
                self.ticker.shift(shift)

    def _count_reasons(self, sflags: SampleFlag, eflags: EstimateFlag) -> None:
        r = self.invalid_reasons
        for f in SampleFlag:
            if f and sflags & f:
                r[f.name or str(int(f))] += 1
        for f in (EstimateFlag.NO_MODEL, EstimateFlag.WARMING_UP, EstimateFlag.IMPLAUSIBLE):
            if eflags & f:
                r[f.name or str(int(f))] += 1

    def _send_wind(self, est: Estimate, stamp: int) -> None:
        stamp = min(max(stamp, 0), UINT64_MAX)  # WIND_COV.time_usec is uint64
        if est.valid:
            msg = encode_wind_cov(stamp, est.wind_n, est.sigma_h, est.sigma_v, self.alt_m,
                                  est.sigma_h, est.sigma_v)
        else:
            msg = encode_wind_cov(stamp, NAN3, math.nan, math.nan, math.nan, 0.0, 0.0)
        wind = encode_wind(est.wind_n) if (self.cfg.output.wind and est.valid) else None
        if self.cfg.output.to_autopilot:
            self.autopilot.send(msg)
        for o in self.outputs:
            o.send(msg)
            if wind is not None:
                o.send(wind)
        self.counters["wind_cov_sent"] += 1

    # ------------------------------------------------------------------ periodic
    async def _heartbeats(self, stop: asyncio.Event) -> None:
        mod = dialect()
        period = 1.0 / self.cfg.output.heartbeat_hz
        provisional = self.autopilot.ep.kind == "udpout"
        while not stop.is_set():
            if self.identity.system_id is not None or provisional:
                hb = mod.MAVLink_heartbeat_message(MAV_TYPE_ONBOARD_CONTROLLER,
                                                   MAV_AUTOPILOT_INVALID, 0, 0,
                                                   MAV_STATE_ACTIVE, 3)
                self.autopilot.send(hb)
                if self.identity.system_id is not None:
                    for o in self.outputs:
                        o.send(hb)
                self.counters["heartbeats_sent"] += 1
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), period)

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
        st = self.estimator.offset_state()
        return {"b_n": [round(x, 4) for x in st.b],
                "sd_n": [round(math.sqrt(max(st.cov[0][0], 0.0)), 4),
                         round(math.sqrt(max(st.cov[1][1], 0.0)), 4)],
                "learning": st.learning, "updates": st.updates,
                "enabled": bool(self.estimator.params.offset is not None
                                and self.estimator.params.offset.enabled)}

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
            self.notifier.status(self.status_text())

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
        tasks += [("ticker", self.ticker.run()), ("heartbeats", self._heartbeats(stop)),
                  ("report", self._report(stop)), ("rejections", self._watch_rejections(stop)),
                  ("stream_requests", self.streams.run(stop))]
        if self.signing is not None:
            tasks.append(("signing_timestamp", self._save_signing(stop)))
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
        # whole run: keep it out of the cyclic GC, whose full pass over it took ~25 ms
        # (> one 20 ms tick: a missed tick each time it ran; found by tools/soak.py).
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
