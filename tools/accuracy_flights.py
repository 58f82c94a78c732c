"""The flights of tools/bench_accuracy.py: what it flies, and each flight read back.

* What is flown: the airframes (:data:`AIRFRAMES`, each with its vehicle file,
  :data:`VEHICLES`), the calibration and validation scenarios, their shorter ``--quick``
  lengths, the seed offsets of separate flights (:data:`SIM_SEED_OFFSET`) and the
  validation flights flown again with a poorer IMU (:data:`POOR_IMU`).
* What a flight holds: the tunnel's levels (:data:`TUNNEL_LEVELS`, m/s) and the trim marks
  (:data:`TRIM_WINDOWS_S`, :data:`ROTATION_TRIM_S`; s of scenario time).
* :func:`simulate` flies one (the simulator's offline run); :func:`load_flight` reads it as
  ``windd replay`` does, with the true wind at the vehicle on the ticks (NED m/s).
* :func:`work_parser` and :func:`chosen` are the command line of the tools that read a
  ``bench_accuracy.py --work`` directory again.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import yaml
from accuracy_metrics import interp_rows

from windd.config import VehicleConfig
from windd.core.telemetry import SampleBatch, TelemetryLog
from windd.core.trim import TrimParams
from windd.pipeline.run import align_log, read_vehicle_log
from windd.sim.scenarios import ROTATION_END_S, ROTATION_HOVER_S

ROOT = Path(__file__).resolve().parents[1]
AIRFRAMES = ("m300", "light")
"""The simulator's airframes the benchmark flies, in this order (``--airframes``)."""
VEHICLES = {af: ROOT / "configs" / "vehicles" / f"sim-{af}.yaml" for af in AIRFRAMES}
"""Each airframe's vehicle file: what windd is told of it."""
VEHICLE = VEHICLES["m300"]
"""The M300-like airframe's vehicle file (the first airframe's)."""
CALIBRATION = ("tunnel-sweep", "vertical-sweep")
"""The calibration flights (windd's model and the baselines' maps are fitted on them)."""
CALIBRATION_QUICK = ("tunnel-sweep-short", "vertical-sweep")
"""The calibration flights of ``--quick``."""
VALIDATION = ("tunnel-validation", "outdoor-hover", "indoor-figure8", "indoor-translation",
              "outdoor-circle", "outdoor-free")
"""The validation flights, the paper's experiments (``--scenarios`` picks among them)."""
QUICK_DURATION_S = {"outdoor-hover": 120.0, "outdoor-circle": 90.0, "outdoor-free": 120.0}
"""The shorter lengths (s) ``--quick`` flies these scenarios for."""
TUNNEL_LEVELS = (0.0, 1.0, 5.0, 9.0, 10.0)
"""The tunnel-validation flight's speed levels (m/s), each scored on its own."""
TUNNEL_FROM_DEG = 180.0  # the tunnel blows towards north: from the south
TRIM_WINDOWS_S = {"tunnel-validation": (3.0, 19.0), "indoor-figure8": (3.0, 19.0),
                  "indoor-translation": (3.0, 19.0)}
"""Validation flights that begin with a still-air hover (the tunnel off; indoors: the
simulator's TAKEOFF_HOVER_S) and the mark of it (s of scenario time: after the log's first
tick) the still-air-trimmed rows use: ``windd replay --bias-trim`` for windd,
:mod:`windd.baselines.trim` for the baselines — the same information for every method. It
turns less than 360° (the opening turn is under way), so windd measures it as a still-air
trim."""
ROTATION_TRIM_S = {sc: (ROTATION_HOVER_S - TrimParams().settle_s - 1.0, ROTATION_END_S)
                   for sc in VALIDATION}
"""The rotation trim's mark on every validation flight (s of scenario time): the hover
before the opening 360° turn and the turn. windd's trim discards the first
``TrimParams.settle_s`` of a mark, so the mark starts that long (and 1 s more) before the
turn, and the turn lies whole in what is kept; it ends with the turn (the free flight moves
off at once, and a trim refuses ground speed)."""
POOR_IMU = "poor-imu"
"""The name (flight directory, job keys) of the validation flights flown again with a
poorer IMU: the same scenario, seed and draws, the accelerometer's per-flight offset SD
:data:`POOR_IMU_ACCEL_M_S2` (windd.sim.vehicle.SimVehicle's ``accel_bias_m_s2``)."""
POOR_IMU_ACCEL_M_S2 = 0.04
"""≈ 4 mg per axis: a MEMS accelerometer without thermal calibration, between flights some
15 K apart (0.2–0.3 mg/K), where the airframes' own 1.2–1.4 mg is a calibrated, warmed-up
one's. As a force that is 0.26 N on 6.5 kg and 0.10 N on 2.6 kg, within the 0.1–0.3 N
measured on real airframes; the vehicle file then says so (``uncertainty:
accel_repeat_m_s2``), as its user would."""
SIM_SEED_OFFSET = {"pattern-steady-wind-fast": 1000}
"""Scenarios flown with seed + this: a separate flight, not the same draw as the others."""


def work_parser(doc: str | None) -> argparse.ArgumentParser:
    """The options of a tool that reads a ``bench_accuracy.py --work`` directory again:
    ``--work``, ``--airframes``, ``--scenarios`` (validation scenarios) and ``--jobs``;
    ``doc`` its help text."""
    ap = argparse.ArgumentParser(description=doc,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--work", type=Path, required=True,
                    help="a tools/bench_accuracy.py --work directory (flights and models)")
    ap.add_argument("--airframes", default=",".join(AIRFRAMES))
    ap.add_argument("--scenarios", default=",".join(VALIDATION))
    ap.add_argument("--jobs", type=int, default=2)
    return ap


def chosen(ap: argparse.ArgumentParser, args: argparse.Namespace
           ) -> tuple[list[str], list[str]]:
    """The airframes and scenarios ``args`` asked for (a usage error naming the flag and the
    values the benchmark does not fly)."""
    airframes, scenarios = args.airframes.split(","), args.scenarios.split(",")
    for flag, asked, known in (("--airframes", airframes, AIRFRAMES),
                               ("--scenarios", scenarios, VALIDATION)):
        if bad := sorted(set(asked) - set(known)):
            ap.error(f"{flag}: {', '.join(bad)} not among {', '.join(known)}")
    if not any(any(airframe_dir(args.work, af).glob("seed*")) for af in airframes):
        ap.error(f"--work: no seed* directories of {', '.join(airframes)} in {args.work} "
                 f"(a tools/bench_accuracy.py --work directory)")
    return airframes, scenarios


def airframe_dir(work: Path, airframe: str) -> Path:
    """An airframe's part of the work directory: the M300's is the directory itself (as
    tools/pattern_turbulence.py reads it), the others' a subdirectory by name."""
    return work if airframe == "m300" else work / airframe


def simulate(scenario: str, seed: int, out: Path, duration: float | None,
             airframe: str = "m300", accel_bias_m_s2: float | None = None) -> Path:
    """One offline flight (``windd sim``'s code: :func:`windd.sim.offline.run_offline`)
    into ``out`` (reused when already there; written beside it and renamed, so an
    interrupted flight is never taken for a finished one); ``accel_bias_m_s2`` as
    :func:`~windd.sim.offline.make_vehicle`'s."""
    from windd.sim.offline import make_vehicle, run_offline

    if (out / "truth.csv").exists() and (out / "flight.tlog").exists():
        return out
    tmp = out.with_name(out.name + ".partial")
    shutil.rmtree(tmp, ignore_errors=True)
    vehicle = (None if accel_bias_m_s2 is None
               else make_vehicle(scenario, airframe, seed, accel_bias_m_s2=accel_bias_m_s2))
    run_offline(scenario, tmp, seed=seed, airframe=airframe, duration_s=duration,
                vehicle=vehicle)
    shutil.rmtree(out, ignore_errors=True)
    tmp.rename(out)
    return out


def stated_imu_vehicle(vehicle_path: Path, out: Path,
                       accel_m_s2: float = POOR_IMU_ACCEL_M_S2) -> Path:
    """``vehicle_path`` stating the IMU's repeatability ``accel_m_s2`` (m/s² per axis, as
    ``uncertainty: accel_repeat_m_s2``; default the poorer IMU's,
    :data:`POOR_IMU_ACCEL_M_S2`), written to ``out``."""
    data = yaml.safe_load(vehicle_path.read_text()) or {}
    data.setdefault("uncertainty", {})["accel_repeat_m_s2"] = float(accel_m_s2)
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


@dataclasses.dataclass
class Flight:
    """One simulated log, aligned: ``batch`` (N ticks at the vehicle's rate) and ``t_s``
    (N,) their times (s, the log's time base), ``wind_true`` (N, 3) the true wind at the
    vehicle on them (NED m/s), ``anemometer`` the mast's readings where the flight has a
    mast, and the log as read (for windd's replay)."""

    batch: SampleBatch
    t_s: np.ndarray
    wind_true: np.ndarray
    anemometer: np.ndarray | None  # (M, 3): time_s, wind_n, wind_e
    log: TelemetryLog | None = None


def read_csv_table(path: Path) -> tuple[list[str], np.ndarray]:
    """A simulator CSV (truth.csv, anemometer.csv): the header's column names and the rows
    as an (M, columns) float array."""
    with path.open() as fh:
        head = fh.readline().strip().split(",")
    return head, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def load_flight(vehicle: VehicleConfig, d: Path) -> Flight:
    """The flight in ``d`` read as ``windd replay`` reads it (the vehicle's thrust source,
    its tick rate), with the true wind at the vehicle on the ticks."""
    log = read_vehicle_log(d / "flight.tlog", vehicle)
    batch = align_log(log, vehicle.filter.rate_hz)
    head, tr = read_csv_table(d / "truth.csv")
    t_s = np.asarray(batch.time_us) / 1e6
    cols = [head.index(c) for c in ("wind_n", "wind_e", "wind_d")]
    wind = interp_rows(tr[:, 0], tr[:, cols], t_s)
    anemo = None
    if (d / "anemometer.csv").exists():
        ah, an = read_csv_table(d / "anemometer.csv")
        anemo = an[:, [0, ah.index("wind_n"), ah.index("wind_e")]]
    return Flight(batch, t_s, wind, anemo, log)


def mark_s(f: Flight, window: tuple[float, float]) -> tuple[float, float]:
    """A mark in scenario time → the log's time base (s): the log's first tick is at
    scenario time 0."""
    t0 = float(f.t_s[0])
    return t0 + window[0], t0 + window[1]


def marks_s(scenario: str) -> list[tuple[float, float]]:
    """The trim marks used on a flight of ``scenario`` (s of scenario time)."""
    return [w for w in (TRIM_WINDOWS_S.get(scenario), ROTATION_TRIM_S.get(scenario)) if w]

