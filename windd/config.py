"""Vehicle configuration: frozen dataclasses loaded from YAML (configs/vehicles/*.yaml).

Unknown keys, wrong types and out-of-range values are refused with the key's full path and
what was expected (:class:`windd.schema.ConfigError`; the CLI exits 78, EX_CONFIG). Paths in
the file (``model``) are relative to the file itself.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import yaml

from windd.core.dynamic_filter import FilterSchedule
from windd.core.estimator import EstimatorParams
from windd.core.modes import (
    FORM_CHOICES,
    FORM_OF_MODEL,
    HORIZONTAL_INPUTS,
    THRUST_KINDS,
    FormChoice,
    HorizontalInput,
    ThrustKind,
    one_of,
)
from windd.core.observer import G0
from windd.core.offset import OffsetParams, attitude_enters_force
from windd.core.thrust import DirectThrust, PwmThrust, RpmThrust, ThrustModel
from windd.mavlink.decode import InputLimits
from windd.schema import ConfigError, load

T = TypeVar("T")

_SCHEDULE = FilterSchedule()
"""The core's default dynamic-filter schedule: the vehicle file's defaults."""


def _core_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of the core dataclass ``cls``."""
    return cls.__dataclass_fields__[name].default  # type: ignore[attr-defined]


def _coeffs_doc() -> dict:
    return {"len_min": 1, "len_max": 6,
            "doc": "a list of 1 to 6 numbers (N), ascending powers c0, c1, c2, ..."}


@dataclass(frozen=True)
class RpmCurve:
    """Per-rotor thrust (N) = Σ c_k Ω^k with Ω = RPM / rpm_max (or RPM × omega_per_rpm)."""

    coefficients_n: tuple[float, ...] = field(metadata=_coeffs_doc())
    rpm_max: float | None = field(default=None, metadata={"gt": 0})
    omega_per_rpm: float | None = field(default=None, metadata={"gt": 0})

    def validate(self, path: str) -> None:
        if (self.rpm_max is None) == (self.omega_per_rpm is None):
            raise ConfigError(f"{path}.rpm_max", "exactly one of rpm_max or omega_per_rpm")

    @property
    def rpm_scale(self) -> float:
        """RPM that maps to Ω = 1."""
        return self.rpm_max if self.rpm_max is not None else 1.0 / self.omega_per_rpm  # type: ignore[operator]


@dataclass(frozen=True)
class PwmCurve:
    """Per-rotor thrust (N) = Σ c_k t^k, t = (PWM − pwm_min_us)/(pwm_max_us − pwm_min_us)."""

    coefficients_n: tuple[float, ...] = field(metadata=_coeffs_doc())
    pwm_min_us: float = field(default=1000.0, metadata={"min": 500, "max": 2500})
    pwm_max_us: float = field(default=2000.0, metadata={"min": 500, "max": 2500})

    def validate(self, path: str) -> None:
        if self.pwm_max_us <= self.pwm_min_us:
            raise ConfigError(f"{path}.pwm_max_us", f"a number > pwm_min_us ({self.pwm_min_us})",
                              self.pwm_max_us)


@dataclass(frozen=True)
class ThrustConfig:
    """Which thrust input the estimator uses, and the curves that turn it into newtons."""

    source: ThrustKind = field(metadata={"doc": one_of(THRUST_KINDS)})
    rpm: RpmCurve | None = None
    pwm: PwmCurve | None = None

    def validate(self, path: str) -> None:
        if self.source == "rpm" and self.rpm is None:
            raise ConfigError(f"{path}.rpm", "missing (expected the RPM thrust curve, since "
                              "source is rpm)")
        if self.source == "pwm" and self.pwm is None:
            raise ConfigError(f"{path}.pwm", "missing (expected the PWM thrust curve, since "
                              "source is pwm)")


@dataclass(frozen=True)
class ObserverConfig:
    """Observer gain K = diag(k_x, k_y, k_z), kg/s; per-axis time constant m/k.

    When ``gain_kg_s`` is not given, k = m / ``time_constant_s`` on every axis.
    """

    gain_kg_s: tuple[float, float, float] | None = field(default=None, metadata={"gt": 0})
    time_constant_s: float = field(default=0.5, metadata={"gt": 0, "max": 30})
    horizontal_input: HorizontalInput = field(
        default="thrust-free", metadata={"doc": one_of(HORIZONTAL_INPUTS)})
    """full: the horizontal force R (m a_imu + u_f e3), the paper's; thrust-free: without the
    body-z component, so thrust-model error does not tilt into it in dynamic flight. A model
    is calibrated with one of them and refuses the other. A vehicle file defaults to
    thrust-free; the core (:data:`windd.core.modes.DEFAULT_HORIZONTAL_INPUT`, for callers
    without a vehicle file and models that record none) to full."""


@dataclass(frozen=True)
class FilterConfig:
    """Tick rate, the dynamic filter's schedule, validity and lag handling."""

    rate_hz: float = field(default=1.0 / _core_default(EstimatorParams, "dt_s"),
                           metadata={"min": 1, "max": 1000})
    schedule_speed_m_s: tuple[float, ...] = field(
        default=_SCHEDULE.speeds_m_s, metadata={"len_min": 1, "len_max": 32, "min": 0})
    schedule_tau_s: tuple[float, ...] = field(
        default=_SCHEDULE.taus_s, metadata={"len_min": 1, "len_max": 32, "gt": 0})
    lag_matching: bool = _core_default(EstimatorParams, "lag_matching")
    form: FormChoice = field(default=FORM_OF_MODEL, metadata={"doc": one_of(FORM_CHOICES)})
    """``model``: the model's own form; else the form used whatever the model's."""
    warmup_s: float = field(default=_core_default(EstimatorParams, "warmup_s"),
                            metadata={"min": 0, "max": 600})
    max_gap_s: float = field(default=_core_default(EstimatorParams, "max_gap_s"),
                             metadata={"gt": 0, "max": 600})

    def validate(self, path: str) -> None:
        if len(self.schedule_speed_m_s) != len(self.schedule_tau_s):
            raise ConfigError(f"{path}.schedule_tau_s",
                              f"as many values as schedule_speed_m_s "
                              f"({len(self.schedule_speed_m_s)})", list(self.schedule_tau_s))
        if any(b <= a for a, b in zip(self.schedule_speed_m_s, self.schedule_speed_m_s[1:],
                                      strict=False)):
            raise ConfigError(f"{path}.schedule_speed_m_s", "strictly increasing speeds",
                              list(self.schedule_speed_m_s))


@dataclass(frozen=True)
class UncertaintyConfig:
    """What calibration cannot learn, for an honest σ.

    The observer's zero-airspeed force offset changes from flight to flight (accelerometer
    turn-on offset and temperature drift; thrust-curve drift with air density). A model
    learns its calibration flight's offset; ``accel_repeat_m_s2`` (m/s² per axis) and
    ``thrust_repeat`` (fraction of the hover thrust, default 0.005) and ``level_error_deg``
    say how much another flight's may differ. They widen σ where the map is steep (low
    airspeed) and are the in-flight offset filter's prior; they do not change the estimate.
    """

    accel_repeat_m_s2: float = field(default=0.04, metadata={"min": 0, "max": 5})
    """Default 0.04 ≈ 4 mg: an IMU whose repeatability nobody measured (a MEMS
    accelerometer without thermal calibration, flights some 15 K apart; 0.1–0.3 N on a 3 kg
    airframe, as measured on real ones). State it where it is known: ≈ 0.015 (1.5 mg) for a
    thermally calibrated, warmed-up IMU. Too wide a prior costs little, too tight a lot: on
    the simulator's flights, a file that says 4 mg of a 1.2–1.4 mg IMU moves the error by
    −11 … +4 % (+15–16 % at ≤ 3 m/s in a hover); one that says 1.5 mg of a 4 mg IMU adds up
    to +82 %, and σ then covers 0.43–0.48 of the errors at ±1σ instead of 0.68
    (tools/offset_prior_sweep.py, docs/accuracy.md)."""
    thrust_repeat: float = field(default=0.005, metadata={"min": 0, "max": 0.5})
    """Flight-to-flight repeatability of the thrust at a given rotor speed or command, as a
    share of the hover thrust (default 0.005: flights in the calibration's air). Thrust
    scales with air density, 1 % per 3 K or per 10 hPa, which windd does not measure: for
    flights on another day or at another site state 0.02–0.03, or trim the vertical offset
    in still air before the flight (docs/trim.md). It is the vertical offset's prior and so
    σ_v's offset share (0.005 on the simulator's 6.5 kg airframe: 0.32 N, 0.11 m/s)."""
    level_error_deg: float = field(default=0.2, metadata={"min": 0, "max": 5})
    """Flight-to-flight repeatability of the attitude estimate's level (deg): a tilt error
    θ puts m g sin θ (0.2° on a 6.5 kg vehicle: 0.22 N) into a horizontal force that
    contains the attitude estimate — the heading frame's ``full`` input, or acceleration
    derived from velocity — and nothing into the body frame's accelerometer force (the
    default), whose prior is ``accel_repeat_m_s2`` alone."""
    level_wander_deg: float = field(default=0.15, metadata={"min": 0, "max": 5})
    """SD of the level error's slow wander within a flight (deg); where the level error
    enters, as above."""
    level_wander_tau_s: float = field(default=30.0, metadata={"gt": 0, "max": 3600})
    """Its time constant (s)."""
    heading_repeat_deg: float = field(default=1.0, metadata={"min": 0, "max": 30})
    """Flight-to-flight repeatability of the heading estimate (deg; default 1.0, a
    calibrated compass away from steel and power lines — raise it where the compass is
    disturbed, lower it for a motion-capture or dual-antenna GNSS heading). The map learns
    its calibration flight's heading error as a direction bias; another flight's airflow is
    turned by the difference (√2 times this), a cross-flow error of the airspeed times that
    angle, which σ_h carries."""


@dataclass(frozen=True)
class OffsetLearningConfig:
    """The in-flight force-offset filter (:mod:`windd.core.offset`): learns the flight's
    body-fixed force offset from heading changes (turns, circles, a 360° yaw), in wind.
    On by default (it learns only while the heading turns, so a flight at one heading is
    estimated as without it); the prior is the ``uncertainty`` section's repeatability."""

    enabled: bool = True
    update_every_s: float = field(default=0.5, metadata={"gt": 0, "max": 10})
    wind_walk_m_s: float = field(default=0.15, metadata={"gt": 0, "max": 10})
    """How fast the wind may change, m/s per √s (turbulence: about σ·√(2/T))."""
    offset_walk_n: float = field(default=0.001, metadata={"min": 0, "max": 1})
    """How fast the offset may drift, N per √s."""
    bound_n: float | None = field(default=None, metadata={"gt": 0, "max": 50})
    """Largest offset per axis (N); unset: five SDs of the ``uncertainty`` prior, at least
    0.6 N (:attr:`windd.core.offset.OffsetParams.bound`)."""
    heading_window_s: float = field(default=60.0, metadata={"gt": 0, "max": 3600})
    min_heading_spread: float = field(default=0.5, metadata={"min": 0, "max": 1})
    """Heading spread 1 − |mean e^{iψ}| over the window from which the offset is learnt."""

    def params(self, prior_sd_n: tuple[float, float, float], level_sd_n: tuple[float, float],
               wander_sd_n: tuple[float, float], wander_tau_s: float) -> OffsetParams:
        return OffsetParams(self.enabled, self.update_every_s, self.wind_walk_m_s,
                            self.offset_walk_n, prior_sd_n[:2], level_sd_n=level_sd_n,
                            wander_sd_n=wander_sd_n, wander_tau_s=wander_tau_s,
                            prior_sd_z_n=prior_sd_n[2], bound_n=self.bound_n,
                            heading_window_s=self.heading_window_s,
                            min_heading_spread=self.min_heading_spread)


@dataclass(frozen=True)
class LimitsConfig:
    """Physical bounds: telemetry beyond them is refused as corrupt or spoofed, and a wind
    estimate beyond them is never valid.

    Inputs: ``accel_max_m_s2`` (|specific force|, m/s²: a multirotor's is thrust / mass plus
    aerodynamic force / mass, 1 g in hover and at most its thrust-to-weight ratio — 2 to 4 g
    for camera and survey airframes; raise it for a racer), ``accel_xy_max_m_s2`` (|body x|,
    |body y| and downward body-z specific force, m/s²: thrust pulls along −z, so these carry
    only drag and vibration), ``speed_max_m_s`` (|ground velocity|, m/s), ``rpm_margin``
    (rotor speed up to ``thrust.rpm.rpm_max`` × this is accepted), ``pwm_margin`` (PWM up to
    this share of the curve's range beyond ``pwm_min_us`` .. ``pwm_max_us``; 0 = output off is
    accepted too).
    Output: ``wind_h_max_m_s`` / ``wind_v_max_m_s`` (m/s), the largest horizontal speed and
    |vertical| wind a valid estimate may have.
    """

    accel_max_m_s2: float = field(default=50.0, metadata={"gt": 0, "max": 1000})
    accel_xy_max_m_s2: float = field(default=25.0, metadata={"gt": 0, "max": 1000})
    speed_max_m_s: float = field(default=30.0, metadata={"gt": 0, "max": 300})
    rpm_margin: float = field(default=1.25, metadata={"min": 1, "max": 10})
    pwm_margin: float = field(default=0.25, metadata={"min": 0, "max": 2})
    wind_h_max_m_s: float = field(default=_core_default(EstimatorParams, "wind_h_max_m_s"),
                                  metadata={"gt": 0, "max": 200})
    wind_v_max_m_s: float = field(default=_core_default(EstimatorParams, "wind_v_max_m_s"),
                                  metadata={"gt": 0, "max": 100})


@dataclass(frozen=True)
class VehicleConfig:
    """What windd knows of an airframe (what a user would know of a real drone)."""

    name: str = field(metadata={"doc": "a non-empty name for the airframe"})
    mass_kg: float = field(metadata={"gt": 0, "max": 1000})
    rotors: int = field(metadata={"min": 1, "max": 16})
    thrust: ThrustConfig
    observer: ObserverConfig = field(default_factory=ObserverConfig)
    filter: FilterConfig = field(default_factory=FilterConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    offset_learning: OffsetLearningConfig = field(default_factory=OffsetLearningConfig)
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    model: str | None = field(default=None, metadata={"doc": "a path to a model file"})
    source: str = field(default="", metadata={"internal": True})
    """The file it was loaded from (set by the loader, not a YAML key)."""

    def thrust_model(self) -> ThrustModel:
        """The core thrust model of the configured source."""
        t = self.thrust
        if t.source == "rpm":
            assert t.rpm is not None
            return RpmThrust(t.rpm.coefficients_n, t.rpm.rpm_scale)
        if t.source == "pwm":
            assert t.pwm is not None
            return PwmThrust(t.pwm.coefficients_n, t.pwm.pwm_min_us, t.pwm.pwm_max_us)
        return DirectThrust()

    @property
    def gains_kg_s(self) -> tuple[float, float, float]:
        """Observer gains (kg/s) per axis."""
        if self.observer.gain_kg_s is not None:
            return self.observer.gain_kg_s
        k = self.mass_kg / self.observer.time_constant_s
        return (k, k, k)

    @property
    def force_bias_sd_n(self) -> tuple[float, float, float]:
        """Flight-to-flight SD (N) of the observer's force offset that every force carries,
        per axis: the accelerometer's offset (x, y), with the thrust curve's drift (z).
        Where the attitude enters the horizontal force, :attr:`level_sd_n` joins x and y
        (:meth:`horizontal_bias_sd_n`)."""
        u = self.uncertainty
        acc = u.accel_repeat_m_s2 * self.mass_kg
        z = math.hypot(acc, u.thrust_repeat * self.mass_kg * G0)
        return (acc, acc, z)

    @property
    def level_sd_n(self) -> float:
        """SD (N) of the level error's horizontal force, m g sin ε."""
        return self.mass_kg * G0 * math.sin(math.radians(self.uncertainty.level_error_deg))

    def horizontal_bias_sd_n(self, frame: str) -> tuple[float, float, float]:
        """:attr:`force_bias_sd_n` of a map in ``frame`` with this vehicle's horizontal
        input: the level error joins x and y where the attitude enters the force
        (:func:`~windd.core.offset.attitude_enters_force`)."""
        off = self.estimator_params().offset
        assert off is not None
        x, y = off.for_force(attitude_enters_force(frame, self.observer.horizontal_input)
                             ).prior_sd_n
        return (x, y, self.force_bias_sd_n[2])

    @property
    def wander_sd_n(self) -> float:
        """SD (N) of the horizontal force offset's wander within a flight."""
        return self.mass_kg * G0 * math.sin(math.radians(self.uncertainty.level_wander_deg))

    def estimator_params(self) -> EstimatorParams:
        """The core estimator's parameters."""
        f = self.filter
        return EstimatorParams(
            mass_kg=self.mass_kg,
            gains_kg_s=self.gains_kg_s,
            thrust=self.thrust_model(),
            dt_s=1.0 / f.rate_hz,
            schedule=FilterSchedule(f.schedule_speed_m_s, f.schedule_tau_s),
            lag_matching=f.lag_matching,
            form=None if f.form == FORM_OF_MODEL else f.form,
            max_gap_s=f.max_gap_s,
            warmup_s=f.warmup_s,
            horizontal_input=self.observer.horizontal_input,
            offset=self.offset_learning.params(
                self.force_bias_sd_n, (self.level_sd_n,) * 2, (self.wander_sd_n,) * 2,
                self.uncertainty.level_wander_tau_s),
            heading_sd_deg=math.sqrt(2.0) * self.uncertainty.heading_repeat_deg,
            wind_h_max_m_s=self.limits.wind_h_max_m_s,
            wind_v_max_m_s=self.limits.wind_v_max_m_s,
        )

    def input_limits(self) -> InputLimits:
        """The decoder's plausibility bounds for this airframe (see :class:`LimitsConfig`):
        rotor speed against the thrust curve's ``rpm_max``, PWM against its curve's range."""
        lim, t = self.limits, self.thrust
        base = InputLimits()
        rpm_max = t.rpm.rpm_scale * lim.rpm_margin if t.rpm is not None else base.rpm_max
        if t.pwm is not None:
            span = (t.pwm.pwm_max_us - t.pwm.pwm_min_us) * lim.pwm_margin
            pwm_lo, pwm_hi = t.pwm.pwm_min_us - span, t.pwm.pwm_max_us + span
        else:
            pwm_lo, pwm_hi = base.pwm_min_us, base.pwm_max_us
        return InputLimits(accel_max_m_s2=lim.accel_max_m_s2,
                           accel_xy_max_m_s2=lim.accel_xy_max_m_s2,
                           speed_max_m_s=lim.speed_max_m_s, rpm_max=rpm_max,
                           pwm_min_us=pwm_lo, pwm_max_us=pwm_hi)

    def fingerprint(self) -> dict[str, object]:
        """What a calibration depends on, keyed by the vehicle file's key paths: mass, rotor
        count, thrust source and the curve of that source, observer gains (kg/s, per axis),
        tick rate and horizontal input. Stored in models (:mod:`windd.model_file`), which
        refuse a vehicle file whose values differ."""
        t = self.thrust
        fp: dict[str, object] = {
            "mass_kg": self.mass_kg, "rotors": self.rotors, "thrust.source": t.source,
            "observer.gain_kg_s": list(self.gains_kg_s), "filter.rate_hz": self.filter.rate_hz,
            "observer.horizontal_input": self.observer.horizontal_input,
        }
        if t.source == "rpm" and t.rpm is not None:
            fp["thrust.rpm.coefficients_n"] = list(t.rpm.coefficients_n)
            fp["thrust.rpm.rpm_max"] = t.rpm.rpm_scale
        elif t.source == "pwm" and t.pwm is not None:
            fp["thrust.pwm.coefficients_n"] = list(t.pwm.coefficients_n)
            fp["thrust.pwm.pwm_min_us"] = t.pwm.pwm_min_us
            fp["thrust.pwm.pwm_max_us"] = t.pwm.pwm_max_us
        return fp

    def model_path(self) -> Path | None:
        """The model file, resolved against the vehicle file's folder."""
        if self.model is None:
            return None
        p = Path(self.model).expanduser()
        return p if p.is_absolute() or not self.source else Path(self.source).parent / p

    def validate(self, path: str) -> None:
        dt = 1.0 / self.filter.rate_hz
        for axis, k in zip("xyz", self.gains_kg_s, strict=True):
            if not 0 < dt * k / self.mass_kg <= 1:
                limit = self.mass_kg * self.filter.rate_hz
                raise ConfigError(f"observer.gain_kg_s ({axis})",
                                  f"0 < gain <= mass × rate = {limit:g} kg/s (a stable step)", k)


def _refuse_duplicate_keys(node: yaml.Node | None, path: str) -> None:
    """A key given twice in one mapping is refused (PyYAML would keep the last silently)."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[object, int] = {}
        for k, v in node.value:
            key = k.value if isinstance(k, yaml.ScalarNode) else str(k)
            sub = f"{path}.{key}" if path else str(key)
            if key in seen:
                raise ConfigError(sub, f"a key given once (also at line {seen[key]}, here at "
                                       f"line {k.start_mark.line + 1})")
            seen[key] = k.start_mark.line + 1
            _refuse_duplicate_keys(v, sub)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _refuse_duplicate_keys(v, f"{path}[{i}]")


def read_yaml(path: str | Path) -> object:
    """Parse a YAML file; unreadable files, syntax errors and keys given twice in one mapping
    become :class:`ConfigError` (naming the key's path)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(str(p), f"a readable file ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ConfigError(str(p), "a UTF-8 text file") from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
        _refuse_duplicate_keys(node, "")
        return yaml.safe_load(text)
    except ConfigError as exc:
        raise exc.with_source(str(p)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(str(p), f"valid YAML (syntax error{where}: {problem})") from None


def load_file(cls: type[T], path: str | Path) -> T:
    """Load YAML file ``path`` into dataclass ``cls`` (which has a ``source`` field);
    errors are :class:`ConfigError` naming the file and the key."""
    data = read_yaml(path)
    try:
        cfg = load(cls, data)
    except ConfigError as exc:
        raise exc.with_source(str(path)) from None
    return dataclasses.replace(cfg, source=str(path))  # type: ignore[type-var]


def load_vehicle(path: str | Path) -> VehicleConfig:
    """Load and validate a vehicle file."""
    return load_file(VehicleConfig, path)
