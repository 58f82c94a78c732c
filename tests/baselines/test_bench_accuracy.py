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


AIRFRAMES = ("m300", "light")


@pytest.mark.slow
def test_quick_run_prints_every_table_and_one_json_line(quick: dict) -> None:
    text, js = quick["text"], quick["json"]
    assert js["airframes"] == list(AIRFRAMES) and js["primary_airframe"] == "m300"
    for af in AIRFRAMES:
        assert f"=== airframe {af} " in text
    assert text.index("=== airframe m300 ") < text.index("=== airframe light ")
    for title in ("Wind tunnel validation", "Outdoor hover", "Indoor figure-eight",
                  "Indoor fast translation", "Outdoor circle", "extended free flight",
                  "σ coverage, horizontal", "σ coverage, vertical", "Offset learning",
                  "corrected by the constant offset fitted on the truth",
                  "again with a poorer IMU", "With the poorer IMU: offset learning",
                  "Trims (per seed)"):
        assert text.count(title) >= len(AIRFRAMES), title
    for row in ("windd scalar TPS", "windd vector TPS", "no lag matching", "windd hybrid TPS",
                "windd hybrid TPS, offset learning", "windd hybrid TPS, rotation trim",
                "quasi-static tilt", "global polynomial", "drag coefficients",
                "proposed (paper)"):
        assert row in text
    assert js["results"] == js["results_by_airframe"]["m300"]  # the old keys: the M300's
    assert js["windd_losses"] == js["by_airframe"]["m300"]["windd_losses"]
    for af in AIRFRAMES:
        res = js["results_by_airframe"][af]
        for row in ("windd vector TPS", "windd hybrid TPS, offset learning",
                    "windd hybrid TPS, rotation trim"):
            assert set(js["scenarios"]) <= set(res[row]), (af, row)
        tun = res["windd vector TPS"]["tunnel-validation"]
        assert set(tun) == {"0", "1", "5", "9", "10"}
    assert js["paper"]["tunnel-validation"]["proposed (paper)"]["10"] == [0.06, 3.6]


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_lag_matching_helps_in_dynamic_flight(quick: dict, airframe: str) -> None:
    res = quick["json"]["results_by_airframe"][airframe]
    for sc in ("indoor-figure8", "indoor-translation"):
        on = res["windd vector TPS"][sc]["speed_rmse"][0]
        off = res["windd vector TPS, no lag matching"][sc]["speed_rmse"][0]
        assert on < off, sc


# In this quick configuration (tunnel-sweep-short calibration, one seed) every validation
# flight draws its own sensor errors, so its force offset (IMU turn-on offset, the attitude
# estimate's level error) is one no calibration has seen: at low airspeed that offset over
# the drag slope is the wind error. windd hybrid TPS (the compared row) loses only
# figures the offset dominates: there the still-air trim, which removes the offset, cuts
# windd's own error at least OFFSET_DOMINATED times — or it is a near tie (NEAR_TIE). A
# loss anywhere else (or on a figure without a trimmed row) fails, on either airframe, but
# for KNOWN_LOSSES. The full benchmark (tools/bench_accuracy.py --seeds 5) is the figure of
# record.
OFFSET_DOMINATED = 2.0
NEAR_TIE = (1.25, {"dir_rmse": 1.0, "speed_rmse": 0.05})
"""A loss within this of the baseline (ratio, then absolute slack per metric: deg, m/s) is
a tie a one-seed quick run cannot tell apart."""
KNOWN_LOSSES = {
    "light": {"tunnel-validation/5/speed_rmse vs global polynomial (Yu 2024)"},
}
"""Losses that are not the flight's offset, measured and left open: on the light airframe
windd's speed in the tunnel at 5 m/s, 0.27 m/s (0.20 still-air trimmed) against the global
polynomial's 0.16 m/s when calibrated from the short sweep (0/2/4/6/8 m/s); 0.28 (0.25)
against 0.19 from the full sweep, which has a 5 m/s level (one seed)."""


def _figure(results: dict, row: str, figure: str) -> float | None:
    """Mean of ``figure`` ("scenario/level/metric" or "scenario/metric") in ``row``."""
    node = results.get(row, {})
    for part in figure.split("/"):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node[0]


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_windd_loses_only_where_the_flights_own_offset_dominates(quick: dict,
                                                                 airframe: str) -> None:
    js = quick["json"]
    losses = js["by_airframe"][airframe]["windd_losses"]
    assert js["by_airframe"][airframe]["windd_losses_by_row"]["windd hybrid TPS"] == losses
    res = js["results_by_airframe"][airframe]
    for loss in sorted(set(losses) - KNOWN_LOSSES.get(airframe, set())):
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
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_hybrid_form_keeps_the_vector_speed(quick: dict, airframe: str) -> None:
    """The hybrid form's speed is the vector TPS's: only the direction changes."""
    res = quick["json"]["results_by_airframe"][airframe]
    for sc in ("outdoor-hover", "outdoor-free"):
        v = res["windd vector TPS"][sc]["vehicle"]["speed_rmse"][0]
        h = res["windd hybrid TPS"][sc]["vehicle"]["speed_rmse"][0]
        assert abs(h - v) < 0.02, sc


COVERAGE = ("sigma_cover_1", "sigma_cover_2", "sigma_cover_v_1", "sigma_cover_v_2")


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_sigma_coverage_is_a_share_per_airframe_and_scenario(quick: dict,
                                                             airframe: str) -> None:
    """Every scenario has σ coverage of the shipped row, horizontal and vertical, each a
    share in [0, 1] with ±2σ covering at least what ±1σ does; so has every windd row."""
    js = quick["json"]
    for k in COVERAGE:
        assert set(js[k]) == set(AIRFRAMES), k
        shares = js[k][airframe]
        assert set(shares) == set(js["scenarios"]), k
        assert all(v is not None and 0.0 <= v <= 1.0 for v in shares.values()), (k, shares)
    for one, two in (COVERAGE[:2], COVERAGE[2:]):
        for sc in js["scenarios"]:
            assert js[one][airframe][sc] <= js[two][airframe][sc], (one, sc)
    by_row = js["sigma_cover_by_row"][airframe]
    for row in ("windd vector TPS", "windd hybrid TPS", "windd hybrid TPS, offset learning",
                "windd hybrid TPS, rotation trim"):
        for sc in js["scenarios"]:
            cover = by_row[row][sc]
            assert cover["n_h"][0] > 100 and cover["n_v"][0] > 100, (row, sc)
            assert 0.0 <= cover["sigma_cover_1"][0] <= cover["sigma_cover_2"][0] <= 1.0
    assert by_row["windd hybrid TPS"] != by_row["windd hybrid TPS, offset learning"]
    vert = js["vertical_by_row"][airframe]
    for row in by_row:
        for sc in js["scenarios"]:
            if sc in by_row[row]:
                assert 0.0 <= vert[row][sc]["vert_rmse"][0] < 5.0, (row, sc)


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_offset_learning_figures_per_airframe(quick: dict, airframe: str) -> None:
    """``offset_learning_ratio`` has every RMSE figure of the flights that start in still air
    (direction in still air excepted), the worst is its largest, and the learning row is
    not the untrimmed one (the vehicle file's ``offset_learning`` took effect);
    ``offset_learning_gain`` and its hindsight ceiling have the outdoor hover and circle,
    and the ceiling's offset does not make the error it was fitted to worse."""
    js = quick["json"]
    ratio = js["offset_learning_ratio"][airframe]
    want = {f"tunnel-validation/{lv}/speed_rmse" for lv in ("0", "1", "5", "9", "10")}
    want |= {f"tunnel-validation/{lv}/dir_rmse" for lv in ("1", "5", "9", "10")}
    want |= {f"{sc}/{m}" for sc in ("indoor-figure8", "indoor-translation")
             for m in ("speed_rmse", "vert_rmse")}
    assert set(ratio) == want
    assert all(r is not None and r > 0 for r in ratio.values())
    worst = js["offset_learning_worst"][airframe]
    assert worst["ratio"] == max(ratio.values()) and ratio[worst["figure"]] == worst["ratio"]
    assert worst["within"] == (worst["ratio"] <= 1.15)
    for key in ("offset_learning_gain", "offset_learning_gain_vector",
                "offset_learning_gain_ceiling", "offset_learning_gain_ceiling_vector"):
        gain = js[key][airframe]
        assert set(gain) == {"outdoor-hover", "outdoor-circle"}, key
        assert all(g is None or g <= 1.0 for g in gain.values()), (key, gain)
    poor = js["offset_learning_gain_poor_imu"][airframe]
    assert set(poor) == {"outdoor-hover", "outdoor-circle"}, poor
    assert all(g is None or g <= 1.0 for g in poor.values()), poor
    for key in ("sigma_cover_1_poor_imu", "sigma_cover_2_poor_imu"):
        cov = js[key][airframe]
        assert set(cov) == set(js["scenarios"]), (key, cov)
        assert all(0.0 <= c <= 1.0 for c in cov.values()), (key, cov)
    assert set(js["offset_learning_ratio_poor_imu"][airframe]) == want
    c = js["sigma_cover_1_poor_imu"][airframe]
    assert all(c[sc] <= js["sigma_cover_2_poor_imu"][airframe][sc] for sc in c)
    # the hindsight offset minimises the very vector error it is scored on, from b = 0
    ceiling = js["offset_learning_gain_ceiling_vector"][airframe]
    assert all(g is None or g >= -0.01 for g in ceiling.values()), ceiling
    assert any(g is not None and g > 0 for g in ceiling.values()), ceiling
    noise = js["offset_learning_noise_floor"][airframe]
    assert all(ratio[k] > 1.15 for k in noise)
    res = js["results_by_airframe"][airframe]
    learning, untrimmed = res["windd hybrid TPS, offset learning"], res["windd hybrid TPS"]
    assert learning["indoor-figure8"] != untrimmed["indoor-figure8"]


def test_offset_learning_beyond_the_allowed_ratio_is_noise_only_within_one_standard_error(
) -> None:
    """A learning / trim ratio above 1.15 is marked noise only when its paired per-seed
    excess is smaller than its standard error, as the pattern ratios' noise floor."""
    import accuracy_report as report
    import accuracy_rows as rows

    trimmed = rows.COMPARED_ROW + rows.TRIM

    def run(trim: list[float], learn: list[float]) -> dict:
        per = [{rows.OFFSET_LEARNING_ROW: {"indoor-figure8": {"speed_rmse": a}},
                trimmed: {"indoor-figure8": {"speed_rmse": b}}}
               for b, a in zip(trim, learn, strict=True)]
        r = report.AirframeRun("m300", per, [{} for _ in per], [{} for _ in per],
                               [{} for _ in per], {}, [])
        return report.offset_and_sigma(r, ["indoor-figure8"])

    noisy = run([0.50, 0.10, 0.93], [0.26, 0.22, 1.47])       # ratio 1.27, spread ±0.4
    assert noisy["offset_learning_ratio"]["indoor-figure8/speed_rmse"] > 1.2
    assert noisy["offset_learning_noise_floor"] == ["indoor-figure8/speed_rmse"]
    steady = run([0.10, 0.11, 0.12], [0.13, 0.14, 0.16])      # 1.3× on every seed
    assert steady["offset_learning_noise_floor"] == []


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_every_trim_is_reported_with_its_outcome(quick: dict, airframe: str) -> None:
    """The rotation trim's mark on every flight, the still-air trim's on the flights that
    start in still air: each says its kind and outcome; in still air both are accepted."""
    trims = quick["json"]["trims"][airframe]
    scenarios = quick["json"]["scenarios"]
    assert set(trims["windd hybrid TPS, rotation trim"]) == set(scenarios)
    still = ("tunnel-validation", "indoor-figure8", "indoor-translation")
    assert set(trims["windd hybrid TPS, still-air trim"]) == set(still)
    for row, by_sc in trims.items():
        for sc, recs in by_sc.items():
            for r in recs:
                assert r["kind"] in ("rotation", "still-air"), (row, sc, r)
                assert r["accepted"] == (r["reason"] == ""), (row, sc, r)
                if sc in still:
                    assert r["accepted"], (row, sc, r["reason"])
                if "still-air trim" in row:
                    assert r["kind"] == "still-air", (row, sc)


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_rotation_trim_is_accepted_in_the_outdoor_wind(quick: dict, airframe: str) -> None:
    trims = quick["json"]["trims"][airframe]["windd hybrid TPS, rotation trim"]
    for sc in ("outdoor-hover", "outdoor-circle", "outdoor-free"):
        for r in trims[sc]:
            assert r["accepted"] and r["kind"] == "rotation", (sc, r["reason"])


@pytest.mark.slow
@pytest.mark.parametrize("airframe", AIRFRAMES)
def test_rotation_trim_in_wind_keeps_the_vertical_wind(quick: dict, airframe: str) -> None:
    vert = quick["json"]["vertical_by_row"][airframe]
    for sc in ("outdoor-hover", "outdoor-circle", "outdoor-free"):
        trimmed = vert["windd hybrid TPS, rotation trim"][sc]["vert_rmse"][0]
        untrimmed = vert["windd hybrid TPS"][sc]["vert_rmse"][0]
        assert trimmed <= 1.2 * untrimmed, (sc, trimmed, untrimmed)


def test_rotation_trim_mark_holds_the_whole_opening_turn_at_rest() -> None:
    """After windd's trim discards its settling time, what the rotation mark keeps starts
    before the opening turn and ends with it: the commanded yaw turns 360° in it, and the
    vehicle is commanded to stay put from the start to the mark's end."""
    import accuracy_flights as fl
    import accuracy_scoring as scoring

    from windd.core.trim import TrimParams
    from windd.sim.scenarios import ROTATION_END_S, ROTATION_HOVER_S, SCENARIOS

    settle = TrimParams().settle_s
    assert set(fl.ROTATION_TRIM_S) == set(fl.VALIDATION)
    for sc, (a, z) in fl.ROTATION_TRIM_S.items():
        assert a > 0 and a + settle < ROTATION_HOVER_S and z == ROTATION_END_S, sc
        assert scoring.score_from_s(sc) >= z + scoring.TRIM_SETTLE_S
        traj = SCENARIOS[sc].build(0).trajectory
        t = np.arange(a + settle, z + 1e-9, 0.01)
        sp = np.array([traj.setpoint(x) for x in t])
        turned = np.degrees(np.sum(sp[:-1, 10] * np.diff(t)))
        assert abs(abs(turned) - 360.0) < 1.0, (sc, turned)
        for x in np.linspace(0.0, z, 60):
            assert np.abs(traj.setpoint(x)[3:6]).max() == 0.0, (sc, x)


def test_pattern_ratios_flag_any_figure_beyond_the_allowed_ratio() -> None:
    import accuracy_comparisons as cmp
    import accuracy_rows as rows

    ref = {"outdoor-hover": {"vehicle": {"speed_rmse": [0.20, 0.01], "dir_rmse": [4.0, 1]}},
           "indoor-figure8": {"speed_rmse": [0.30, 0.0], "dir_rmse": [20.0, 0.0]}}
    still, wind, _ = list(rows.PATTERN_ROWS)
    agg = {rows.REFERENCE_ROW: ref,
           still: {"outdoor-hover": {"vehicle": {"speed_rmse": [0.21, 0], "dir_rmse": [4.2, 0]}},
                   "indoor-figure8": {"speed_rmse": [0.32, 0], "dir_rmse": [99.0, 0]}},
           wind: {"outdoor-hover": {"vehicle": {"speed_rmse": [0.26, 0], "dir_rmse": [4.1, 0]}},
                  "indoor-figure8": {"speed_rmse": [0.31, 0], "dir_rmse": [1.0, 0]}}}
    r = cmp.pattern_ratios(agg, ["outdoor-hover", "indoor-figure8"])
    assert r[still]["within"]  # direction in still air is not compared
    assert "indoor-figure8/dir_rmse" not in r[still]["ratios"]
    assert not r[wind]["within"] and r[wind]["worst"] == "outdoor-hover/vehicle/speed_rmse"
    assert abs(r[wind]["worst_ratio"] - 1.3) < 1e-9


def test_pattern_ratio_beyond_the_allowed_passes_only_within_one_standard_error() -> None:
    import accuracy_comparisons as cmp
    import accuracy_rows as rows

    still, *_ = list(rows.PATTERN_ROWS)
    key = ("tunnel-validation", "0", "speed_rmse")

    def seeds(ref: list[float], mine: list[float]) -> list[dict]:
        return [{rows.REFERENCE_ROW: {key[0]: {key[1]: {key[2]: r}}},
                 still: {key[0]: {key[1]: {key[2]: m}}}} for r, m in zip(ref, mine, strict=True)]

    def judge(ref: list[float], mine: list[float]) -> dict:
        per = seeds(ref, mine)
        return cmp.pattern_ratios(cmp.aggregate(per), ["tunnel-validation"], per)[still]

    noisy = judge([0.50, 0.10, 0.93], [0.26, 0.22, 1.47])   # ratio 1.27, spread ±0.4
    assert noisy["worst_ratio"] > 1.2 and noisy["within"]
    assert noisy["noise_floor"] == ["tunnel-validation/0/speed_rmse"]
    steady = judge([0.10, 0.11, 0.12], [0.13, 0.14, 0.16])  # 1.3× on every seed
    assert not steady["within"] and steady["noise_floor"] == []
    # without the per-seed results only the ratio of means counts
    per = seeds([0.50, 0.10, 0.93], [0.26, 0.22, 1.47])
    assert not cmp.pattern_ratios(cmp.aggregate(per), ["tunnel-validation"])[still]["within"]


def test_a_loss_is_beyond_noise_only_when_the_paired_difference_is_consistent() -> None:
    import accuracy_comparisons as cmp
    import accuracy_rows as rows

    row, poly, drag = rows.COMPARED_ROW, "global polynomial (Yu 2024)", "drag coefficients"
    sc, lv = "tunnel-validation", "0"

    def per(mine: list[float], p: list[float], d: list[float]) -> list[dict]:
        return [{m: {sc: {lv: {"speed_rmse": x}}} for m, x in ((row, a), (poly, b), (drag, c))}
                for a, b, c in zip(mine, p, d, strict=True)]

    # against the polynomial windd loses on the mean only by one noisy seed; against the
    # drag model it loses on every seed
    seeds = per([0.20, 0.90, 0.30], [0.40, 0.35, 0.35], [0.15, 0.80, 0.25])
    agg = cmp.aggregate(seeds)
    beats = cmp.comparisons(agg, [poly, drag], [sc], row)
    assert beats == {f"{sc}/{lv}/speed_rmse": {poly: False, drag: False}}
    assert cmp.losses_beyond_noise(seeds, beats, row) == [f"{sc}/{lv}/speed_rmse vs {drag}"]


def test_deployment_ratios_take_the_trimmed_rows_where_the_flight_starts_in_still_air() -> None:
    import accuracy_comparisons as cmp
    import accuracy_rows as rows

    still, *_ = list(rows.PATTERN_ROWS)
    ref, ref_t = rows.REFERENCE_ROW, rows.REFERENCE_ROW + rows.TRIM
    agg = {ref: {"indoor-figure8": {"vert_rmse": [0.05, 0]},
                 "outdoor-hover": {"vehicle": {"speed_rmse": [0.20, 0]}}},
           still: {"indoor-figure8": {"vert_rmse": [0.08, 0]},      # 1.6× untrimmed
                   "outdoor-hover": {"vehicle": {"speed_rmse": [0.21, 0]}}},
           ref_t: {"indoor-figure8": {"vert_rmse": [0.040, 0]}},
           still + rows.TRIM: {"indoor-figure8": {"vert_rmse": [0.042, 0]}}}
    untrimmed = cmp.pattern_ratios(agg, ["indoor-figure8", "outdoor-hover"])
    trimmed = cmp.pattern_ratios(agg, ["indoor-figure8"], None, rows.TRIM)
    assert not untrimmed[still]["within"]
    assert set(trimmed) == {still + rows.TRIM}
    assert abs(trimmed[still + rows.TRIM]["ratios"]["indoor-figure8/vert_rmse"] - 1.05) < 1e-9
    deploy = cmp.deployment_ratios(untrimmed, trimmed, ["indoor-figure8"])[still]
    assert deploy["within"]
    assert set(deploy["ratios"]) == {"indoor-figure8/vert_rmse", "outdoor-hover/vehicle/speed_rmse"}
    assert abs(deploy["ratios"]["outdoor-hover/vehicle/speed_rmse"] - 1.05) < 1e-9


def test_every_trim_window_lies_in_the_flights_still_air_start() -> None:
    """The trimmed rows' marks are still-air hovers in the simulated flights: no mean wind
    and no commanded motion from the start to the mark's end."""
    import accuracy_flights as fl

    from windd.sim.scenarios import SCENARIOS

    for sc, (a, z) in fl.TRIM_WINDOWS_S.items():
        assert sc in fl.VALIDATION and 0 < a < z
        setup = SCENARIOS[sc].build(0)
        w = setup.wind
        for t in np.linspace(0.0, z, 40):
            assert np.interp(t, w.knots_t, w.knots_speed) == 0.0, (sc, t)
            vel = setup.trajectory.setpoint(t)[3:6]  # (p, v, a, yaw, yaw rate)
            assert np.abs(vel).max() == 0.0, (sc, t)
