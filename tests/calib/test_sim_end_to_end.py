"""calibrate → replay on the simulated vehicle, through real .tlog files.

Calibration: tunnel-sweep-short (0/2/4/6/8 m/s, yaw every 45°) + vertical-sweep (climbs and
descents 1–5 m/s, still air). Validation: the first 150 s after the opening turn of
tunnel-validation (0–5 m/s at a
fixed 30° heading, which is not one of the calibration headings).

Tolerances (stated, and why):
* on the calibration flights, every steady segment's mean error lies within 2.5 σ on each
  axis and ≥ 85 % of steady ticks within ±2σ_h: the model reproduces its own training
  flights within the σ it reports;
* on the validation flight at 4–5 m/s: speed RMSE ≤ 0.8 m/s with error SD ≤ 0.2 m/s,
  direction RMSE ≤ 8°, vertical RMSE ≤ 0.5 m/s. The simulator gives every flight its own
  observer force bias (≈ 0.3 N horizontal, ≈ 0.8 N vertical between calibration and
  validation flights, cf. the paper's −0.2…−1.9 N) and the 30° heading lies between the
  45° calibration headings; the resulting speed *bias* (≈ 0.6 m/s at 4 m/s for seed 3)
  dominates the validation error and is not covered by σ (a known gap, see the report).
"""

import json

import numpy as np
import pytest

from tests.evaluation.synth import VEHICLE
from windd.calib.dataset import prepare_log
from windd.cli import main
from windd.config import load_vehicle
from windd.model_file import load_model
from windd.pipeline.run import estimate
from windd.sim.scenarios import ROTATION_END_S


@pytest.fixture(scope="module")
def flights(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    for name, extra in (("tunnel-sweep-short", []), ("vertical-sweep", []),
                        ("tunnel-validation", ["--duration",
                                               str(ROTATION_END_S + 150.0)])):
        assert main(["sim", name, "--out", str(d / name), "--seed", "3", *extra]) == 0
    model = d / "model.npz"
    assert main(["calibrate", "--vehicle", str(VEHICLE),
                 "--log", str(d / "tunnel-sweep-short/flight.tlog"),
                 "--truth", str(d / "tunnel-sweep-short/truth.csv"),
                 "--log", str(d / "vertical-sweep/flight.tlog"),
                 "--truth", str(d / "vertical-sweep/truth.csv"),
                 "--out", str(model), "--report", str(d / "report")]) == 0
    return d, model


def test_model_reproduces_its_calibration_flights_within_sigma(flights) -> None:
    d, model_path = flights
    vehicle = load_vehicle(VEHICLE)
    model = load_model(model_path, vehicle=vehicle.name)
    for name in ("tunnel-sweep-short", "vertical-sweep"):
        data = prepare_log(d / name / "flight.tlog", d / name / "truth.csv", vehicle)
        e = estimate(data.samples, vehicle.estimator_params(), model)
        err = e.wind_n - data.truth_wind
        inside = []
        for s in data.segments:
            sl = slice(s.start, s.stop)
            ok = e.valid[sl]
            sig = np.r_[e.sigma_h[sl][ok].mean(), e.sigma_h[sl][ok].mean(),
                        e.sigma_v[sl][ok].mean()]
            assert (np.abs(err[sl][ok].mean(axis=0)) <= 2.5 * sig).all(), (name, s)
            inside.append(np.abs(err[sl][ok, :2]) <= 2 * e.sigma_h[sl][ok, None])
        assert np.concatenate(inside).mean() >= 0.85


def test_replay_on_validation_flight_recovers_the_tunnel_wind(flights, tmp_path) -> None:
    d, model = flights
    v = d / "tunnel-validation"
    assert main(["replay", "--vehicle", str(VEHICLE), "--model", str(model), "--log",
                 str(v / "flight.tlog"), "--truth", str(v / "truth.csv"), "--out",
                 str(tmp_path), "--variant", "windd-vector"]) == 0
    m = json.loads((tmp_path / "metrics.json").read_text())
    for lv in ("4", "5"):
        r = m["windd_by_speed_level"][lv]
        assert r["speed_h"]["rmse"] <= 0.8, (lv, r["speed_h"])
        assert r["speed_h"]["sd"] <= 0.2, (lv, r["speed_h"])
        assert r["direction"]["rmse"] <= 8.0, (lv, r["direction"])
        assert r["vertical"]["rmse"] <= 0.5, (lv, r["vertical"])
    assert m["windd"]["speed_h"]["r"] > 0.95
    assert "windd-vector" in m["variants"]
    rep = json.loads((d / "report" / "report.json").read_text())
    assert rep["points"] >= 40
    assert rep["coverage"]["missing_levels_m_s"] == [1, 3, 5, 7]
