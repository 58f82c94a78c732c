"""Run the estimator over a log exactly as the daemon does: same core, same tick semantics.

Ticks are a fixed grid at the vehicle's ``filter.rate_hz`` from the log's first message
(per boot: a log spanning an autopilot reboot is aligned boot by boot and the first tick of
each later boot carries ``SampleFlag.REBOOT``, as :class:`~windd.core.alignment.TickAligner`
flags it). Alignment is :func:`~windd.core.alignment.align_batch` (equal to the streaming
aligner fed the same messages); estimation is :meth:`WindEstimator.run_batch` (equal to
``step()`` tick by tick to 1e-9). :func:`stream_log` is the tick-by-tick path, for tests.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from windd.config import VehicleConfig
from windd.core.alignment import AlignerParams, TickAligner, align_batch, log_messages, tick_times
from windd.core.estimator import Estimate, EstimateBatch, EstimatorParams, WindEstimator
from windd.core.telemetry import SampleBatch, SampleFlag, TelemetryLog
from windd.core.wind_model import WindModel
from windd.logs.table import boot_index

if TYPE_CHECKING:
    from windd.logs import ReadResult


def read_vehicle_log_detailed(path: str | Path, vehicle: VehicleConfig) -> ReadResult:
    """:func:`windd.logs.read_log_detailed` with the vehicle's thrust source, rotor count and
    input limits: the log, the damage met (``issues``) and the format's extras (``.tlog``:
    the decoder's counters in ``extra["stats"]``)."""
    from windd.logs import read_log_detailed

    return read_log_detailed(path, thrust_source=vehicle.thrust.source, rotors=vehicle.rotors,
                             limits=vehicle.input_limits())


def read_vehicle_log(path: str | Path, vehicle: VehicleConfig) -> TelemetryLog:
    """Read any supported log with the vehicle's thrust source, rotor count and input limits.

    A damaged log (truncated, corrupt records, unparsable rows) gives what could be read and a
    :class:`~windd.logs.errors.LogDamageWarning` (``warnings.warn``) saying what was skipped:
    replay and calibration use the readable part, and their commands report the warning.
    Raises ``FileNotFoundError`` (missing file) or :class:`windd.logs.LogReadError` when
    nothing usable is left (a required stream missing, an unknown format).
    """
    from windd.logs.errors import LogDamageWarning

    res = read_vehicle_log_detailed(path, vehicle)
    if res.issues:
        warnings.warn(LogDamageWarning(str(path), res.issues), stacklevel=2)
    return res.log


def _boots(log: TelemetryLog) -> list[TelemetryLog]:
    streams = {"att": ("att_t", "att_q"), "imu": ("imu_t", "imu_accel"),
               "vel": ("vel_t", "vel_n"), "thr": ("thr_t", "thr")}
    idx = {k: boot_index(getattr(log, t)) for k, (t, _) in streams.items()}
    n_boots = max((int(i.max()) + 1 if len(i) else 1) for i in idx.values())
    if n_boots == 1:
        return [log]
    out = []
    for b in range(n_boots):
        fields = {}
        for k, (t, v) in streams.items():
            sel = idx[k] == b
            fields[t] = getattr(log, t)[sel]
            fields[v] = getattr(log, v)[sel]
        out.append(replace(log, **fields))
    return out


def log_estimator_params(vehicle: VehicleConfig, log: TelemetryLog) -> EstimatorParams:
    """The vehicle's estimator parameters for ``log``: where the log has no accelerometer
    (acceleration derived from velocity, a = Rᵀ(dv/dt − g e₃)) the attitude's level error
    turns g into the force, so it joins the offset's prior
    (:attr:`~windd.core.offset.OffsetParams.attitude_in_force`)."""
    params = vehicle.estimator_params()
    if log.accel_derived and params.offset is not None:
        params = replace(params, offset=replace(params.offset, attitude_in_force=True))
    return params


def align_log(log: TelemetryLog, rate_hz: float, aligner: AlignerParams | None = None
              ) -> SampleBatch:
    """Tick-aligned samples (N ticks) of ``log`` at ``rate_hz``; see the module doc."""
    parts = []
    for k, boot in enumerate(_boots(log)):
        b = align_batch(boot, tick_times(boot, rate_hz), aligner)
        if k and len(b):
            b.flags[0] |= int(SampleFlag.REBOOT)
        parts.append(b)
    if len(parts) == 1:
        return parts[0]
    return SampleBatch(
        time_us=np.concatenate([p.time_us for p in parts]),
        q=np.concatenate([p.q for p in parts]),
        accel_b=np.concatenate([p.accel_b for p in parts]),
        vel_n=np.concatenate([p.vel_n for p in parts]),
        thrust=np.concatenate([p.thrust for p in parts]),
        flags=np.concatenate([p.flags for p in parts]),
        thrust_kind=parts[0].thrust_kind,
    )


def estimate(samples: SampleBatch, params: EstimatorParams, model: WindModel | None
             ) -> EstimateBatch:
    """The estimator's output for every tick (batch path)."""
    return WindEstimator(params, model).run_batch(samples)


def stream_log(log: TelemetryLog, params: EstimatorParams, model: WindModel | None,
               rate_hz: float, aligner: AlignerParams | None = None) -> list[Estimate]:
    """The daemon's path, slowly: messages in time order → :class:`TickAligner` → ``step()``
    at each tick of the same grid as :func:`align_log` (single-boot logs)."""
    ticks = tick_times(log, rate_hz)
    msgs = log_messages(log)
    width = log.thr.shape[1] if log.thr.ndim == 2 and log.thr.shape[1] else 1
    al = TickAligner(aligner, log.thrust_kind, width)
    est = WindEstimator(params, model)
    out = []
    i = 0
    for t in ticks:
        while i < len(msgs) and msgs[i].time_us <= t:
            al.push(msgs[i])
            i += 1
        out.append(est.step(al.tick(int(t))))
    return out
