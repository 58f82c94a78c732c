"""Calibrated on the figure eight at 0, 4.2 and 8.5 m/s, flown at 12.1 m/s: the vertical
polynomial holds its edge value beyond its calibrated force (flagged, σ grown) instead of
extrapolating to tens of m/s, so no valid vertical estimate comes from an extrapolated
polynomial. And the calibration's own flights are not flagged for their load factor: the
points' averaging shaves the load's peaks, the flag goes by the ticks flown."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from windd.calib.calibrate import CalibrationOptions, calibrate
from windd.config import load_vehicle
from windd.core.estimator import EstimateFlag, WindEstimator
from windd.core.uncertainty import calibrated_range
from windd.core.wind_model import model_from_arrays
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


@pytest.fixture(scope="module")
def calibrated(flights, tmp_path_factory):
    from bench_fig8 import mocap_vehicle

    vehicle = load_vehicle(mocap_vehicle("light", tmp_path_factory.mktemp("vehicle")))
    cal = [(flights[s] / "flight.csv", flights[s] / "wind_nominal.csv")
           for s in ("0", "4.2", "8.5")]
    model = calibrate(vehicle, cal, CalibrationOptions(noise_pass=False,
                                                       baselines=False)).model
    return vehicle, model


def test_the_calibration_flights_own_load_factors_are_not_flagged(flights, calibrated):
    vehicle, model = calibrated
    assert model.load_scale > 0 and model.load_flown is not None
    lo, hi = model.load_range
    flo, fhi = model.load_limits
    assert flo < lo - 0.01 and fhi > hi + 0.01    # the ticks' peaks beyond the points'
    for sp in ("0", "4.2", "8.5"):
        s = align_log(read_vehicle_log(flights[sp] / "flight.csv", vehicle), 50.0)
        e = WindEstimator(vehicle.estimator_params(), model).run_batch(s)
        n = e.load[e.valid]
        assert ((n < lo) | (n > hi)).mean() > 0.05  # what the points' range would flag
        assert ((n < flo) | (n > fhi)).mean() < 0.005
    arrays, meta = model.to_arrays()
    assert model_from_arrays(arrays, meta).load_limits == model.load_limits


def test_the_calibration_flights_own_forces_are_within_the_calibrated_range(flights,
                                                                             calibrated):
    """The points' averaging shaves the force's peaks too: the range of a time-resolved
    log is its ticks'."""
    vehicle, model = calibrated
    points = calibrated_range(model.table.f_c)
    s = align_log(read_vehicle_log(flights["0"] / "flight.csv", vehicle), 50.0)
    e = WindEstimator(vehicle.estimator_params(), model).run_batch(s)
    f = e.force_c[e.valid]
    assert points.outside_h(f).mean() > 0.03      # what the points' range would flag
    assert model.range.outside_h(f).mean() < 0.005
    assert all(a >= b for a, b in zip(model.range.fh_max, points.fh_max, strict=True))
    arrays, meta = model.to_arrays()
    assert model_from_arrays(arrays, meta).range == model.range


def test_the_vertical_model_holds_its_edge_beyond_the_calibrated_force(flights, calibrated):
    vehicle, model = calibrated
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


def test_a_held_load_adds_its_slope_to_sigma_and_only_a_force_beyond_grows_it(flights,
                                                                             calibrated):
    vehicle, model = calibrated
    lo, hi = model.load_range
    s = align_log(read_vehicle_log(flights["8.5"] / "flight.csv", vehicle), 50.0)
    est = WindEstimator(vehicle.estimator_params(), model)
    e = est.run_batch(s)
    held = e.valid & ((e.load < lo) | (e.load > hi))
    hold = model.load_hold_sigma(e.force_c, e.load)
    assert held.sum() > 100 and (hold[held] > 0).all() and (hold[e.valid & ~held] == 0).all()
    assert np.median(hold[held]) < np.median(e.sigma_h[held])
    # flagged by the load alone (the points' range as the limit): flagged, σ not grown
    narrow = dataclasses.replace(model, load_flown=None)
    n = WindEstimator(vehicle.estimator_params(), narrow).run_batch(s)
    flagged = (n.flags & int(EstimateFlag.EXTRAPOLATED)) != 0
    assert (flagged[held]).all()
    np.testing.assert_allclose(n.sigma_h[held], e.sigma_h[held], rtol=1e-12)
    # streaming agrees with the batch, with loads held and forces beyond the range
    fast = align_log(read_vehicle_log(flights["12.1"] / "flight.csv", vehicle), 50.0)
    for b in (s, fast):
        est = WindEstimator(vehicle.estimator_params(), model)
        batch = est.run_batch(b)
        stream = [est.step(b.row(i)) for i in range(len(b))]
        np.testing.assert_allclose([x.sigma_h for x in stream], batch.sigma_h, atol=1e-9,
                                   equal_nan=True)
        assert [int(x.flags) for x in stream] == [int(f) for f in batch.flags]
    wide = dataclasses.replace(model, range=dataclasses.replace(
        model.range, fh_max=tuple(1e3 for _ in model.range.fh_max), fz_min=-1e3, fz_max=1e3))
    still = align_log(read_vehicle_log(flights["0"] / "flight.csv", vehicle), 50.0)
    # The calibration's own still flight stays within its vertical force along the body
    # axis: a range narrowed to the middle 80 % of that flight's f_z gives ticks beyond
    # it vertically alone.
    fz_still = WindEstimator(vehicle.estimator_params(), model).run_batch(still).force_c
    q_lo, q_hi = np.nanquantile(fz_still[:, 2], (0.1, 0.9))
    model = dataclasses.replace(model, range=dataclasses.replace(
        model.range, fz_min=float(q_lo), fz_max=float(q_hi)))
    counts = []
    for b in (fast, still):
        e = WindEstimator(vehicle.estimator_params(), model).run_batch(b)
        w = WindEstimator(vehicle.estimator_params(), wide).run_batch(b)
        force_h = e.valid & model.range.outside_h(e.force_c)
        force_z = e.valid & model.range.outside_z(e.force_c)
        only_z = force_z & ~force_h
        counts.append((force_h.sum(), only_z.sum()))
        # each map's σ grows for its own inputs, (f_h, n) horizontal, (f_z, f_h) vertical,
        # by the distance beyond in calibrated spans
        gh, gz = model.range.growth_h(e.force_c), model.range.growth_z(e.force_c)
        assert (gh[force_h] > 1.0).all() and (gz[only_z] > 1.0).all()
        np.testing.assert_allclose(e.sigma_h[force_h], gh[force_h] * w.sigma_h[force_h],
                                   rtol=1e-12)
        np.testing.assert_allclose(e.sigma_h[only_z], w.sigma_h[only_z], rtol=1e-12)
        beyond_v = force_h | force_z
        np.testing.assert_allclose(e.sigma_v[beyond_v], np.maximum(gh, gz)[beyond_v]
                                   * w.sigma_v[beyond_v], rtol=1e-12)
        assert (e.flags[beyond_v] & int(EstimateFlag.EXTRAPOLATED)).all()
    assert counts[0][0] > 100 and counts[1][1] > 100


def test_a_load_far_beyond_the_calibrated_span_doubles_sigma(calibrated):
    _, model = calibrated
    lo, hi = model.load_range
    f = np.array([[1.0, 0.5, -1.0]] * 3)
    n = np.array([hi + 0.5 * (hi - lo), hi + 1.5 * (hi - lo), lo - 1.5 * (hi - lo)])
    assert model.load_outside(n).all()
    assert list(model.load_far(n)) == [False, True, True]
    assert [model.load_far1(x) for x in n] == [False, True, True]
    assert np.allclose(model.load_hold_sigma(f, n),
                       [model.load_hold_sigma1(*f[0], None, x) for x in n], atol=1e-12)
    grow_h, grow_v, flagged = model.extrapolation(f, n)
    gh = model.range.growth_h(f)
    np.testing.assert_allclose(grow_h, [gh[0], max(gh[1], 2.0), max(gh[2], 2.0)])
    np.testing.assert_allclose(grow_v, np.maximum(gh, model.range.growth_z(f)))
    assert flagged.all()
    one = [model.extrapolation1(*f[0], x) for x in n]
    np.testing.assert_allclose([o[0] for o in one], grow_h, rtol=1e-12)
    np.testing.assert_allclose([o[1] for o in one], grow_v, rtol=1e-12)
