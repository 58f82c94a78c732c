"""windd replay: batch == streaming, outputs, variants, CLI exit codes."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from tests.evaluation import synth
from windd import synthetic
from windd.cli import main
from windd.core.telemetry import TelemetryLog
from windd.evaluation.replay import CSV_COLUMNS, replay, write_outputs
from windd.evaluation.variants import VariantContext, available_variants, make_variants
from windd.model_file import save_model
from windd.pipeline.run import stream_log
from windd.pipeline.truth import load_truth


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    d = tmp_path_factory.mktemp("flight")
    b, wind = synth.tunnel_sweep(speeds=(1.0, 3.0, 5.0), yaw_step_deg=90.0, seed=4)
    return synth.write_log(d / "f.csv", b), synth.write_truth(d / "truth.csv", b.time_us, wind)


def _multirate_log(seconds: float = 30.0) -> TelemetryLog:
    """Streams at their own rates (IMU 100 Hz, attitude 50, velocity 30, ESC 25) with offsets."""
    dt = 0.01
    n = int(seconds / dt)
    t = np.arange(n) * dt
    wind = np.c_[3 + np.sin(t / 5), np.cos(t / 7), 0.1 * np.sin(t)]
    vel = np.c_[0.5 * np.sin(t / 3), np.zeros(n), np.zeros(n)]
    yaw = 0.3 * np.sin(t / 11)
    old = synthetic.DT
    synthetic.DT = dt
    try:
        b, _ = synthetic.flight(vel, yaw, wind, t0_us=7_003_000)
    finally:
        synthetic.DT = old
    b = synth.noisy(b, 2)
    tu = np.arange(n, dtype=np.int64) * 10_000 + 7_003_000
    att = slice(0, None, 2)
    velsel = np.arange(0, n, 10 / 3).astype(int)
    esc = slice(1, None, 4)
    return TelemetryLog(att_t=tu[att] + 500, att_q=b.q[att], imu_t=tu, imu_accel=b.accel_b,
                        vel_t=tu[velsel] + 1700, vel_n=b.vel_n[velsel], thr_t=tu[esc],
                        thr=b.thrust[esc], thrust_kind="rpm", source="multirate")


def test_streaming_daemon_path_gives_the_same_estimates_csv(vehicle, model, tmp_path) -> None:
    log = _multirate_log()
    res = replay(log, vehicle, model)
    write_outputs(res, tmp_path / "batch")
    stream = stream_log(log, vehicle.estimator_params(), model, vehicle.filter.rate_hz)
    assert len(stream) == len(res.estimates)
    w = np.array([e.wind_n for e in stream])
    np.testing.assert_allclose(w, res.estimates.wind_n, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose([e.sigma_h for e in stream], res.estimates.sigma_h, atol=1e-9,
                               equal_nan=True)
    assert [e.valid for e in stream] == res.estimates.valid.tolist()
    assert res.estimates.valid.sum() > 0.9 * len(stream)
    # the CSV of the streaming path, written the same way, is the same file
    from windd.core.estimator import EstimateBatch
    sb = EstimateBatch(np.array([e.time_us for e in stream]), w,
                       np.array([e.air_rel_n for e in stream]),
                       np.array([e.force_c for e in stream]),
                       np.array([e.sigma_h for e in stream]),
                       np.array([e.sigma_v for e in stream]),
                       np.array([int(e.flags) for e in stream]),
                       np.array([e.valid for e in stream]))
    from windd.evaluation.replay import write_estimates_csv
    write_estimates_csv(tmp_path / "stream.csv", sb)
    assert (tmp_path / "stream.csv").read_text() == (tmp_path / "batch/estimates.csv").read_text()


def test_replay_recovers_the_synthetic_wind_and_writes_outputs(vehicle, model, flight,
                                                              tmp_path) -> None:
    log, truth = flight
    variants = make_variants(["windd-scalar", "windd-nolag"],
                             VariantContext(vehicle, vehicle.estimator_params(), model))
    res = replay(log, vehicle, model, load_truth(truth), variants)
    paths = write_outputs(res, tmp_path)
    names = {p.name for p in paths}
    assert {"estimates.csv", "metrics.json", "timeseries.png", "errors.png",
            "correlation.png", "estimates_windd-scalar.csv"} <= names
    header = (tmp_path / "estimates.csv").read_text().splitlines()[0]
    assert header == ",".join(CSV_COLUMNS)
    m = json.loads((tmp_path / "metrics.json").read_text())
    # steady tunnel at 3 and 5 m/s, the model fitted on the same drag law: within ~0.3 m/s
    for lv in ("3", "5"):
        assert m["windd_by_speed_level"][lv]["speed_h"]["rmse"] < 0.3
        assert m["windd_by_speed_level"][lv]["direction"]["rmse"] < 8.0
    assert set(m["variants"]) == {"windd-scalar", "windd-nolag"}
    data = np.genfromtxt(tmp_path / "estimates.csv", delimiter=",", names=True)
    ok = data["valid"] == 1
    assert np.allclose(np.hypot(data["wind_n"][ok], data["wind_e"][ok]), data["speed_h"][ok],
                       atol=2e-5)


def test_variants_registry_lists_builtins() -> None:
    assert {"windd-vector", "windd-scalar", "windd-hybrid", "windd-nolag"} <= set(
        available_variants())
    with pytest.raises(KeyError, match="known"):
        make_variants(["nope"], None)  # type: ignore[arg-type]


def _replay_args(vehicle_path, model_path, log, out, *extra):
    return ["replay", "--vehicle", str(vehicle_path), "--model", str(model_path), "--log",
            str(log), "--out", str(out), "--no-plots", *extra]


def test_cli_replay_and_its_exit_codes(vehicle, model, flight, tmp_path, capsys) -> None:
    log, truth = flight
    mp = save_model(model, tmp_path / "m.npz")
    assert main(_replay_args(synth.VEHICLE, mp, log, tmp_path / "o", "--truth", str(truth),
                             "--variant", "windd-scalar")) == 0
    assert (tmp_path / "o" / "metrics.json").exists()
    assert main(_replay_args(synth.VEHICLE, mp, tmp_path / "none.csv", tmp_path / "o")) == 66
    assert main(_replay_args(synth.VEHICLE, mp, log, tmp_path / "o", "--truth",
                             str(tmp_path / "nt.csv"))) == 66
    bad = tmp_path / "bad.csv"
    bad.write_text("time_s,wind_n\n1,2\n")
    assert main(_replay_args(synth.VEHICLE, mp, log, tmp_path / "o", "--truth", str(bad))) == 65
    far = synth.write_truth(tmp_path / "far.csv", np.array([9e8, 9.1e8]), np.zeros((2, 3)))
    assert main(_replay_args(synth.VEHICLE, mp, log, tmp_path / "o", "--truth", str(far))) == 65
    assert "overlaps no valid tick" in capsys.readouterr().err
    other = Path(tmp_path / "other.yaml")
    other.write_text(Path(synth.VEHICLE).read_text().replace("name: sim-m300", "name: other"))
    assert main(_replay_args(other, mp, log, tmp_path / "o")) == 78   # model for another name
    cfg = tmp_path / "daemon.yaml"
    cfg.write_text(f"vehicle: {synth.VEHICLE}\nmodel: m.npz\n"
                   "autopilot: {url: 'tcp:127.0.0.1:5760'}\n")  # a config windd run accepts
    assert main(["replay", "--config", str(cfg), "--log", str(log), "--out",
                 str(tmp_path / "c"), "--no-plots"]) == 0
    assert main(["replay", "--log", str(log), "--out", str(tmp_path / "c")]) == 78


def test_replay_reports_the_offset_it_learnt_as_streaming_leaves_it(vehicle, model,
                                                                    tmp_path) -> None:
    # 90 s of turns at 12°/s in a steady wind with a 0.05 m/s² accelerometer offset along x
    from windd.commands.replay import offset_line
    from windd.core.estimator import WindEstimator
    from windd.pipeline.run import align_log, log_estimator_params

    n = 4500
    yaw = (np.radians(12.0) * np.arange(n) * synthetic.DT + np.pi) % (2 * np.pi) - np.pi
    b, _ = synthetic.flight(np.zeros((n, 3)), yaw, np.array([3.0, 1.0, 0.0]))
    b = synth.noisy(b, 5)
    acc = b.accel_b + np.array([0.05, 0.0, 0.0])
    t = b.time_us
    log = TelemetryLog(att_t=t, att_q=b.q, imu_t=t, imu_accel=acc, vel_t=t, vel_n=b.vel_n,
                       thr_t=t, thr=b.thrust, thrust_kind="rpm", source="turns")
    res = replay(log, vehicle, model)
    rec = res.offset
    assert rec is not None and rec["enabled"] and rec["updates"] > 50
    est = WindEstimator(log_estimator_params(vehicle, log), model)
    samples = align_log(log, vehicle.filter.rate_hz)
    for i in range(len(samples)):
        est.step(samples.row(i))
    assert rec == {**est.offset_state().report(), "enabled": True,
                   "b_m_s2": [round(x / vehicle.mass_kg, 5) for x in est.offset_state().b]}
    assert abs(rec["b_m_s2"][0] - 0.05) < 0.02 and abs(rec["b_m_s2"][1]) < 0.02
    write_outputs(res, tmp_path, plots=False)
    assert json.loads((tmp_path / "offset.json").read_text()) == rec
    line = offset_line(rec)
    assert "learnt in" in line and f"{rec['b_n'][0]:+.3f}" in line
    assert not rec["at_bound"] and "BOUND" not in line
    # a bound below the offset holds it there, and the line says so
    tight = dataclasses.replace(vehicle, offset_learning=dataclasses.replace(
        vehicle.offset_learning, bound_n=0.1))
    clipped = replay(log, tight, model).offset
    assert clipped["at_bound"] and clipped["bound_n"] == 0.1
    assert abs(clipped["b_n"][0]) <= 0.2 + 1e-9            # flight constant and wander
    assert "AT ITS BOUND ±0.1 N" in offset_line(clipped)
    # the heading held: nothing learnt, and the line says why
    held = replay(dataclasses.replace(log, att_q=np.tile(b.q[0], (n, 1))), vehicle, model)
    assert held.offset["updates"] == 0
    assert "never turned" in offset_line(held.offset)
