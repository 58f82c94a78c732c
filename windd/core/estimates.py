"""What the estimator takes and gives: its parameters, one estimate, a batch of them, flags."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntFlag

import numpy as np

from windd.core import frames
from windd.core.dynamic_filter import FilterSchedule
from windd.core.modes import (
    DEFAULT_HORIZONTAL_INPUT,
    FORMS,
    VERTICAL_AXES,
    Form,
    Frame,
    HorizontalInput,
    VerticalAxis,
)
from windd.core.modes import FRAMES as FRAMES  # the map frames, re-exported
from windd.core.offset import OffsetParams, OffsetState
from windd.core.thrust import ThrustModel


class ModelMismatchError(ValueError):
    """The model was calibrated with other estimator settings than the ones given."""


class EstimateFlag(IntFlag):
    """State of one estimate; ``valid`` ⇔ none of the invalidating bits (:data:`INVALIDATING`)."""

    OK = 0
    NO_MODEL = 1
    INPUT_INVALID = 2
    WARMING_UP = 4
    EXTRAPOLATED = 8
    """Force or load outside the calibrated range: still reported. Each map's σ grows
    where one of its own inputs is beyond the range — σ_h for the horizontal force (and a
    load far beyond, below), σ_v for the vertical force or the horizontal one (the vertical
    model reads both) — by 1 + the distance beyond in units of the calibrated span (twice
    the calibrated force: σ doubles; :meth:`~windd.core.wind_model.WindModel.extrapolation1`);
    beyond the largest calibrated airspeed the σ tables grow with the airspeed besides. The
    horizontal range of a time-resolved calibration log is its ticks' forces, not its
    points' (which average the peaks away). A load beyond the loads the calibration flew
    does not: the map holds the load at its edge and σ_h carries what that leaves out
    wherever it holds it (:meth:`~windd.core.wind_model.WindModel.load_hold_sigma`),
    unless the load is beyond the calibrated loads by more than their own span: then σ_h
    doubles (``LOAD_FAR_SIGMA_FACTOR``)."""
    RESET = 16
    """This tick started the estimator afresh."""
    TILT_LIMIT = 32
    """Tilt beyond the body-frame triangle's limit (body_frame.MAX_TILT_DEG): not estimated."""
    IMPLAUSIBLE = 64
    """The wind is beyond physical bounds (EstimatorParams.wind_h_max_m_s / wind_v_max_m_s)
    or not finite: never valid."""


INVALIDATING = (EstimateFlag.NO_MODEL | EstimateFlag.INPUT_INVALID | EstimateFlag.WARMING_UP
                | EstimateFlag.TILT_LIMIT | EstimateFlag.IMPLAUSIBLE)
FORMS_OR_MODEL = (None, *FORMS)
"""Accepted values of EstimatorParams.form (None: the model's own)."""


def heading_sigma_per_m_s(heading_sd_deg: float) -> float:
    """σ_h per horizontal axis (m/s) per m/s of horizontal airspeed that a heading error of
    SD ``heading_sd_deg`` (deg) gives: the airflow turned by the angle, a cross-flow error
    |A_h| sin ψ, half of its square per axis."""
    return math.sin(math.radians(heading_sd_deg)) / math.sqrt(2.0)


@dataclass(frozen=True)
class EstimatorParams:
    """Everything the estimator needs besides the model. Units in the names."""

    mass_kg: float
    gains_kg_s: tuple[float, float, float]
    thrust: ThrustModel
    dt_s: float = 0.02
    schedule: FilterSchedule = field(default_factory=FilterSchedule)
    lag_matching: bool = True
    form: Form | None = None
    """Horizontal form override (:data:`~windd.core.modes.Form`); None = the model's own."""
    max_gap_s: float = 0.5
    warmup_s: float = 2.0
    horizontal_input: HorizontalInput = DEFAULT_HORIZONTAL_INPUT
    """Heading frame only. "full": R (m a_imu + u_f e3), the paper's; "thrust-free": the
    horizontal force without the body-z component the thrust model enters (see
    observer.measured_force_batch). The body frame is thrust-free by construction."""
    frame: Frame | None = None
    """Map frame (:data:`~windd.core.modes.Frame`); None = the model's own (without a model:
    :data:`~windd.core.modes.DEFAULT_FRAME`, heading, the paper's)."""
    vertical_axis: VerticalAxis | None = None
    """The vertical model's axis (:data:`~windd.core.modes.VerticalAxis`); None = the
    model's own (without a model: NED). ``body`` needs the body frame."""
    offset: OffsetParams | None = None
    """The in-flight force-offset filter (:mod:`windd.core.offset`); None = its defaults:
    not learning, the offset's prior SD in σ."""
    heading_sd_deg: float = 0.0
    """SD (deg) of this flight's heading error relative to the calibration's: the map learns
    its calibration flights' heading error as a direction bias, so another flight's airflow
    turns by the difference, a cross-flow error of airspeed × this angle that no calibration
    residual holds. σ_h (per axis) adds |A_h| sin(this) / √2."""
    wind_h_max_m_s: float = 40.0
    """Largest plausible horizontal wind speed, m/s (a multirotor does not fly in more); a
    larger estimate is flagged IMPLAUSIBLE, never valid."""
    wind_v_max_m_s: float = 10.0
    """Largest plausible |vertical wind|, m/s (strong thermals and downbursts reach a few m/s
    near the ground); a larger estimate is flagged IMPLAUSIBLE, never valid."""

    def __post_init__(self) -> None:
        if self.form not in FORMS_OR_MODEL:
            raise ValueError(f"form: expected one of "
                             f"{', '.join(map(str, FORMS_OR_MODEL[1:]))} (or None for the "
                             f"model's own), got {self.form!r}")
        if self.vertical_axis is not None and self.vertical_axis not in VERTICAL_AXES:
            raise ValueError(f"vertical_axis: expected one of {', '.join(VERTICAL_AXES)} "
                             f"(or None for the model's own), got {self.vertical_axis!r}")
        if not 0.0 <= self.heading_sd_deg <= 90.0:
            raise ValueError(f"heading_sd_deg must be in [0, 90], got {self.heading_sd_deg!r}")
        if not (self.wind_h_max_m_s > 0 and self.wind_v_max_m_s > 0):
            raise ValueError("wind_h_max_m_s and wind_v_max_m_s must be > 0, got "
                             f"{self.wind_h_max_m_s!r}, {self.wind_v_max_m_s!r}")

    @property
    def learns_offset(self) -> bool:
        """Whether the in-flight offset filter learns (``offset`` set and enabled)."""
        return bool(self.offset is not None and self.offset.enabled)


@dataclass(frozen=True, slots=True)
class Estimate:
    """One tick's result. NED, m/s, "towards"; NaN wherever not ``valid``.

    ``wind_n``: A_w; ``air_rel_n``: filtered A_r = A_w − v; ``force_c``: the maps' inputs —
    the observer's horizontal force in the map frame (x, y) and its vertical force (z:
    NED, or along the body's z axis for a model of that axis), N, known whenever the
    inputs were usable; ``load``: the filtered load factor −a_z/g₀; ``sigma_h``: 1-σ per
    horizontal axis, ``sigma_v``: vertical 1-σ (m/s).
    """

    time_us: int
    wind_n: tuple[float, float, float]
    air_rel_n: tuple[float, float, float]
    force_c: tuple[float, float, float]
    sigma_h: float
    sigma_v: float
    flags: EstimateFlag
    load: float = math.nan

    @property
    def valid(self) -> bool:
        """True when the wind is a current estimate."""
        return not (int(self.flags) & int(INVALIDATING))

    @property
    def speed_h(self) -> float:
        """Horizontal wind speed (m/s)."""
        return math.hypot(self.wind_n[0], self.wind_n[1])

    @property
    def dir_from_deg(self) -> float:
        """Direction the wind comes from (deg clockwise from north), for display."""
        return frames.direction_from_deg(self.wind_n[0], self.wind_n[1])


@dataclass(frozen=True)
class EstimateBatch:
    """Columnar estimates: ``time_us`` (N,), ``wind_n``/``air_rel_n``/``force_c`` (N, 3),
    ``sigma_h``/``sigma_v`` (N,), ``flags`` (N,) EstimateFlag bits, ``valid`` (N,) bool,
    ``load`` (N,), ``lag_var`` (N, 2): the lag variance in σ per horizontal axis and
    vertically (m²/s², :mod:`windd.core.lag_sigma`; zero where the model's σ has no lag
    term; NaN on unusable ticks); ``offset``: the force offset's state after the last tick
    (what ``offset_state()`` gives after streaming the same samples; None without a
    model)."""

    time_us: np.ndarray
    wind_n: np.ndarray
    air_rel_n: np.ndarray
    force_c: np.ndarray
    sigma_h: np.ndarray
    sigma_v: np.ndarray
    flags: np.ndarray
    valid: np.ndarray
    load: np.ndarray | None = None
    lag_var: np.ndarray | None = None
    offset: OffsetState | None = None

    def __len__(self) -> int:
        return len(self.time_us)
