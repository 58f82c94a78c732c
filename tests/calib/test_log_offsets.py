"""Aligning the zero-airspeed force of the logs of one calibration (windd.calib.log_offsets)."""

from pathlib import Path

import numpy as np
import pytest

from tests.evaluation import synth
from windd.calib.calibrate import CalibrationOptions, calibrate
from windd.calib.log_offsets import align_by_map, align_log_offsets
from windd.cli import main
from windd.config import load_vehicle
from windd.core.telemetry import SampleBatch
from windd.core.tps import TpsMap
from windd.core.trim import zero_airspeed_force
from windd.model_file import load_model


def test_eligible_logs_move_to_their_common_zero_and_the_others_stay() -> None:
    f = np.array([[0.1, 0.0, 0.0], [1.1, 0.0, 0.0],     # log 0: zero at 0.1
                  [0.3, 0.2, 0.0], [1.3, 0.2, 0.0],     # log 1: zero at (0.3, 0.2)
                  [0.9, 0.9, 0.0], [2.0, 0.0, 0.0]])    # log 2: not eligible
    ar = np.array([[0, 0, 0], [2, 0, 0], [0, 0, 0], [2, 0, 0], [0, 0, 0], [3, 0, 0]], float)
    li = np.array([0, 0, 1, 1, 2, 2])
    out, off = align_log_offsets(f, ar, li, [True, True, False])
    np.testing.assert_allclose(off.shift_n[0], [0.1, 0.1, 0.0])
    np.testing.assert_allclose(off.shift_n[1], [-0.1, -0.1, 0.0])
    np.testing.assert_allclose(off.shift_n[2], 0.0)
    np.testing.assert_allclose(out[[0, 2]], [[0.2, 0.1, 0.0]] * 2)   # one common zero
    np.testing.assert_allclose(out[4:], f[4:])
    assert off.shifted.tolist() == [True, True, False]
    assert off.zero_points.tolist() == [1, 1, 1]


def test_one_log_with_a_zero_is_not_shifted() -> None:
    f = np.array([[0.1, 0.0, 0.0], [1.1, 0.0, 0.0]])
    ar = np.array([[0, 0, 0], [2, 0, 0]], float)
    out, off = align_log_offsets(f, ar, np.array([0, 1]), [True, True])
    np.testing.assert_array_equal(out, f)
    assert not off.shifted.any()


def _drag_map_points(offsets: list[tuple[float, float]], n: int = 60, seed: int = 3):
    """Points of logs flown with the given horizontal force offsets (N) on an anisotropic
    drag law A = (√|f| · (1.6, 1.3)) in the force's direction, forces over 0–4 N in every
    direction (the yaw turns the airflow through the body)."""
    rng = np.random.default_rng(seed)
    f_true, li = [], []
    for j in range(len(offsets)):
        r = rng.uniform(0.0, 4.0, n)
        th = rng.uniform(-np.pi, np.pi, n)
        f_true.append(np.c_[r * np.cos(th), r * np.sin(th), np.zeros(n)])
        li.append(np.full(n, j))
    f_true, li = np.vstack(f_true), np.concatenate(li)
    mag = np.sqrt(np.hypot(f_true[:, 0], f_true[:, 1]))
    th = np.arctan2(f_true[:, 1], f_true[:, 0])
    ar = np.c_[1.6 * mag * np.cos(th), 1.3 * mag * np.sin(th), np.zeros(len(li))]
    f_meas = f_true + np.c_[np.asarray(offsets)[li], np.zeros(len(li))]
    return f_meas, ar, li


def _tps_fit(f: np.ndarray, ar: np.ndarray):
    tps = TpsMap(f[:, :2], ar[:, :2], 1e-4)
    return lambda q: tps(np.asarray(q)[:, :2])


def test_map_alignment_recovers_each_logs_offset_relative_to_their_mean() -> None:
    offsets = [(0.15, -0.05), (-0.1, 0.12), (0.04, 0.02)]
    f, ar, li = _drag_map_points(offsets)
    out, shift = align_by_map(f, ar, li, [True, True, True], _tps_fit)
    want = -(np.asarray(offsets) - np.mean(offsets, axis=0))
    np.testing.assert_allclose(shift[:, :2], want, atol=0.02)
    np.testing.assert_allclose(shift[:, 2], 0.0)
    np.testing.assert_allclose(out[:, :2], f[:, :2] + shift[li, :2])


def test_map_alignment_moves_only_the_free_logs_onto_the_fixed_ones() -> None:
    offsets = [(0.0, 0.0), (0.2, -0.1)]
    f, ar, li = _drag_map_points(offsets)
    out, shift = align_by_map(f, ar, li, [False, True], _tps_fit)
    np.testing.assert_allclose(shift[0], 0.0)
    np.testing.assert_allclose(shift[1, :2], [-0.2, 0.1], atol=0.02)
    np.testing.assert_array_equal(out[li == 0], f[li == 0])


def test_map_alignment_leaves_a_lone_or_tiny_log_alone() -> None:
    f, ar, li = _drag_map_points([(0.2, 0.0)])
    out, shift = align_by_map(f, ar, li, [True], _tps_fit)   # nothing to align it to
    assert not shift.any() and np.array_equal(out, f)
    f, ar, li = _drag_map_points([(0.0, 0.0), (0.2, 0.0)])
    keep = (li == 0) | (np.arange(len(li)) % 10 == 0)         # log 1 keeps 6 points
    out, shift = align_by_map(f[keep], ar[keep], li[keep], [False, True], _tps_fit)
    assert not shift.any()


OFFSET_M_S2 = 0.08
"""The vertical sweep's accelerometer reads this much more along body x: 0.52 N of force on
the 6.5 kg vehicle, about the synthetic airframe's drag at 1 m/s (0.48 N) — another
flight's offset, as large relative to the drag as the simulator's worst (0.27 N at 0.25)."""


@pytest.fixture(scope="module")
def two_flights(tmp_path_factory) -> Path:
    """A tunnel sweep and a vertical sweep flown with another accelerometer offset."""
    d = tmp_path_factory.mktemp("offsets")
    b, wind = synth.tunnel_sweep(speeds=(0.0, 1.0, 2.0, 4.0, 6.0), yaw_step_deg=45.0, seed=7)
    synth.write_log(d / "tunnel.csv", b)
    synth.write_truth(d / "tunnel_truth.csv", b.time_us, wind)
    bv, _ = synth.vertical_sweep(seed=8)
    bv = SampleBatch(bv.time_us, bv.q, bv.accel_b + np.array([OFFSET_M_S2, 0.0, 0.0]),
                     bv.vel_n, bv.thrust, bv.flags)
    synth.write_log(d / "vertical.csv", bv)
    return d


def _sources(d: Path) -> list:
    return [(d / "tunnel.csv", d / "tunnel_truth.csv"), (d / "vertical.csv", "still")]


def _trimmed_error_at(result, speed: float) -> float:
    """RMS speed error (m/s) of the model on the tunnel log's own ``speed`` level, read as a
    trimmed flight would be: forces relative to that log's zero, placed at the map's zero."""
    p, m = result.points, result.model
    sp = np.hypot(p.ar_c[:, 0], p.ar_c[:, 1])
    tun = p.log_index == 0
    zero = p.f_c[tun & (sp < 0.3)].mean(axis=0)
    sel = tun & (np.abs(sp - speed) < 0.2)
    pred = m.predict(p.f_c[sel] - zero + zero_airspeed_force(m), "vector")
    return float(np.sqrt(np.mean((np.hypot(pred[:, 0], pred[:, 1]) - speed) ** 2)))


def test_aligned_logs_remove_the_zero_plateau(two_flights: Path) -> None:
    vehicle = load_vehicle(synth.VEHICLE)
    res = {al: calibrate(vehicle, _sources(two_flights),
                         CalibrationOptions(noise_pass=False, align_logs=al))
           for al in (True, False)}
    shift = res[True].log_offsets.shift_n
    # the two logs meet half-way: ∓0.26 N along x (C = the heading frame; level flight)
    assert shift[1, 0] == pytest.approx(-0.26, abs=0.04)
    assert shift[0, 0] == pytest.approx(0.26, abs=0.04)
    assert np.abs(shift[:, 1]).max() < 0.04
    # Unaligned, the map's zero is a plateau as wide as the offset: 1 m/s reads low.
    aligned, raw = (_trimmed_error_at(res[k], 1.0) for k in (True, False))
    assert aligned < 0.15 < 0.2 < raw, (aligned, raw)


def test_cli_prints_and_records_the_offsets(two_flights: Path, capsys) -> None:
    d = two_flights
    args = ["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(d / "tunnel.csv"),
            "--truth", str(d / "tunnel_truth.csv"), "--log", str(d / "vertical.csv"),
            "--truth", "still", "--no-noise-pass"]
    assert main([*args, "--out", str(d / "aligned.npz")]) == 0
    assert f"log offset: {d / 'vertical.csv'}: shifted -0.2" in capsys.readouterr().out
    m = load_model(d / "aligned.npz")
    rec = {Path(w["log"]).name: w for w in m.meta["log_force_offsets_n"]}
    assert rec["vertical.csv"]["shifted"] and rec["vertical.csv"]["zero_points"] >= 1
    assert main([*args, "--out", str(d / "raw.npz"), "--no-align-logs"]) == 0
    assert "log offset" not in capsys.readouterr().out
    assert "log_force_offsets_n" not in load_model(d / "raw.npz").meta


def test_cli_cv_levels_is_recorded_and_reported(two_flights: Path, capsys) -> None:
    d = two_flights
    assert main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(d / "tunnel.csv"),
                 "--truth", str(d / "tunnel_truth.csv"), "--out", str(d / "levels.npz"),
                 "--no-noise-pass", "--cv", "levels", "--report", str(d / "report")]) == 0
    assert "levels CV over 5 folds" in capsys.readouterr().out   # 0, 1, 2, 4, 6 m/s
    assert load_model(d / "levels.npz").meta["cv"] == "levels"
    assert (d / "report" / "report.json").exists()
