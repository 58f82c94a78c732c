"""tools/bench_accuracy.py --quick end to end: simulator → calibrate → replay → tables."""

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from tests import subproc

ROOT = Path(__file__).resolve().parents[2]
QUICK_LIMIT_S = 1500.0
pytestmark = pytest.mark.timeout(QUICK_LIMIT_S + 60)  # the module fixture runs the benchmark


@pytest.fixture(scope="module")
def quick(tmp_path_factory: pytest.TempPathFactory) -> dict:
    work = tmp_path_factory.mktemp("bench")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    # In its own process group, killed whole on a timeout: no orphaned workers. The limit
    # is generous (≈ 5× a quiet 2-core machine's run): a slow machine must still pass.
    r = subproc.run([sys.executable, str(ROOT / "tools" / "bench_accuracy.py"), "--quick",
                     "--seeds", "1", "--jobs", "2", "--work", str(work)], timeout=QUICK_LIMIT_S,
                    env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = r.stdout.strip().splitlines()
    return {"json": json.loads(lines[-1]), "text": r.stdout}


@pytest.mark.slow
def test_quick_run_prints_every_table_and_one_json_line(quick: dict) -> None:
    text, js = quick["text"], quick["json"]
    for title in ("Wind tunnel validation", "Outdoor hover", "Indoor figure-eight",
                  "Indoor fast translation", "Outdoor circle", "extended free flight"):
        assert title in text
    for row in ("windd scalar TPS", "windd vector TPS", "no lag matching", "windd hybrid TPS",
                "quasi-static tilt", "global polynomial", "drag coefficients",
                "proposed (paper)"):
        assert row in text
    res = js["results"]
    assert set(js["scenarios"]) <= set(res["windd vector TPS"])
    tun = res["windd vector TPS"]["tunnel-validation"]
    assert set(tun) == {"0", "1", "5", "9", "10"}
    assert js["paper"]["tunnel-validation"]["proposed (paper)"]["10"] == [0.06, 3.6]


@pytest.mark.slow
def test_lag_matching_helps_in_dynamic_flight(quick: dict) -> None:
    res = quick["json"]["results"]
    for sc in ("indoor-figure8", "indoor-translation"):
        on = res["windd vector TPS"][sc]["speed_rmse"][0]
        off = res["windd vector TPS, no lag matching"][sc]["speed_rmse"][0]
        assert on < off, sc


# In this quick configuration (tunnel-sweep-short calibration, one seed) every validation
# flight draws its own sensor errors, so its force offset (IMU turn-on offset, the attitude
# estimate's level error) is one no calibration has seen: at low airspeed that offset over
# the drag slope is the wind error (issue 15). windd hybrid TPS (the compared row) loses only
# figures the offset dominates: there the still-air trim, which removes the offset, cuts
# windd's own error at least OFFSET_DOMINATED times — or it is a near tie (NEAR_TIE). A
# loss anywhere else (or on a figure without a trimmed row) fails. The full benchmark
# (tools/bench_accuracy.py --seeds 5) is the figure of record.
OFFSET_DOMINATED = 2.0
NEAR_TIE = (1.25, {"dir_rmse": 1.0, "speed_rmse": 0.05})
"""A loss within this of the baseline (ratio, then absolute slack per metric: deg, m/s) is
a tie a one-seed quick run cannot tell apart."""


def _figure(results: dict, row: str, figure: str) -> float | None:
    """Mean of ``figure`` ("scenario/level/metric" or "scenario/metric") in ``row``."""
    node = results.get(row, {})
    for part in figure.split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node[0]


@pytest.mark.slow
def test_windd_loses_only_where_the_flights_own_offset_dominates(quick: dict) -> None:
    js = quick["json"]
    losses = js["windd_losses"]
    assert js["windd_losses_by_row"]["windd hybrid TPS"] == losses
    res = js["results"]
    for loss in losses:
        figure, baseline = loss.split(" vs ")
        untrimmed = _figure(res, "windd hybrid TPS", figure)
        trimmed = _figure(res, "windd hybrid TPS, still-air trim", figure)
        theirs = _figure(res, baseline, figure)
        assert untrimmed is not None and trimmed is not None and theirs is not None, loss
        ratio, slack = NEAR_TIE
        tie = untrimmed <= ratio * theirs + slack[figure.rsplit("/", 1)[-1]]
        assert tie or trimmed * OFFSET_DOMINATED <= untrimmed, (loss, untrimmed, trimmed,
                                                                 theirs)


@pytest.mark.slow
def test_hybrid_form_keeps_the_vector_speed(quick: dict) -> None:
    """The hybrid form's speed is the vector TPS's: only the direction changes."""
    res = quick["json"]["results"]
    for sc in ("outdoor-hover", "outdoor-free"):
        v = res["windd vector TPS"][sc]["vehicle"]["speed_rmse"][0]
        h = res["windd hybrid TPS"][sc]["vehicle"]["speed_rmse"][0]
        assert abs(h - v) < 0.02, sc


def test_pattern_ratios_flag_any_figure_beyond_the_allowed_ratio() -> None:
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_accuracy as ba

    ref = {"outdoor-hover": {"vehicle": {"speed_rmse": [0.20, 0.01], "dir_rmse": [4.0, 1]}},
           "indoor-figure8": {"speed_rmse": [0.30, 0.0], "dir_rmse": [20.0, 0.0]}}
    still, wind, _ = list(ba.PATTERN_ROWS)
    agg = {ba.REFERENCE_ROW: ref,
           still: {"outdoor-hover": {"vehicle": {"speed_rmse": [0.21, 0], "dir_rmse": [4.2, 0]}},
                   "indoor-figure8": {"speed_rmse": [0.32, 0], "dir_rmse": [99.0, 0]}},
           wind: {"outdoor-hover": {"vehicle": {"speed_rmse": [0.26, 0], "dir_rmse": [4.1, 0]}},
                  "indoor-figure8": {"speed_rmse": [0.31, 0], "dir_rmse": [1.0, 0]}}}
    r = ba.pattern_ratios(agg, ["outdoor-hover", "indoor-figure8"])
    assert r[still]["within"]  # direction in still air is not compared
    assert "indoor-figure8/dir_rmse" not in r[still]["ratios"]
    assert not r[wind]["within"] and r[wind]["worst"] == "outdoor-hover/vehicle/speed_rmse"
    assert abs(r[wind]["worst_ratio"] - 1.3) < 1e-9


def test_pattern_ratio_beyond_the_allowed_passes_only_within_one_standard_error() -> None:
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_accuracy as ba

    still, *_ = list(ba.PATTERN_ROWS)
    key = ("tunnel-validation", "0", "speed_rmse")

    def seeds(ref: list[float], mine: list[float]) -> list[dict]:
        return [{ba.REFERENCE_ROW: {key[0]: {key[1]: {key[2]: r}}},
                 still: {key[0]: {key[1]: {key[2]: m}}}} for r, m in zip(ref, mine, strict=True)]

    def judge(ref: list[float], mine: list[float]) -> dict:
        per = seeds(ref, mine)
        return ba.pattern_ratios(ba.aggregate(per), ["tunnel-validation"], per)[still]

    noisy = judge([0.50, 0.10, 0.93], [0.26, 0.22, 1.47])   # ratio 1.27, spread ±0.4
    assert noisy["worst_ratio"] > 1.2 and noisy["within"]
    assert noisy["noise_floor"] == ["tunnel-validation/0/speed_rmse"]
    steady = judge([0.10, 0.11, 0.12], [0.13, 0.14, 0.16])  # 1.3× on every seed
    assert not steady["within"] and steady["noise_floor"] == []
    # without the per-seed results only the ratio of means counts
    per = seeds([0.50, 0.10, 0.93], [0.26, 0.22, 1.47])
    assert not ba.pattern_ratios(ba.aggregate(per), ["tunnel-validation"])[still]["within"]


def test_a_loss_is_beyond_noise_only_when_the_paired_difference_is_consistent() -> None:
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_accuracy as ba

    row, poly, drag = ba.COMPARED_ROW, "global polynomial (Yu 2024)", "drag coefficients"
    sc, lv = "tunnel-validation", "0"

    def per(mine: list[float], p: list[float], d: list[float]) -> list[dict]:
        return [{m: {sc: {lv: {"speed_rmse": x}}} for m, x in ((row, a), (poly, b), (drag, c))}
                for a, b, c in zip(mine, p, d, strict=True)]

    # against the polynomial windd loses on the mean only by one noisy seed; against the
    # drag model it loses on every seed
    seeds = per([0.20, 0.90, 0.30], [0.40, 0.35, 0.35], [0.15, 0.80, 0.25])
    agg = ba.aggregate(seeds)
    beats = ba.comparisons(agg, [poly, drag], [sc], row)
    assert beats == {f"{sc}/{lv}/speed_rmse": {poly: False, drag: False}}
    assert ba.losses_beyond_noise(seeds, beats, row) == [f"{sc}/{lv}/speed_rmse vs {drag}"]


def test_deployment_ratios_take_the_trimmed_rows_where_the_flight_starts_in_still_air() -> None:
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_accuracy as ba

    still, *_ = list(ba.PATTERN_ROWS)
    ref, ref_t = ba.REFERENCE_ROW, ba.REFERENCE_ROW + ba.TRIM
    agg = {ref: {"indoor-figure8": {"vert_rmse": [0.05, 0]},
                 "outdoor-hover": {"vehicle": {"speed_rmse": [0.20, 0]}}},
           still: {"indoor-figure8": {"vert_rmse": [0.08, 0]},      # 1.6× untrimmed
                   "outdoor-hover": {"vehicle": {"speed_rmse": [0.21, 0]}}},
           ref_t: {"indoor-figure8": {"vert_rmse": [0.040, 0]}},
           still + ba.TRIM: {"indoor-figure8": {"vert_rmse": [0.042, 0]}}}
    untrimmed = ba.pattern_ratios(agg, ["indoor-figure8", "outdoor-hover"])
    trimmed = ba.pattern_ratios(agg, ["indoor-figure8"], None, ba.TRIM)
    assert not untrimmed[still]["within"]
    assert set(trimmed) == {still + ba.TRIM}
    assert abs(trimmed[still + ba.TRIM]["ratios"]["indoor-figure8/vert_rmse"] - 1.05) < 1e-9
    deploy = ba.deployment_ratios(untrimmed, trimmed, ["indoor-figure8"])[still]
    assert deploy["within"]
    assert set(deploy["ratios"]) == {"indoor-figure8/vert_rmse", "outdoor-hover/vehicle/speed_rmse"}
    assert abs(deploy["ratios"]["outdoor-hover/vehicle/speed_rmse"] - 1.05) < 1e-9


def test_every_trim_window_lies_in_the_flights_still_air_start() -> None:
    """The trimmed rows' marks are still-air hovers in the simulated flights: no mean wind
    and no commanded motion from the start to the mark's end."""
    sys.path.insert(0, str(ROOT / "tools"))
    import bench_accuracy as ba

    from windd.sim.scenarios import SCENARIOS

    for sc, (a, z) in ba.TRIM_WINDOWS_S.items():
        assert sc in ba.VALIDATION and 0 < a < z
        setup = SCENARIOS[sc].build(0)
        w = setup.wind
        for t in np.linspace(0.0, z, 40):
            assert np.interp(t, w.knots_t, w.knots_speed) == 0.0, (sc, t)
            vel = setup.trajectory.setpoint(t)[3:6]  # (p, v, a, yaw, yaw rate)
            assert np.abs(vel).max() == 0.0, (sc, t)
