"""Calibrated on the figure eight at 0, 4.2 and 8.5 m/s, flown at 12.1 m/s: the vertical
polynomial holds its edge value beyond its calibrated force (flagged, σ doubled) instead of
extrapolating to tens of m/s, so no valid vertical estimate comes from an extrapolated
polynomial."""

from pathlib import Path

import numpy as np
import pytest

from windd.calib.calibrate import CalibrationOptions, calibrate
from windd.config import load_vehicle
from windd.core.estimator import EstimateFlag, WindEstimator
from windd.pipeline.run import align_log, read_vehicle_log
from windd.pipeline.truth import load_truth
from windd.sim.offline import run_offline

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def flights(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("fig8")
    out = {}
    for sp in ("0", "4.2", "8.5", "12.1"):
        out[sp] = d / sp
        run_offline(f"fig8-fan-{sp}", out[sp], seed=4, airframe="light", controller="baseline")
    return out


def test_the_vertical_model_holds_its_edge_beyond_the_calibrated_force(flights, tmp_path):
    from bench_fig8 import mocap_vehicle

    vehicle = load_vehicle(mocap_vehicle("light", tmp_path))
    cal = [(flights[s] / "flight.csv", flights[s] / "wind_nominal.csv")
           for s in ("0", "4.2", "8.5")]
    model = calibrate(vehicle, cal, CalibrationOptions(noise_pass=False,
                                                       baselines=False)).model
    lo, hi = model.vertical.fz_lo, model.vertical.fz_hi
    s = align_log(read_vehicle_log(flights["12.1"] / "flight.csv", vehicle), 50.0)
    e = WindEstimator(vehicle.estimator_params(), model).run_batch(s)
    truth = load_truth(flights["12.1"] / "wind_nominal.csv").wind_at(s.time_us)
    fz = e.force_c[:, 2]
    beyond = e.valid & ((fz < lo) | (fz > hi))
    assert beyond.sum() > 100                     # the faster flight leaves the range
    assert (e.flags[beyond] & int(EstimateFlag.EXTRAPOLATED)).all()
    edge = model.vertical(np.clip(fz[beyond], lo, hi), np.hypot(*e.force_c[beyond, :2].T))
    inside = model.vertical(fz[beyond], np.hypot(*e.force_c[beyond, :2].T))
    assert np.allclose(edge, inside)              # held at the edge, not extrapolated
    err = e.wind_n[e.valid, 2] - truth[e.valid, 2]
    assert np.sqrt(np.mean(err**2)) < 1.5         # not the 7.6 m/s of an extrapolation
    assert np.abs(err).max() < 5.0
