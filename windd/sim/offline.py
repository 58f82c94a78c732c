"""Fly a scenario as fast as the machine allows and write what a GCS would have logged.

Outputs in ``out_dir``:

- ``flight.tlog`` — MAVProxy's format: per frame an 8-byte big-endian µs Unix timestamp
  then the raw MAVLink 2 frame; frames in the order the receiver got them, i.e. after the
  link faults, with the receive time (offline: a synthetic epoch + elapsed sim time);
- ``truth.csv`` — ``time_s,wind_n,...,vel_d`` at ``truth_hz`` in the autopilot's time
  since boot (seconds), the log's time base (so it restarts near 0 after a reboot fault,
  as the log's time_boot_ms does);
- ``companion_wind.csv`` — every WIND_COV / WIND the autopilot received (live mode);
- ``anemometer.csv`` — outdoor scenarios: ``time_s,wind_n,wind_e,wind_d`` per new sample;
- ``flight.csv`` and ``wind_nominal.csv`` — motion-capture lab scenarios (``Scenario.mocap``):
  the lab's mocap log in windd's CSV schema and the fan's set speed (windd/sim/mocap.py), in
  the same time base as truth.csv.

:class:`FlightRunner` is the engine shared with the live mode: it advances the vehicle
from event to event (stream due times, truth samples, fault switches), feeds the
autopilot's frames through the faulty link and records truth.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from windd.mavlink.dialect import encoder
from windd.mavlink.wind_messages import WindReport
from windd.sim.autopilot import MAV_CMD_SET_MESSAGE_INTERVAL, Autopilot
from windd.sim.csv_recorder import CsvRecorder
from windd.sim.faults import FaultConfig, FaultyLink
from windd.sim.mocap import MocapLog
from windd.sim.seeding import DEFAULT_CONTROLLER
from windd.sim.streams import ESC_STREAM, MSG_IDS, default_rates_hz

TRUTH_COLUMNS = (
    "time_s,wind_n,wind_e,wind_d,ar_n,ar_e,ar_d,fe_n,fe_e,fe_d,vel_n,vel_e,vel_d"
)
ANEMOMETER_COLUMNS = "time_s,wind_n,wind_e,wind_d"
COMPANION_COLUMNS = (
    "recv_unix_s,recv_boot_s,sysid,compid,msg,time_usec,wind_x,wind_y,wind_z,"
    "var_horiz,var_vert,wind_alt,horiz_accuracy,vert_accuracy"
)
DEFAULT_EPOCH_US = 1_767_225_600_000_000
"""Synthetic Unix time of the offline simulation start: 2026-01-01T00:00:00Z."""
COMPANION_COMPONENT = 191
NEVER_US = 2**62
"""A due time that never comes (µs)."""
DEFAULT_REQUESTS_HZ: dict[str, float] = {"HIGHRES_IMU": 100.0}
"""What the scripted companion asks for at start in offline mode (as windd would)."""


def make_vehicle(scenario: str, airframe: str, seed: int, flight: int = 0,
                 controller: str = DEFAULT_CONTROLLER,
                 accel_bias_m_s2: float | None = None) -> Any:
    """The physics helper's SimVehicle for ``scenario`` (imported late: heavy);
    ``accel_bias_m_s2`` as SimVehicle's."""
    from windd.sim.vehicle import SimVehicle

    return SimVehicle(scenario=scenario, airframe=airframe, seed=seed, flight=flight,
                      controller=controller, accel_bias_m_s2=accel_bias_m_s2)


def stream_name(name: str, flavour: str) -> str:
    """Canonical stream name; ``ESC`` means the flavour's ESC message."""
    name = name.upper()
    return ESC_STREAM[flavour] if name == "ESC" else name


_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Appends (Unix µs, frame) records in MAVProxy's .tlog format."""

    def __init__(self, path: Path) -> None:
        self._fh: IO[bytes] = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._buf: list[bytes] = []
        self.frames = 0

    def write(self, unix_us: int, frame: bytes) -> None:
        self._buf.append(_STAMP.pack(unix_us) + frame)
        self.frames += 1
        if len(self._buf) > 10000:
            self.flush()

    def flush(self) -> None:
        self._fh.write(b"".join(self._buf))
        self._buf.clear()
        self._fh.flush()

    def close(self) -> None:
        self.flush()
        self._fh.close()


class CompanionWindRecorder:
    """``companion_wind.csv``: every WIND_COV / WIND the autopilot received."""

    def __init__(self, path: Path, unix_time_us: Callable[[], int]) -> None:
        self._fh: IO[str] = open(path, "w", encoding="ascii")  # noqa: SIM115
        self._fh.write(COMPANION_COLUMNS + "\n")
        self._unix = unix_time_us
        self.count = 0

    def __call__(self, r: WindReport, recv_boot_us: int, sysid: int, compid: int) -> None:
        vals = (*r.wind_n, r.sigma_horiz, r.sigma_vert, r.wind_alt, r.horiz_accuracy,
                r.vert_accuracy)
        self._fh.write(
            f"{self._unix() / 1e6:.6f},{recv_boot_us / 1e6:.6f},{sysid},{compid},{r.kind},"
            f"{r.time_usec}," + ",".join(f"{v:.6g}" for v in vals) + "\n"
        )
        self._fh.flush()
        self.count += 1

    def close(self) -> None:
        self._fh.close()


@dataclass
class FlightSummary:
    """What a run produced."""

    out_dir: Path
    sim_seconds: float
    wall_seconds: float
    frames: int
    truth_rows: int
    anemometer_rows: int
    link: dict[str, int] = field(default_factory=dict)
    companion_wind: int = 0
    mocap_rows: int = 0

    @property
    def realtime_factor(self) -> float:
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else float("inf")


class FlightRunner:
    """Vehicle + autopilot + faulty link + recorders, advanced in elapsed sim time.

    ``unix_time_us`` is the receiver's clock for the tlog and SYSTEM_TIME; the default is
    the synthetic ``epoch_us`` + elapsed time (offline). Elapsed time (µs) starts at 0 and
    keeps running through reboots; the autopilot time is ``vehicle.time_us``.
    """

    def __init__(
        self,
        vehicle: Any,
        out_dir: Path,
        flavour: str = "ardupilot",
        faults: FaultConfig | None = None,
        seed: int = 0,
        truth_hz: float = 50.0,
        duration_s: float | None = None,
        epoch_us: int = DEFAULT_EPOCH_US,
        unix_time_us: Callable[[], int] | None = None,
        system_id: int = 1,
    ) -> None:
        self.vehicle = vehicle
        self.flavour = flavour
        self.faults = faults or FaultConfig()
        if self.faults.stop_stream is not None:  # fail before any file is opened
            name = stream_name(self.faults.stop_stream, flavour)
            if name not in default_rates_hz(flavour):
                raise KeyError(f"no stream {name!r} in the {flavour} flavour; have "
                               f"{sorted(default_rates_hz(flavour))}")
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.epoch_us = epoch_us
        self.unix_time_us = unix_time_us or (lambda: self.epoch_us + self.elapsed_us)
        self._boot_us = int(vehicle.time_us)
        self._elapsed_base = 0
        self.duration_us = round(
            1e6 * (duration_s if duration_s is not None else float(vehicle.duration_s))
        )
        self.tlog = TlogWriter(self.out_dir / "flight.tlog")
        self.truth = CsvRecorder(self.out_dir / "truth.csv", TRUTH_COLUMNS)
        self.anemometer: CsvRecorder | None = None
        self._last_anemo_us: int | None = None
        self.companion = CompanionWindRecorder(
            self.out_dir / "companion_wind.csv", self.unix_time_us
        )
        self.autopilot = Autopilot(vehicle, flavour, system_id=system_id,
                                   unix_time_us=self.unix_time_us, on_wind=self.companion)
        self.link = FaultyLink(self.faults, seed=seed + 7919)
        self.truth_interval_us = max(1, round(1e6 / truth_hz))
        self._next_truth_us = self._boot_us
        self.mocap: MocapLog | None = None
        self._next_mocap_us = NEVER_US
        if getattr(getattr(vehicle, "scenario", None), "mocap", False):
            self.mocap = MocapLog(vehicle, self.out_dir)
            self._next_mocap_us = self._boot_us
        self._fault_events = sorted(self.faults.event_times_us())
        self._wall0 = time.perf_counter()

    # ------------------------------------------------------------------ time
    @property
    def elapsed_us(self) -> int:
        """Simulated µs since the start, monotonic across reboots."""
        return self._elapsed_base + int(self.vehicle.time_us) - self._boot_us

    def _to_boot(self, elapsed_us: int) -> int:
        return elapsed_us - self._elapsed_base + self._boot_us

    @property
    def done(self) -> bool:
        return bool(self.vehicle.done) or self.elapsed_us >= self.duration_us

    # ------------------------------------------------------------------ engine
    def _apply_faults(self) -> None:
        c = self.faults
        now = self.elapsed_us
        while self._fault_events and self._fault_events[0] <= now:
            t = self._fault_events.pop(0)
            if c.reboot_at_s is not None and t == round(c.reboot_at_s * 1e6):
                self._elapsed_base = self.elapsed_us
                self.autopilot.reboot()
                self._boot_us = int(self.vehicle.time_us)
                self._next_truth_us = self._boot_us
                if self.mocap is not None:
                    self._next_mocap_us = self._boot_us
            if c.stop_stream is not None:
                name = stream_name(c.stop_stream, self.flavour)
                if c.stop_at_s is not None and t == round(c.stop_at_s * 1e6):
                    self.autopilot.set_stream_stopped(name, True)
                if c.resume_at_s is not None and t == round(c.resume_at_s * 1e6):
                    self.autopilot.set_stream_stopped(name, False)

    def _record_truth(self) -> None:
        v = self.vehicle
        tr = v.truth()
        t = int(v.time_us)
        self.truth.add((t / 1e6, *tr.wind_n, *tr.ar_n, *tr.fe_n, *tr.vel_n))
        anemo = v.anemometer()
        if anemo is not None and anemo.time_us != self._last_anemo_us:
            if self.anemometer is None:
                self.anemometer = CsvRecorder(self.out_dir / "anemometer.csv",
                                              ANEMOMETER_COLUMNS)
            self._last_anemo_us = anemo.time_us
            self.anemometer.add((anemo.time_us / 1e6, *anemo.wind_n))

    def run_until(self, elapsed_target_us: int) -> None:
        """Advance the simulation to ``elapsed_target_us`` (or the end), emitting frames."""
        ap = self.autopilot
        streams = ap.streams
        v = self.vehicle
        send = self.link.send
        target = min(elapsed_target_us, self.duration_us)
        events = self._fault_events
        while not v.done:
            base = self._elapsed_base - self._boot_us  # elapsed = autopilot time + base
            t_target = target - base
            t = min(streams.next_due_us(), self._next_truth_us, self._next_mocap_us)
            if events:
                t = min(t, events[0] - base)
            if t > t_target:
                if v.time_us < t_target:
                    v.advance_to(t_target)
                break
            v.advance_to(t)
            now = v.time_us
            el = now + base
            if events and events[0] <= el:
                self._apply_faults()
                continue  # a reboot changes the time base: re-plan from the top
            if now >= self._next_truth_us:
                self._record_truth()
                self._next_truth_us += self.truth_interval_us
                if self._next_truth_us <= now:
                    self._next_truth_us = now + self.truth_interval_us
            if self.mocap is not None and now >= self._next_mocap_us:
                self.mocap.record()
                self._next_mocap_us += self.mocap.interval_us
                if self._next_mocap_us <= now:
                    self._next_mocap_us = now + self.mocap.interval_us
            for f in ap.emit_due():
                send(f, el)

    def next_event_elapsed_us(self) -> int:
        """Elapsed µs of the next thing to happen: a stream due, truth, fault or delivery."""
        t = min(self.autopilot.next_due_us(), self._next_truth_us, self._next_mocap_us)
        el = t - self._boot_us + self._elapsed_base
        if self._fault_events:
            el = min(el, self._fault_events[0])
        d = self.link.next_delivery_us()
        return el if d is None else min(el, d)

    def deliver(self, elapsed_us: int) -> list[bytes]:
        """Frames that reach the receiver by ``elapsed_us``; they are also logged."""
        out = []
        ready = self.link.pop_ready(elapsed_us)
        if not ready:
            return out
        shift = self.unix_time_us() - self.elapsed_us  # receive clock − elapsed time
        write = self.tlog.write
        for t, frame in ready:
            write(shift + t, frame)
            out.append(frame)
        return out

    def receive(self, msg: Any, frame: bytes | None = None) -> None:
        """A message from the companion: logged, answered through the link."""
        if not self.link.incoming_allowed(self.elapsed_us):
            return
        if frame is not None:
            self.tlog.write(self.unix_time_us(), frame)
        el = self.elapsed_us
        for reply in self.autopilot.handle(msg):
            self.link.send(reply, el)

    def summary(self) -> FlightSummary:
        return FlightSummary(
            self.out_dir, self.elapsed_us / 1e6, time.perf_counter() - self._wall0,
            self.tlog.frames, self.truth.rows,
            self.anemometer.rows if self.anemometer else 0, self.link.stats(),
            self.companion.count, self.mocap.flight.rows if self.mocap else 0,
        )

    def close(self) -> FlightSummary:
        """Flush and close every output file; returns the summary."""
        s = self.summary()
        self.tlog.close()
        self.truth.close()
        if self.anemometer is not None:
            self.anemometer.close()
        if self.mocap is not None:
            self.mocap.close()
        self.companion.close()
        return s


class ScriptedCompanion:
    """The offline stand-in for windd: sends SET_MESSAGE_INTERVAL requests at start."""

    def __init__(self, flavour: str, requests_hz: dict[str, float], system_id: int = 1
                 ) -> None:
        self.mav = encoder(system_id, COMPANION_COMPONENT)
        self.flavour = flavour
        self.requests_hz = {stream_name(k, flavour): v for k, v in requests_hz.items()}
        for name in self.requests_hz:
            if name not in MSG_IDS:
                raise KeyError(f"unknown stream {name!r}; have {sorted(MSG_IDS)}")

    def messages(self) -> list[tuple[Any, bytes]]:
        """(message, frame) pairs: one COMMAND_LONG per requested stream."""
        out = []
        mod = self.mav
        for name, hz in self.requests_hz.items():
            interval = -1.0 if hz <= 0 else 1e6 / hz
            msg = mod.command_long_encode(1, 1, MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                          float(MSG_IDS[name]), interval, 0, 0, 0, 0, 0)
            frame = msg.pack(mod)
            mod.seq = (mod.seq + 1) & 0xFF
            # re-decode so the autopilot sees exactly what went on the wire
            decoded = mod.decode(bytearray(frame))
            out.append((decoded, frame))
        return out


def run_offline(
    scenario: str,
    out_dir: Path | str,
    *,
    seed: int = 0,
    flavour: str = "ardupilot",
    airframe: str = "m300",
    flight: int = 0,
    controller: str = DEFAULT_CONTROLLER,
    faults: FaultConfig | None = None,
    requests_hz: dict[str, float] | None = None,
    truth_hz: float = 50.0,
    duration_s: float | None = None,
    vehicle: Any = None,
    epoch_us: int = DEFAULT_EPOCH_US,
) -> FlightSummary:
    """Fly ``scenario`` to its end (or ``duration_s``) without pacing; write the outputs.

    ``vehicle`` overrides the SimVehicle (tests); ``requests_hz`` are the companion's
    SET_MESSAGE_INTERVAL requests at start (default: HIGHRES_IMU at 100 Hz).
    """
    companion = ScriptedCompanion(
        flavour, DEFAULT_REQUESTS_HZ if requests_hz is None else requests_hz
    )
    if vehicle is None:
        vehicle = make_vehicle(scenario, airframe, seed, flight, controller)
    runner = FlightRunner(vehicle, Path(out_dir), flavour, faults, seed, truth_hz,
                          duration_s, epoch_us)
    for msg, frame in companion.messages():
        runner.receive(msg, frame)
    chunk_us = 1_000_000
    while not runner.done:
        runner.run_until(runner.elapsed_us + chunk_us)
        runner.deliver(runner.elapsed_us)
    # frames still in flight (latency) at the end are delivered as if the log ran on
    runner.deliver(2**62)
    return runner.close()
