"""Calibration data from logs: observer forces, load factors and lag-matched targets per tick.

For each log: read → tick-align at the vehicle's rate → ``WindEstimator(params,
model=None).run_batch`` gives the maps' force inputs and the load factor per tick (the
daemon's own core). The target is the true relative airflow (truth wind interpolated onto
the ticks − logged velocity) passed through the observer's own response and put in the map
frame (:meth:`WindEstimator.airflow_targets`): the force of a tick describes the airflow of
about m/k seconds before, and so must its target, or dynamic flight teaches the map the
vehicle's acceleration times m/k. Steady segments (:mod:`windd.calib.segments`) are found on
those targets; :mod:`windd.calib.points` turns a log into points.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from windd.calib.segments import Segment, SegmentParams, find_segments
from windd.config import VehicleConfig
from windd.core import frames
from windd.core.estimator import EstimateBatch, EstimateFlag, EstimatorParams, WindEstimator
from windd.core.telemetry import SampleBatch
from windd.pipeline.run import align_log, estimate, read_vehicle_log
from windd.pipeline.truth import Truth, load_truth

TRUTH_COVER_MIN = 0.5
"""A truth covering less than this share of a log's usable ticks is refused (another time
base, another log); above it the uncovered ticks are dropped and counted."""


@dataclass(frozen=True)
class LogData:
    """One calibration log on its tick grid (N ticks).

    ``truth_wind`` (N, 3) NED m/s; ``target_c`` (N, 3) lag-matched true A_r in the map frame
    (x, y) and along the vertical model's axis (z: NED, or the body's z axis), m/s; ``load``
    (N,) the filtered load factor; ``yaw`` (N,) rad (NaN where the sample is unusable);
    ``usable`` (N,) ticks with an observer force, past warm-up and with truth; ``segments``
    the steady stretches; ``params`` the estimator's settings the forces were computed with.
    """

    log_path: str
    truth: Truth
    samples: SampleBatch
    estimates: EstimateBatch
    truth_wind: np.ndarray
    target_c: np.ndarray
    yaw: np.ndarray
    usable: np.ndarray
    segments: list[Segment] = field(default_factory=list)
    params: EstimatorParams | None = None
    load: np.ndarray | None = None
    accel_derived: bool = False
    """The log had no accelerometer: its specific force was derived from velocity."""

    @property
    def t_s(self) -> np.ndarray:
        """Tick times (N,) in s."""
        return self.samples.time_us / 1e6

    @property
    def air_z_ned(self) -> np.ndarray:
        """The true NED vertical airflow (N,) m/s, + down: truth wind − logged velocity (a
        climb at 2 m/s in still air is +2), whatever axis the vertical model reads."""
        return self.truth_wind[:, 2] - np.asarray(self.samples.vel_n, float)[:, 2]


@dataclass(frozen=True)
class Points:
    """Calibration points (P): ``f_c`` (P, 3) force inputs (N), ``ar_c`` (P, 3) lag-matched
    true A_r (m/s), ``f_sd`` (P, 3) force SD within a steady segment (0 for a tick),
    ``log_index`` (P,), ``t0_s``/``t1_s`` (P,) span, ``yaw_deg`` (P,) mean yaw, ``load`` (P,)
    load factor, ``weight`` (P,) seconds of flight the point stands for, ``kind`` (P,)
    "steady" | "time", ``block`` (P,) contiguous-block label (log and stretch), ``air_z_ned``
    (P,) the NED vertical airflow it averages (m/s, + down; the coverage's climb levels,
    whatever axis ``ar_c``'s z is along)."""

    f_c: np.ndarray
    ar_c: np.ndarray
    f_sd: np.ndarray
    log_index: np.ndarray
    t0_s: np.ndarray
    t1_s: np.ndarray
    yaw_deg: np.ndarray
    load: np.ndarray
    weight: np.ndarray
    kind: np.ndarray
    block: np.ndarray
    air_z_ned: np.ndarray

    def __len__(self) -> int:
        return len(self.f_c)

    @property
    def speed_level(self) -> np.ndarray:
        """(P,) horizontal |A_r| rounded to whole m/s: the sweep's speed level."""
        return np.round(np.hypot(self.ar_c[:, 0], self.ar_c[:, 1]))


def settle_seconds(vehicle: VehicleConfig, p: SegmentParams) -> float:
    """``p.settle_time_constants`` × the observer's largest time constant m/k (s)."""
    return p.settle_time_constants * vehicle.mass_kg / min(vehicle.gains_kg_s)


def heading_yaw(samples: SampleBatch) -> np.ndarray:
    """Measured yaw (N,) rad from the samples' attitude (NaN where unknown)."""
    q = np.asarray(samples.q, float)
    yaw = np.full(len(q), np.nan)
    ok = np.isfinite(q).all(axis=1)
    if ok.any():
        yaw[ok] = frames.yaw_of_dcm_batch(frames.quat_to_dcm_batch(q[ok]))
    return yaw


def lag_matched_targets(samples: SampleBatch, params: EstimatorParams, wind_n: np.ndarray
                        ) -> np.ndarray:
    """Targets (N, 3) of a log flown in the wind ``wind_n`` (N, 3) NED m/s: the true A_r =
    wind − logged velocity through the observer's response, in the map frame."""
    ar_n = np.asarray(wind_n, float) - np.asarray(samples.vel_n, float)
    return WindEstimator(params, None).airflow_targets(samples, ar_n)


def prepare_log(log_path: str | Path, truth: str | Path | Truth, vehicle: VehicleConfig,
                p: SegmentParams | None = None, frame: str = "body",
                vertical_axis: str = "ned") -> LogData:
    """Read, align, observe and segment one calibration log, with forces in ``frame`` and
    the vertical force and target along ``vertical_axis`` (:data:`~windd.core.modes.VerticalAxis`).

    Raises ``FileNotFoundError``, :class:`windd.logs.LogReadError` or
    :class:`~windd.pipeline.errors.TruthError` (truth covering less than
    :data:`TRUTH_COVER_MIN` of the log).
    """
    p = p or SegmentParams()
    tr = truth if isinstance(truth, Truth) else load_truth(truth)
    log = read_vehicle_log(log_path, vehicle)
    samples = align_log(log, vehicle.filter.rate_hz)
    params = replace(vehicle.estimator_params(), frame=frame,
                     vertical_axis=vertical_axis)  # type: ignore[arg-type]
    est = estimate(samples, params, None)
    have_force = np.isfinite(est.force_c).all(axis=1)
    tr.require_cover(samples.time_us[have_force], f"log {log_path}", TRUTH_COVER_MIN)
    wind = tr.wind_at(samples.time_us)
    yaw = heading_yaw(samples)
    target = lag_matched_targets(samples, params, wind)
    usable = (have_force & ((est.flags & int(EstimateFlag.WARMING_UP)) == 0)
              & np.isfinite(target).all(axis=1))
    segs = find_segments(target, yaw, usable, vehicle.filter.rate_hz,
                         settle_seconds(vehicle, p), p)
    return LogData(str(log_path), tr, samples, est, wind, target, yaw, usable, segs, params,
                   est.load, log.accel_derived)


def with_wind(d: LogData, wind_n: np.ndarray) -> LogData:
    """``d`` with another truth wind (N, 3) NED m/s and the targets that follow from it."""
    assert d.params is not None
    return replace(d, truth_wind=wind_n, target_c=lag_matched_targets(d.samples, d.params,
                                                                       wind_n))
