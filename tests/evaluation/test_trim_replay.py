"""windd replay --bias-trim: a marked still-air hover trims the force offset as the daemon
does; before the mark's end the estimates are the untrimmed replay's."""

import json

import numpy as np
import pytest

from tests.evaluation import synth
from windd.cli import main
from windd.core.estimator import WindEstimator
from windd.core.telemetry import SampleBatch
from windd.evaluation.replay import replay
from windd.evaluation.trim_replay import TrimMark, estimate_with_trims
from windd.model_file import save_model

OFFSET_MS2 = np.array([0.05, -0.04, 0.06])  # accelerometer offset of the "next flight", FRD


def _offset(b: SampleBatch, d: np.ndarray) -> SampleBatch:
    return SampleBatch(b.time_us, b.q, b.accel_b + d, b.vel_n, b.thrust, b.flags)


@pytest.fixture(scope="module")
def flights():
    """The same tunnel flight (still air for the first 44 s, then 3 and 5 m/s) without and
    with an accelerometer offset the model does not know."""
    b, wind = synth.tunnel_sweep(speeds=(0.0, 3.0, 5.0), yaw_step_deg=90.0, seed=3)
    return b, _offset(b, OFFSET_MS2), wind


def _mark(b: SampleBatch, a: float, z: float) -> TrimMark:
    t0 = b.time_us[0] / 1e6
    return TrimMark(t0 + a, t0 + z)


def _speed_rmse(est, wind, sel):
    e = np.hypot(*(est.wind_n[sel, :2] - wind[sel, :2]).T)
    return float(np.sqrt(np.mean(e**2)))


def test_trim_measures_the_new_offset_and_removes_its_error(vehicle, model, flights) -> None:
    clean, off, wind = flights
    p = vehicle.estimator_params()
    mark = _mark(clean, 3.0, 30.0)
    _, ref = estimate_with_trims(clean, p, model, [mark])
    est, applied = estimate_with_trims(off, p, model, [mark])
    assert applied[0].result.accepted, applied[0].result.reason
    # the trim is the offset's force (m δ, the heading frame is the body's when level) on
    # top of whatever the clean flight needs
    expect = p.mass_kg * OFFSET_MS2
    got = np.subtract(applied[0].result.trim_n, ref[0].result.trim_n)
    assert np.abs(got - expect).max() < 0.03, (got, expect)
    t = (est.time_us - est.time_us[0]) / 1e6
    windy = est.valid & (t > 50) & (np.hypot(wind[:, 0], wind[:, 1]) > 2.5)
    untrimmed = WindEstimator(p, model).run_batch(off)
    clean_err = _speed_rmse(WindEstimator(p, model).run_batch(clean), wind, windy)
    assert _speed_rmse(untrimmed, wind, windy) > clean_err + 0.05
    assert _speed_rmse(est, wind, windy) < clean_err + 0.03
    # before the switch: the untrimmed estimates, to the batch/streaming tolerance
    before = est.time_us < applied[0].from_us
    assert applied[0].from_us > mark.end_s * 1e6
    np.testing.assert_allclose(est.wind_n[before], untrimmed.wind_n[before], atol=1e-9)
    assert (est.valid == untrimmed.valid).all()


def test_a_mark_over_changing_wind_is_refused_and_nothing_changes(vehicle, model,
                                                                  flights) -> None:
    _, off, _ = flights
    p = vehicle.estimator_params()
    t_end = (off.time_us[-1] - off.time_us[0]) / 1e6
    marks = [_mark(off, 40.0, 60.0), _mark(off, t_end + 10, t_end + 30)]
    est, applied = estimate_with_trims(off, p, model, marks)
    assert not applied[0].result.accepted and "not steady" in applied[0].result.reason
    assert "outside the log" in applied[1].result.reason
    np.testing.assert_allclose(est.wind_n, WindEstimator(p, model).run_batch(off).wind_n,
                               atol=1e-9, equal_nan=True)
    with pytest.raises(ValueError, match="overlap"):
        estimate_with_trims(off, p, model, [_mark(off, 3, 30), _mark(off, 20, 40)])


@pytest.mark.parametrize("text", ["5", "a:b", "9:3", "1:2:3", "nan:4"])
def test_bad_marks_are_refused_with_the_expected_form(text) -> None:
    with pytest.raises(ValueError, match=r"START:END|END must"):
        TrimMark.parse(text)


def test_cli_writes_trims_json_and_refuses_bad_use(tmp_path, vehicle, model, flights,
                                                   capsys) -> None:
    _, off, wind = flights
    log = synth.write_log(tmp_path / "f.csv", off)
    truth = synth.write_truth(tmp_path / "truth.csv", off.time_us, wind)
    mp = tmp_path / "m.npz"
    save_model(model, mp)
    t0 = off.time_us[0] / 1e6
    args = ["replay", "--vehicle", str(synth.VEHICLE), "--model", str(mp), "--log", str(log),
            "--truth", str(truth), "--out", str(tmp_path / "o"), "--no-plots"]
    assert main([*args, "--bias-trim", f"{t0 + 3}:{t0 + 30}"]) == 0
    trims = json.loads((tmp_path / "o" / "trims.json").read_text())
    assert trims[0]["accepted"] and trims[0]["from_s"] > t0 + 30
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert m["bias_trims"] == trims
    assert "bias trim" in capsys.readouterr().out
    assert main([*args, "--bias-trim", "3"]) == 2
    assert "START:END" in capsys.readouterr().err
    no_model = [a for a in args if a not in ("--model", str(mp))]
    assert main([*no_model, "--bias-trim", "3:30"]) == 2
    res = replay(log, vehicle, model, trims=[TrimMark(t0 + 40, t0 + 60)])
    assert res.trims and not res.trims[0]["accepted"]
    assert any("not applied" in w for w in res.warnings)
