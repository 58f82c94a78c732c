"""The daemon's configuration (``windd run --config FILE``): frozen dataclasses from YAML.

Loaded with :mod:`windd.schema`, so an unknown key, a wrong type or an out-of-range value is
refused with the key's full path (exit 78). Paths (``vehicle``, ``model``) are relative to the
config file. ``configs/windd.example.yaml`` documents every key.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from windd.config import load_file
from windd.core.alignment import AlignerParams
from windd.schema import ConfigError, load
from windd.service.endpoint_url import AUTOPILOT_KINDS, GCS_KINDS, EndpointUrl, parse_url

_ALIGNER = AlignerParams()
"""The core's default maximum ages: the ``max_age`` section's defaults."""


@dataclass(frozen=True)
class SigningConfig:
    """MAVLink 2 signing on the autopilot link (:mod:`windd.service.signing`)."""

    key_file: str = field(metadata={"doc": "a path to the key file (mode 0600)"})
    allow_unsigned: bool = False
    """Accept unsigned incoming frames too (migration only; default: reject them)."""
    timestamp_file: str | None = field(default=None, metadata={
        "doc": "a path for the persisted signing timestamp"})
    """Default: $STATE_DIRECTORY/signing.timestamp (systemd), else KEY_FILE.timestamp."""
    link_id: int = field(default=0, metadata={"min": 0, "max": 255})


@dataclass(frozen=True)
class AutopilotConfig:
    """The autopilot link and the vehicle's identity."""

    url: str = field(metadata={"doc": "an endpoint URL: /dev/DEVICE[,BAUD], udpin:HOST:PORT, "
                                      "udpout:HOST:PORT or tcp:HOST:PORT"})
    baud: int = field(default=921600, metadata={"min": 1200, "max": 12_000_000})
    system_id: int | None = field(default=None, metadata={"min": 1, "max": 255})
    """The vehicle's MAVLink system id; None = learned from its first HEARTBEAT."""
    component_id: int | None = field(default=None, metadata={"min": 1, "max": 255})
    """The autopilot's component id (target of commands); None = learned (usually 1)."""
    reconnect_min_s: float = field(default=0.5, metadata={"gt": 0, "max": 60})
    reconnect_max_s: float = field(default=10.0, metadata={"gt": 0, "max": 600})
    silence_timeout_s: float = field(default=5.0, metadata={"gt": 0, "max": 600})
    """No message for this long ⇒ the link is reported down (and reopened for tcp/serial)."""
    signing: SigningConfig | None = None

    def endpoint(self) -> EndpointUrl:
        ep = parse_url(self.url, AUTOPILOT_KINDS)
        if ep.kind == "serial" and ep.baud is None:
            ep = dataclasses.replace(ep, baud=self.baud)
        return ep

    def validate(self, path: str) -> None:
        try:
            self.endpoint()
        except ValueError as exc:
            raise ConfigError(f"{path}.url" if path else "url", str(exc), self.url) from None
        if self.reconnect_max_s < self.reconnect_min_s:
            raise ConfigError(f"{path}.reconnect_max_s", "a number >= reconnect_min_s",
                              self.reconnect_max_s)


@dataclass(frozen=True)
class StreamsConfig:
    """Input rates requested with MAV_CMD_SET_MESSAGE_INTERVAL (Hz; 0 = do not ask)."""

    request: bool = True
    attitude_hz: float = field(default=50.0, metadata={"min": 0, "max": 1000})
    imu_hz: float = field(default=100.0, metadata={"min": 0, "max": 1000})
    position_hz: float = field(default=30.0, metadata={"min": 0, "max": 1000})
    thrust_hz: float = field(default=50.0, metadata={"min": 0, "max": 1000})
    ack_timeout_s: float = field(default=1.0, metadata={"gt": 0, "max": 30})
    """How long the first request of a stream waits for its COMMAND_ACK (s)."""
    retries: int = field(default=3, metadata={"min": 0, "max": 100})
    """Unanswered rate requests for a stream that flows already are repeated this often; a
    stream that does not arrive is asked for until it does."""
    retry_max_s: float = field(default=0.5, metadata={"gt": 0, "max": 60})
    """Longest back-off (s) between requests for a stream that does not arrive and got no
    answer (windd/service/stream_requests.py)."""


@dataclass(frozen=True)
class MaxAgeConfig:
    """Oldest an input may be at a tick (ms) before the estimate turns invalid; defaults
    those of :class:`~windd.core.alignment.AlignerParams`."""

    attitude_ms: float = field(default=_ALIGNER.max_age_attitude_us / 1000,
                               metadata={"gt": 0, "max": 60000})
    imu_ms: float = field(default=_ALIGNER.max_age_imu_us / 1000,
                          metadata={"gt": 0, "max": 60000})
    velocity_ms: float = field(default=_ALIGNER.max_age_velocity_us / 1000,
                               metadata={"gt": 0, "max": 60000})
    thrust_ms: float = field(default=_ALIGNER.max_age_thrust_us / 1000,
                             metadata={"gt": 0, "max": 60000})

    def aligner_params(self) -> AlignerParams:
        return AlignerParams(
            max_age_attitude_us=round(self.attitude_ms * 1000),
            max_age_imu_us=round(self.imu_ms * 1000),
            max_age_velocity_us=round(self.velocity_ms * 1000),
            max_age_thrust_us=round(self.thrust_ms * 1000),
        )


@dataclass(frozen=True)
class OutputConfig:
    """What the daemon sends, and how often."""

    wind_cov_hz: float = field(default=10.0, metadata={"gt": 0, "max": 1000})
    """WIND_COV rate to the autopilot and every GCS output; it must divide the vehicle's tick
    rate (50 Hz: 50, 25, 10, 5, 1, ...), anything else is refused."""
    to_autopilot: bool = True
    wind: bool = False
    """Also send ArduPilot's WIND (id 168, direction *from*) with every valid WIND_COV."""
    external_wind_estimate: bool = False
    """Send MAV_CMD_EXTERNAL_WIND_ESTIMATE to the autopilot (its EKF may use it)."""
    external_wind_hz: float = field(default=1.0, metadata={"gt": 0, "max": 50})
    """MAV_CMD_EXTERNAL_WIND_ESTIMATE rate; it must divide the tick rate as well."""
    heartbeat_hz: float = field(default=1.0, metadata={"gt": 0, "max": 10})


@dataclass(frozen=True)
class DebugConfig:
    """Test hooks, off by default. Never enable them on a vehicle."""

    stall_on_sigusr2_s: float = field(default=0.0, metadata={"min": 0, "max": 600})
    """> 0: SIGUSR2 blocks the event loop for this many seconds (to test that a stalled
    loop stops the systemd watchdog pings); 0 = SIGUSR2 is not handled."""


@dataclass(frozen=True)
class BiasTrimConfig:
    """Online trim of the force offset during operator-marked hovers — still air, or a
    turn of ``rotation_min_deg`` in any steady wind (:mod:`windd.service.trim`). Off by
    default."""

    enabled: bool = False
    min_duration_s: float = field(default=10.0, metadata={"min": 2, "max": 600})
    """Shortest marked hover used (after ``settle_s``)."""
    settle_s: float = field(default=3.0, metadata={"min": 0, "max": 60})
    max_speed_m_s: float = field(default=0.3, metadata={"gt": 0, "max": 5})
    """Largest ground speed during the hover."""
    max_force_sd_n: float = field(default=0.5, metadata={"gt": 0, "max": 10})
    """Largest SD of the observer force per axis (gusts: not still air)."""
    bound_n: tuple[float, float, float] | None = field(default=None,
                                                        metadata={"gt": 0, "max": 50})
    """Largest |trim| per axis (x, y map frame; z) applied; beyond it: recalibrate. Unset:
    five SDs of the vehicle file's offset prior, at least (1.0, 1.0, 2.5) N
    (:meth:`windd.core.trim.TrimParams.bounds`)."""
    rotation_min_deg: float = field(default=330.0, metadata={"min": 90, "max": 3600})
    """Heading turned within a mark from which it is a rotation trim (any steady wind)."""
    rotation_min_s: float = field(default=20.0, metadata={"min": 5, "max": 600})
    """Shortest rotation trim (after ``settle_s``)."""
    command: int = field(default=31010, metadata={"min": 0, "max": 65535})
    """The MAV_CMD (COMMAND_LONG to component 191) that marks: param1 1 = start,
    0 = finish, -1 = revert. Default MAV_CMD_USER_1."""

    def params(self):  # -> TrimParams
        from windd.core.trim import TrimParams

        return TrimParams(self.min_duration_s, self.max_speed_m_s, self.max_force_sd_n,
                          self.bound_n, self.settle_s, self.rotation_min_deg,
                          self.rotation_min_s)


@dataclass(frozen=True)
class LoggingConfig:
    """structlog output: JSON lines off a terminal, readable console on one (``auto``)."""

    level: Literal["debug", "info", "warning", "error"] = field(
        default="info", metadata={"doc": "one of debug, info, warning, error"})
    format: Literal["auto", "json", "console"] = field(
        default="auto", metadata={"doc": "one of auto, json, console"})
    counters_interval_s: float = field(default=10.0, metadata={"gt": 0, "max": 86400})
    rejections_per_s: float = field(default=5.0, metadata={"gt": 0, "max": 100000})
    """A kind of rejected frame at this rate or more (frames/s) is warned about at once."""
    rejection_warn_interval_s: float = field(default=30.0, metadata={"gt": 0, "max": 86400})
    """At most one such warning per kind in this many seconds."""


@dataclass(frozen=True)
class DaemonConfig:
    """Everything ``windd run`` needs."""

    vehicle: str = field(metadata={"doc": "a path to the vehicle file"})
    autopilot: AutopilotConfig
    model: str | None = field(default=None, metadata={"doc": "a path to a model file"})
    gcs: tuple[str, ...] = field(default=(), metadata={"len_max": 32})
    streams: StreamsConfig = field(default_factory=StreamsConfig)
    max_age: MaxAgeConfig = field(default_factory=MaxAgeConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    logging: LoggingConfig = field(default_factory=LoggingConfig)
    debug: DebugConfig = field(default_factory=DebugConfig)
    bias_trim: BiasTrimConfig = field(default_factory=BiasTrimConfig)
    control_socket: str | None = field(default=None, metadata={
        "doc": "a path for the local control socket"})
    """Unix socket for ``windd trim`` / ``windd status`` (mode 0600); none = no socket."""
    source: str = field(default="", metadata={"internal": True})

    def gcs_endpoints(self) -> tuple[EndpointUrl, ...]:
        return tuple(parse_url(u, GCS_KINDS) for u in self.gcs)

    def validate(self, path: str) -> None:
        for i, url in enumerate(self.gcs):
            try:
                parse_url(url, GCS_KINDS)
            except ValueError as exc:
                raise ConfigError(f"gcs[{i}]", str(exc), url) from None

    def resolve(self, p: str | None) -> Path | None:
        """A path from the file, relative to the file's folder."""
        if p is None:
            return None
        q = Path(p).expanduser()
        return q if q.is_absolute() or not self.source else Path(self.source).parent / q

    def with_overrides(self, *, autopilot: str | None = None, gcs: list[str] | None = None,
                       vehicle: str | None = None, model: str | None = None) -> DaemonConfig:
        """Command-line overrides (paths as given, i.e. relative to the working directory)."""
        cfg = self
        if autopilot is not None:
            ap = dataclasses.replace(cfg.autopilot, url=autopilot)
            _check(lambda: ap.validate("autopilot"))
            cfg = dataclasses.replace(cfg, autopilot=ap)
        if gcs:
            cfg = dataclasses.replace(cfg, gcs=tuple(gcs))
            _check(lambda: cfg.validate(""))
        if vehicle is not None:
            cfg = dataclasses.replace(cfg, vehicle=str(Path(vehicle).resolve()))
        if model is not None:
            cfg = dataclasses.replace(cfg, model=str(Path(model).resolve()))
        return cfg


def _check(fn: object) -> None:
    fn()  # type: ignore[operator]


def ticks_per_output(rate_hz: float, out_hz: float, key: str, source: str = "") -> int:
    """Ticks between two outputs at ``out_hz`` on a ``rate_hz`` ticker; an output rate that
    does not divide the tick rate is refused (:class:`ConfigError` naming ``key``) rather
    than rounded to another rate."""
    n = rate_hz / out_hz
    k = round(n)
    if k < 1 or abs(n - k) > 1e-9 * n:
        ok = ", ".join(f"{rate_hz / d:g}" for d in (1, 2, 5, 10) if rate_hz / d >= 0.1)
        raise ConfigError(key, f"a rate that divides the vehicle's tick rate {rate_hz:g} Hz "
                               f"({ok}, ... Hz)", out_hz, source)
    return k


def load_daemon_config(path: str | Path) -> DaemonConfig:
    """Load and validate a daemon config file (:class:`ConfigError` naming the key)."""
    return load_file(DaemonConfig, path)


def config_from_args(autopilot: str, vehicle: str, gcs: list[str] | None = None,
                     model: str | None = None) -> DaemonConfig:
    """A config from command-line flags alone (no file)."""
    data: dict[str, object] = {"vehicle": vehicle, "autopilot": {"url": autopilot}}
    if gcs:
        data["gcs"] = list(gcs)
    if model:
        data["model"] = model
    return load(DaemonConfig, data)
