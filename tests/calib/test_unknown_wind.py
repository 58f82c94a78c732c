"""Calibration in an unknown steady wind: the wind and the map from the pattern's
legs alone, and refusals with a suggestion when the legs cannot separate them."""

import json

import numpy as np
import pytest

from tests.calib.pattern_synth import SMALL, pattern_flight
from tests.evaluation.synth import VEHICLE, write_log, write_truth
from windd.calib.unknown_wind import (
    TURBULENT_CV_M_S,
    IdentifiabilityError,
    fit_steady_wind,
    identifiability_problems,
    parse_unknown_steady,
    turbulence_warning,
)
from windd.cli import main
from windd.mission.pattern import PatternSpec
from windd.model_file import load_model

WIND = np.array([2.8, -2.2, 0.0])  # 3.6 m/s towards the south-east... of north: NE-ish


def _points(spec: PatternSpec, wind, rng_seed=0):
    """Per leg/hover of the pattern: mean force in C from the synthetic drag law, ground
    velocity, yaw — what the segment averages would give — with small force noise."""
    from windd import synthetic
    from windd.core import frames
    from windd.mission.pattern import plan_pattern

    rng = np.random.default_rng(rng_seed)
    f, vel, yaw = [], [], []
    for g in plan_pattern(spec).legs:
        d = np.subtract(g.end, g.start)
        dist = np.linalg.norm(d)
        v = np.zeros(3) if dist < 1e-6 else d / dist * g.speed_m_s
        psi = np.radians(g.yaw_deg)
        fe = synthetic.drag((wind - v)[None], np.array([psi]), side=0.05)[0]
        fc = np.r_[frames.ned_to_heading_batch(fe[None, :2], np.array([psi]))[0], fe[2]]
        fc[:2] += (0.15, -0.3)  # body-fixed observer offset (IMU, thrust curve)
        f.append(fc + rng.normal(scale=0.03, size=3))
        vel.append(v)
        yaw.append(psi)
    return np.array(f), np.array(vel), np.array(yaw)


def test_parse_spec() -> None:
    assert parse_unknown_steady("unknown-steady") is None
    assert parse_unknown_steady("Unknown-Steady:120") == 120.0
    assert parse_unknown_steady("still") is False
    with pytest.raises(ValueError, match="window"):
        parse_unknown_steady("unknown-steady:-3")


@pytest.mark.parametrize("wind", [WIND, np.zeros(3)])
def test_pattern_recovers_the_wind(wind) -> None:
    f, vel, yaw = _points(SMALL, wind)
    fit = fit_steady_wind(f, vel, yaw, np.zeros(len(f), int))
    assert np.abs(fit.wind_n[0, :2] - wind[:2]).max() < 0.1
    assert fit.wind_se[0] < 0.1


def test_windows_recover_piecewise_winds() -> None:
    f1, v1, y1 = _points(SMALL, WIND, 1)
    w2 = np.array([-1.0, 3.0, 0.0])
    f2, v2, y2 = _points(SMALL, w2, 2)
    win = np.r_[np.zeros(len(f1), int), np.ones(len(f2), int)]
    fit = fit_steady_wind(np.r_[f1, f2], np.r_[v1, v2], np.r_[y1, y2], win)
    assert np.abs(fit.wind_n[:, :2] - np.array([WIND[:2], w2[:2]])).max() < 0.15


def test_one_heading_is_refused_with_a_suggestion() -> None:
    one = PatternSpec(speeds_m_s=(2.0, 4.0, 6.0), course_step_deg=180.0)  # course 0/180, yaw 0
    f, vel, yaw = _points(one, WIND)
    north = vel[:, 0] > 0.5
    keep = north | (np.hypot(vel[:, 0], vel[:, 1]) < 0.5)  # legs north only, and hovers
    with pytest.raises(IdentifiabilityError) as e:
        fit_steady_wind(f[keep], vel[keep], yaw[keep], np.zeros(int(keep.sum()), int))
    msg = str(e.value)
    assert "courses 0°" in msg
    assert "180°" in msg and "90°" in msg and "270°" in msg  # opposite and perpendicular
    # one line flown both ways: still refused, says which line to add
    with pytest.raises(IdentifiabilityError, match="courses 90° and 270°"):
        fit_steady_wind(f, vel, yaw, np.zeros(len(f), int))


def test_a_fixed_nose_is_refused() -> None:
    """Every line, but the nose always north: a body-fixed force offset is the wind."""
    f, vel, yaw = _points(SMALL, WIND)
    with pytest.raises(IdentifiabilityError, match="nose headings"):
        fit_steady_wind(f, vel, np.zeros_like(yaw), np.zeros(len(f), int))


def test_the_full_pattern_passes_the_geometric_check() -> None:
    f, vel, yaw = _points(PatternSpec(), WIND)
    assert identifiability_problems(vel, yaw, np.zeros(len(f), int)) == []


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("unknown")
    b, wind = pattern_flight(SMALL, WIND, seed=4)
    write_log(d / "wind.csv", b)
    write_truth(d / "truth.csv", b.time_us, wind)
    one = PatternSpec(speeds_m_s=(2.0, 4.0, 6.0), course_step_deg=180.0,
                      vertical_speeds_m_s=(1.0,))
    b1, _ = pattern_flight(one, WIND, seed=5)
    write_log(d / "one.csv", b1)
    bt, _ = pattern_flight(SMALL, _gusty_wind, seed=6)
    write_log(d / "gusty.csv", bt)
    return d


def _gusty_wind(t: np.ndarray) -> np.ndarray:
    """WIND plus a horizontal perturbation redrawn every 12 s (SD 0.5 m/s per axis): each
    leg flies through its own mean turbulence, which a constant wind cannot hold."""
    rng = np.random.default_rng(11)
    gust = rng.normal(scale=0.5, size=(int(t[-1] // 12.0) + 1, 2))
    out = np.broadcast_to(WIND, (len(t), 3)).copy()
    out[:, :2] += gust[(t // 12.0).astype(int)]
    return out


def test_cli_unknown_steady_matches_the_known_truth(logs, capsys) -> None:
    d = logs
    for name, truth in (("known", str(d / "truth.csv")), ("unknown", "unknown-steady")):
        assert main(["calibrate", "--vehicle", str(VEHICLE), "--log", str(d / "wind.csv"),
                     "--truth", truth, "--out", str(d / f"{name}.npz"), "--no-noise-pass"]) == 0
    cap = capsys.readouterr()
    assert "wind (estimated, unknown-steady)" in cap.out
    assert "cross-validated residual" not in cap.err  # steady air: no turbulence warning
    known = load_model(d / "known.npz")
    unknown = load_model(d / "unknown.npz")
    w = unknown.meta["unknown_wind_windows"][0]["wind_n"]
    assert np.abs(np.subtract(w[:2], WIND[:2])).max() < 0.15
    # the two maps agree where both have data (within the CV noise of either)
    f = known.table.f_c
    diff = known.predict(f) - unknown.predict(f)
    assert np.sqrt(np.mean(diff[:, :2] ** 2)) < 0.15
    json.dumps(unknown.meta)  # the windows are recorded as plain JSON


def test_cli_warns_when_the_legs_carry_turbulence(logs, capsys) -> None:
    d = logs
    assert main(["calibrate", "--vehicle", str(VEHICLE), "--log", str(d / "gusty.csv"),
                 "--truth", "unknown-steady", "--out", str(d / "gusty.npz"),
                 "--no-noise-pass"]) == 0
    err = capsys.readouterr().err
    assert "cross-validated residual" in err and "steadier air" in err
    m = load_model(d / "gusty.npz")
    assert m.meta["cv_rms_h_vector"] > TURBULENT_CV_M_S
    assert any("steadier air" in w for w in m.meta["unknown_wind_warnings"])


def test_turbulence_warning_threshold() -> None:
    sp = np.array([0.0, 2.0, 7.0, 9.0, 10.0])
    assert turbulence_warning(0.1, sp) is None
    msg = turbulence_warning(0.35, sp)
    assert "0.35 m/s" in msg and "rests on 2 leg(s)" in msg


def test_cli_refuses_one_heading(logs, capsys) -> None:
    d = logs
    rc = main(["calibrate", "--vehicle", str(VEHICLE), "--log", str(d / "one.csv"),
               "--truth", "unknown-steady", "--out", str(d / "one.npz")])
    err = capsys.readouterr().err
    assert rc == 65
    assert "refused" in err and "add" in err
    assert not (d / "one.npz").exists()


def test_two_unknown_wind_logs_are_aligned_from_the_map(logs, capsys) -> None:
    """A second pattern flight whose accelerometer reads 0.05 m/s² more along body x (0.33 N
    on the 6.5 kg vehicle, another flight's offset): no known zero, so the offset is found
    from the map — the two logs meet half-way, along x."""
    from windd.core.telemetry import SampleBatch
    from windd.synthetic import MASS

    d = logs
    b, _ = pattern_flight(SMALL, WIND, seed=9)
    b = SampleBatch(b.time_us, b.q, b.accel_b + np.array([0.05, 0.0, 0.0]), b.vel_n,
                    b.thrust, b.flags)
    write_log(d / "offset.csv", b)
    args = ["calibrate", "--vehicle", str(VEHICLE), "--log", str(d / "wind.csv"), "--truth",
            "unknown-steady", "--log", str(d / "offset.csv"), "--truth", "unknown-steady",
            "--no-noise-pass"]
    assert main([*args, "--out", str(d / "two.npz")]) == 0
    assert "found from the map" in capsys.readouterr().out
    rec = load_model(d / "two.npz").meta["log_force_offsets_n"]
    assert [w["from"] for w in rec] == ["map", "map"] and all(w["shifted"] for w in rec)
    half = 0.05 * MASS / 2
    assert rec[0]["shift_n"][0] == pytest.approx(half, abs=0.05)
    assert rec[1]["shift_n"][0] == pytest.approx(-half, abs=0.05)
    assert max(abs(w["shift_n"][1]) for w in rec) < 0.05
    assert main([*args, "--out", str(d / "two-raw.npz"), "--no-align-logs"]) == 0
    assert "log_force_offsets_n" not in load_model(d / "two-raw.npz").meta
