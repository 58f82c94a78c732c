"""The body-frame map: its triangle is exact under rotation, batch equals streaming, still air
reads zero, a calibrated tunnel wind is recovered, extreme tilt is not estimated; the
vertical model along the body's z axis reads a banked turn's disc flow where the NED one
reads a vertical wind."""

import dataclasses
import math

import numpy as np
import pytest

from windd import synthetic
from windd.core import body_frame as bf
from windd.core import frames
from windd.core.estimator import EstimateFlag, ModelMismatchError, WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.core.observer import first_order_batch
from windd.core.offset import OffsetParams
from windd.core.telemetry import SampleBatch, SampleFlag
from windd.core.wind_model import CalibrationTable, WindModel, model_from_arrays

BODY = synthetic.params(frame="body")
BODY_Z = synthetic.params(frame="body", vertical_axis="body")


def _tunnel(n_per: int = 300, body_drag: bool = False) -> tuple[SampleBatch, np.ndarray]:
    """Hover at 18 yaws in tunnel winds 0–8 m/s, then climbs and descents in still air."""
    batches, winds = [], []
    t0 = 10_000_000
    for sp in np.arange(9.0):
        for yaw_deg in range(0, 360, 20):
            b, _ = synthetic.flight(np.zeros((n_per, 3)), np.full(n_per, math.radians(yaw_deg)),
                                    np.array([sp, 0.0, 0.0]), t0_us=t0, body_drag=body_drag)
            batches.append(b)
            winds.append(np.tile([sp, 0.0, 0.0], (n_per, 1)))
            t0 += n_per * 20_000 + 1_000_000          # a gap: every hold starts afresh
    for vd in (-3.0, -1.5, 1.5, 3.0):
        b, _ = synthetic.flight(np.tile([0.0, 0.0, vd], (n_per, 1)), np.zeros(n_per),
                                np.zeros(3), t0_us=t0, body_drag=body_drag)
        batches.append(b)
        winds.append(np.zeros((n_per, 3)))
        t0 += n_per * 20_000 + 1_000_000
    cat = {f: np.concatenate([getattr(b, f) for b in batches])
           for f in ("time_us", "q", "accel_b", "vel_n", "thrust", "flags")}
    return SampleBatch(**cat), np.concatenate(winds)


def _fit(b: SampleBatch, wind: np.ndarray, axis: str = "ned") -> WindModel:
    """A vector-form body-frame model of the flight ``b`` in ``wind``, vertical along
    ``axis``."""
    est = WindEstimator(BODY_Z if axis == "body" else BODY, None)
    out = est.run_batch(b)
    tgt = est.airflow_targets(b, wind - b.vel_n)
    t = b.time_us / 1e6
    ok = out.flags & int(EstimateFlag.WARMING_UP) == 0
    ok &= np.isfinite(tgt).all(axis=1) & np.isfinite(out.force_c).all(axis=1)
    idx = np.flatnonzero(ok)[::10]
    table = CalibrationTable(out.force_c[idx], tgt[idx], load=out.load[idx],
                             block=np.floor(t[idx] / 8.0))
    return fit_wind_model(table, "synthetic", "vector", frame="body", vertical_axis=axis,
                          cv="blocks")


@pytest.fixture(scope="module")
def model() -> WindModel:
    return _fit(*_tunnel())


@pytest.fixture(scope="module")
def body_drag_models() -> dict[str, WindModel]:
    """Both vertical axes calibrated on a tunnel of the airframe whose drag is a body-frame
    law (:func:`windd.synthetic.body_frame_drag`)."""
    b, wind = _tunnel(body_drag=True)
    return {axis: _fit(b, wind, axis) for axis in ("ned", "body")}


def _rotating_flight(n: int, seed: int = 0):
    """Smoothly varying attitude (yaw turns, ±25° tilts), velocity and a constant wind."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * 0.02
    roll = np.radians(25) * np.sin(0.7 * t + rng.uniform(0, 6))
    pitch = np.radians(20) * np.sin(0.45 * t + rng.uniform(0, 6))
    yaw = 0.9 * t
    q = frames.euler_to_quat_batch(roll, pitch, yaw).reshape(-1, 4)
    dcm = frames.quat_to_dcm_batch(q)
    vel = np.c_[3 * np.sin(0.3 * t), 2 * np.cos(0.5 * t), 0.8 * np.sin(t)]
    return dcm, vel, np.array([4.0, -2.5, 0.3])


def test_triangle_is_exact_for_a_constant_wind_under_any_rotation() -> None:
    """F(r_x · A_r) is what an exact map returns; the 3 × 3 solve gives the wind back."""
    dcm, vel, wind = _rotating_flight(3000)
    raw = bf.raw_channels(dcm, np.zeros((3000, 3)), np.zeros(3000), vel, 1.0)
    alpha = (0.03, 0.05, 0.04)
    ch = first_order_batch(raw, bf.channel_alphas(alpha))
    airflow = first_order_batch(bf.airflow_channels(dcm, wind - vel), alpha)
    w, ok = bf.solve_wind(ch, airflow)
    assert ok.all()
    assert np.abs(w - wind).max() < 1e-9
    one = bf.solve_wind1(tuple(ch[1234]), *airflow[1234])
    assert np.abs(np.array(one) - w[1234]).max() < 1e-12
    # Without the filtered rotation (the heading frame's triangle) the same flight errs.
    yaw = frames.yaw_of_dcm_batch(dcm)
    f_n = first_order_batch(wind - vel, alpha)
    naive = frames.heading_to_ned_batch(frames.ned_to_heading_batch(f_n[:, :2], yaw), yaw)
    assert np.abs(naive + first_order_batch(vel, alpha)[:, :2] - wind[:2]).max() < 1e-9
    body_naive = np.einsum("nij,nj->ni", dcm, np.c_[airflow[:, :2], np.zeros(3000)])
    assert np.abs(body_naive[:, :2] + first_order_batch(vel, alpha)[:, :2]
                  - wind[:2]).max() > 0.1


def test_body_axis_triangle_is_exact_for_a_constant_wind_under_any_rotation() -> None:
    """With the third row F(r_z) and the airflow F(r_z · A_r) the 3 × 3 solve is exact too,
    and equals numpy's solve of the same system."""
    dcm, vel, wind = _rotating_flight(3000, seed=1)
    raw = bf.raw_channels(dcm, np.zeros((3000, 3)), np.zeros(3000), vel, 1.0)
    alpha = (0.03, 0.05, 0.04)
    ch = first_order_batch(raw, bf.channel_alphas(alpha))
    airflow = first_order_batch(bf.airflow_channels(dcm, wind - vel, body_z=True), alpha)
    w, ok = bf.solve_wind(ch, airflow, body_z=True)
    assert ok.all()
    assert np.abs(w - wind).max() < 1e-9
    k = 1234
    one = bf.solve_wind1(tuple(ch[k]), *airflow[k], body_z=True)
    rows = np.array([ch[k, 3:6], ch[k, 6:9], ch[k, 16:19]])
    rhs = airflow[k] + ch[k, [9, 10, 19]]
    assert np.abs(np.array(one) - np.linalg.solve(rows, rhs)).max() < 1e-12
    # the NED third row on the same channels is not the system these targets satisfy
    ned, _ = bf.solve_wind(ch, airflow)
    assert np.abs(ned[:, 2] - wind[2]).max() > 0.1


def test_the_body_axis_reads_a_banked_turns_disc_flow_as_disc_flow(
        body_drag_models: dict[str, WindModel]) -> None:
    """A 30 m circle at 6 m/s in 4 m/s of wind on the body-drag airframe, no vertical wind:
    the bank tilts the disc across the wind, which changes the force along z_B. The NED
    vertical model reads that as a vertical wind; the body-axis one reads it as what it is."""
    n = 3000
    t = np.arange(n) * 0.02
    om = 6.0 / 30.0
    vel = np.c_[-6.0 * np.sin(om * t), 6.0 * np.cos(om * t), np.zeros(n)]
    wind = np.array([4.0, 0.0, 0.0])
    b, _ = synthetic.flight(vel, np.full(n, 0.3), wind, body_drag=True)
    err = {}
    for axis, m in body_drag_models.items():
        out = WindEstimator(BODY_Z if axis == "body" else BODY, m).run_batch(b)
        sel = out.valid & (t > 15.0)
        assert sel.sum() > 2000
        err[axis] = float(np.sqrt(np.mean(out.wind_n[sel, 2] ** 2)))
        assert np.abs(out.wind_n[sel, :2] - wind[:2]).max() < 0.1, axis
    assert err["body"] < 0.02, err
    assert err["ned"] > 0.08, err


def test_a_body_axis_model_is_refused_by_an_ned_axis_estimator(
        body_drag_models: dict[str, WindModel]) -> None:
    body = body_drag_models["body"]
    with pytest.raises(ModelMismatchError, match="vertical axis is 'body'"):
        WindEstimator(synthetic.params(frame="body", vertical_axis="ned"), body)
    est = WindEstimator(BODY, body)
    assert est._vbody                                   # None: the model's
    est.set_model(None)                                 # no model: the axis in use stays
    assert est._vbody
    with pytest.raises(ModelMismatchError, match="needs the body frame"):
        WindEstimator(synthetic.params(frame="heading", vertical_axis="body"))
    arrays, meta = body.to_arrays()
    assert meta["vertical_axis"] == "body" and meta["schema_version"] == 4
    with pytest.raises(ValueError, match="needs the body frame"):
        model_from_arrays(arrays, {**meta, "frame": "heading"})
    ned = {k: v for k, v in body_drag_models["ned"].to_arrays()[1].items()
           if k != "vertical_axis"}
    assert model_from_arrays(body_drag_models["ned"].to_arrays()[0],
                             {**ned, "schema_version": 3}).vertical_axis == "ned"


def test_still_air_flight_reports_zero_wind(model: WindModel) -> None:
    n = 2000
    for speed, heading, yaw in ((0.0, 0.0, 0.0), (3.0, 40.0, 200.0), (6.0, 250.0, 90.0)):
        h = math.radians(heading)
        vel = np.tile([speed * math.cos(h), speed * math.sin(h), 0.0], (n, 1))
        b, _ = synthetic.flight(vel, np.full(n, math.radians(yaw)), np.zeros(3))
        out = WindEstimator(BODY, model).run_batch(b)
        sel = out.valid & ((out.time_us - out.time_us[0]) > 15e6)
        assert sel.sum() > 500
        assert np.abs(out.wind_n[sel]).max() < 0.12, (speed, heading, yaw)


def test_tunnel_wind_is_recovered_at_yaws_between_the_calibrated_ones(model: WindModel) -> None:
    n = 1500
    for sp, yaw in ((2.5, 10.0), (5.5, 190.0), (7.5, 110.0)):
        wind = np.array([sp, 0.0, 0.0])
        b, _ = synthetic.flight(np.zeros((n, 3)), np.full(n, math.radians(yaw)), wind)
        out = WindEstimator(BODY, model).run_batch(b)
        sel = out.valid & ((out.time_us - out.time_us[0]) > 15e6)
        assert np.abs(out.wind_n[sel, :2] - wind[:2]).max() < 0.15, (sp, yaw)


@pytest.mark.parametrize("which", ["ned", "body"])
def test_streaming_equals_batch_through_gaps_reboots_bad_samples_and_extreme_tilt(
        which: str, model: WindModel, body_drag_models: dict[str, WindModel]) -> None:
    dcm, vel, wind = _rotating_flight(6000, seed=3)
    if which == "body":
        model = body_drag_models["body"]
    b, _ = synthetic.flight(vel, frames.yaw_of_dcm_batch(dcm), wind, body_drag=which == "body")
    q = b.q.copy()
    # ticks 2500–2560 tilted 70° about body x: beyond the triangle's limit
    tilt = frames.euler_to_quat_batch(np.full(61, math.radians(70)), np.zeros(61),
                                      np.zeros(61)).reshape(-1, 4)
    q[2500:2561] = tilt
    t = b.time_us.copy()
    t[4000:] += 2_000_000                                   # a gap
    flags = b.flags.copy()
    flags[5000] = int(SampleFlag.REBOOT)
    acc = b.accel_b.copy()
    acc[1000] = np.nan                                      # an unusable sample
    b = dataclasses.replace(b, q=q, time_us=t, flags=flags, accel_b=acc)
    # the body axis with offset learning: the filter's reading takes its vertical wind from
    # the 3 × 3 solve (estimator_batch.vertical_wind_of), streaming and batch alike
    params = (dataclasses.replace(BODY_Z, offset=OffsetParams(enabled=True))
              if which == "body" else BODY)
    est = WindEstimator(params, model)
    batch = est.run_batch(b)
    stream = [est.step(b.row(i)) for i in range(len(b))]
    # the triangle reads the observer-filtered rotation: the limit bites once it has followed
    tilted = (batch.flags & int(EstimateFlag.TILT_LIMIT)) != 0
    assert tilted[2540:2561].all() and not tilted[:2500].any() and not tilted[2700:].any()
    assert not batch.valid[tilted].any() and batch.valid[2700]
    if which == "body":
        assert batch.offset is not None and batch.offset.updates > 10
    for k, s in enumerate(stream):
        assert int(s.flags) == int(batch.flags[k]), k
        assert s.sigma_v == pytest.approx(batch.sigma_v[k], abs=1e-9, nan_ok=True), k
        for a, c in ((s.wind_n, batch.wind_n[k]), (s.force_c, batch.force_c[k]),
                     (s.air_rel_n, batch.air_rel_n[k])):
            a = np.asarray(a)
            assert np.array_equal(np.isnan(a), np.isnan(c)), k
            assert np.nanmax(np.abs(a - c), initial=0.0) < 1e-9, k
        assert s.load == pytest.approx(batch.load[k], abs=1e-12, nan_ok=True)


def test_a_body_frame_model_is_refused_by_a_heading_frame_estimator(model: WindModel) -> None:
    with pytest.raises(ModelMismatchError, match="'body' frame"):
        WindEstimator(synthetic.params(frame="heading"), model)
    assert WindEstimator(synthetic.params(), model).frame == "body"   # None: the model's
