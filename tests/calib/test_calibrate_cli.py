"""windd calibrate on synthetic CSV logs: the model it writes, the report, and bad inputs."""

import json
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from tests.evaluation import synth
from windd.cli import main
from windd.config import load_vehicle
from windd.core.estimator import WindEstimator
from windd.model_file import load_model, save_model
from windd.pipeline.run import align_log, read_vehicle_log


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("cal")
    b, wind = synth.tunnel_sweep(seed=0)
    bv, _ = synth.vertical_sweep()
    return {
        "tunnel": synth.write_log(d / "tunnel.csv", b),
        "truth": synth.write_truth(d / "tunnel_truth.csv", b.time_us, wind),
        "vertical": synth.write_log(d / "vertical.csv", bv),
        "dir": d,
    }


def _cal(logs, out, *extra):
    return main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(logs["tunnel"]),
                 "--truth", str(logs["truth"]), "--log", str(logs["vertical"]), "--truth",
                 "still", "--out", str(out), *extra])


def test_calibrate_writes_the_model_the_daemon_loads(logs, tmp_path, capsys) -> None:
    out = tmp_path / "m.npz"
    assert _cal(logs, out, "--report", str(tmp_path / "rep")) == 0
    vehicle = load_vehicle(synth.VEHICLE)
    model = load_model(out, vehicle=vehicle.name)           # exactly what the daemon calls
    # Round trip through the model-file format is lossless: same arrays, same metadata.
    created = datetime.fromisoformat(model.meta["created"])
    again = load_model(save_model(model, tmp_path / "again.npz", created=created),
                       vehicle=vehicle.name)
    a1, m1 = model.to_arrays()
    a2, m2 = again.to_arrays()
    assert a1.keys() == a2.keys()
    for k in a1:
        np.testing.assert_array_equal(a1[k], a2[k])
    assert json.dumps(m1, sort_keys=True) == json.dumps(m2, sort_keys=True)
    # It has the noise pass's tables, and the points of 5 speeds × 8 headings + vertical.
    assert model.meta["sigma_source"] == "held-out estimates"
    assert model.meta["held_out"]["ticks"] > 1000
    held = model.meta["held_out"]
    forms = [k[len("kappa_h_"):] for k in held if k.startswith("kappa_h_")]
    assert forms and all(held[f"lag_rms_h_{f}_m_s"] >= 0 for f in forms)  # each form's own
    assert len(model.table.f_c) >= 5 * 8
    assert model.meta["calibration_logs"][1]["truth"] == "still"
    # Same estimates as the model that came out of the fit (loaded model used by the daemon).
    samples = align_log(read_vehicle_log(logs["tunnel"], vehicle), vehicle.filter.rate_hz)
    e1 = WindEstimator(vehicle.estimator_params(), model).run_batch(samples)
    e2 = WindEstimator(vehicle.estimator_params(), again).run_batch(samples)
    np.testing.assert_array_equal(e1.wind_n, e2.wind_n)
    rep = tmp_path / "rep"
    for name in ("report.txt", "report.json", "coverage.png", "surface.png"):
        assert (rep / name).stat().st_size > 0
    data = json.loads((rep / "report.json").read_text())
    assert data["coverage"]["missing_levels_m_s"] == [1, 3, 5, 7]
    assert data["form"] in ("scalar", "hybrid")
    text = (rep / "report.txt").read_text()
    assert "λ" in text and "K =" in text and "coverage gaps" in text


def test_mismatched_log_and_truth_counts_is_usage_error(logs, tmp_path) -> None:
    assert main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(logs["tunnel"]),
                 "--log", str(logs["vertical"]), "--truth", "still", "--out",
                 str(tmp_path / "m.npz")]) == 2


def test_missing_truth_columns_exit_65(logs, tmp_path, capsys) -> None:
    bad = tmp_path / "t.csv"
    bad.write_text("time_s,wind_n,wind_e\n0,0,0\n1,0,0\n")
    rc = main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(logs["tunnel"]),
               "--truth", str(bad), "--out", str(tmp_path / "m.npz")])
    assert rc == 65
    assert "wind_d" in capsys.readouterr().err


def test_truth_not_covering_the_log_exit_65(logs, tmp_path, capsys) -> None:
    short = tmp_path / "short.csv"
    rows = np.loadtxt(logs["truth"], delimiter=",", skiprows=1)
    synth.write_truth(short, rows[:1000, 0] * 1e6, rows[:1000, 1:4])
    rc = main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(logs["tunnel"]),
               "--truth", str(short), "--out", str(tmp_path / "m.npz")])
    assert rc == 65
    assert "truth covers" in capsys.readouterr().err
    assert not (tmp_path / "m.npz").exists()


def test_a_dynamic_flight_calibrates_time_resolved_and_steady_mode_refuses_it(
        logs, tmp_path, capsys) -> None:
    # A flight whose velocity never holds still, in still air: no steady segment at all.
    n = 3000
    t = np.arange(n) * 0.02
    vel = np.c_[2 * np.sin(t / 2), 2 * np.cos(t / 3), np.zeros(n)]
    from windd import synthetic

    b, _ = synthetic.flight(vel, 0.5 * np.sin(t), np.zeros(3))
    log = synth.write_log(tmp_path / "wobble.csv", synth.noisy(b, 3))
    base = ["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(log), "--truth",
            "still", "--out", str(tmp_path / "m.npz")]
    assert main([*base, "--points", "steady"]) == 65
    err = capsys.readouterr().err
    assert "steady segment" in err and "0 point(s) (steady" in err
    assert main(base) == 0                      # the default takes the whole flight
    out = capsys.readouterr().out
    assert f"log: {log}: " in out and "(time, " in out
    m = load_model(tmp_path / "m.npz")
    assert m.meta["calibration_logs"][0]["mode"] == "time"
    assert m.meta["cv"] == "blocks" and m.frame == "body" and m.vertical_axis == "body"
    assert "vertical along the body z axis" in out


def test_the_vertical_axis_follows_the_frame_and_body_needs_the_body_frame(
        logs, tmp_path, capsys) -> None:
    assert _cal(logs, tmp_path / "h.npz", "--frame", "heading", "--no-noise-pass") == 0
    assert load_model(tmp_path / "h.npz").vertical_axis == "ned"
    assert "vertical NED" in capsys.readouterr().out
    assert _cal(logs, tmp_path / "n.npz", "--vertical-axis", "ned", "--no-noise-pass") == 0
    m = load_model(tmp_path / "n.npz")
    assert (m.frame, m.vertical_axis) == ("body", "ned")
    capsys.readouterr()
    assert _cal(logs, tmp_path / "x.npz", "--frame", "heading", "--vertical-axis", "body") == 2
    assert "--vertical-axis body needs --frame body" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def test_missing_files_exit_66_and_bad_vehicle_exit_78(logs, tmp_path) -> None:
    base = ["calibrate", "--vehicle", str(synth.VEHICLE), "--out", str(tmp_path / "m.npz")]
    assert main([*base, "--log", str(tmp_path / "nope.csv"), "--truth", "still"]) == 66
    assert main([*base, "--log", str(logs["tunnel"]), "--truth", str(tmp_path / "no.csv")]) == 66
    veh = tmp_path / "v.yaml"
    veh.write_text(Path(synth.VEHICLE).read_text().replace("mass_kg: 6.5", "mass_kg: -1"))
    assert main(["calibrate", "--vehicle", str(veh), "--log", str(logs["tunnel"]), "--truth",
                 "still", "--out", str(tmp_path / "m.npz")]) == 78
