"""tools/offset_figures.py: the offset rows' ratios and low-wind gains."""

import math

import accuracy_comparisons as cmp
import numpy as np
import offset_figures as of


def test_low_wind_takes_only_the_ticks_at_or_below_the_limit() -> None:
    truth = np.array([[1.0, 0, 0], [3.0, 0, 0], [4.0, 0, 0], [2.0, 0, 0]])
    wind = truth + np.array([[0.3, 0.4, 0], [0.3, 0.4, 0], [9.0, 0, 0], [0.3, 0.4, 0]])
    m = of.low_wind_metrics(wind, truth, np.array([True, True, True, False]))
    assert m["n"] == 2 and math.isclose(m["vector_rmse"], 0.5)
    speed_err = [math.hypot(1.3, 0.4) - 1.0, math.hypot(3.3, 0.4) - 3.0]
    assert math.isclose(m["speed_rmse"], math.sqrt(np.mean(np.square(speed_err))))
    assert of.low_wind_metrics(wind, truth, np.zeros(4, bool))["n"] == 0


def test_pooled_gain_weights_every_tick_not_every_seed() -> None:
    row, ref = "learning", "untrimmed"
    per_seed = [{row: {"outdoor-hover": {"speed_rmse": 0.1, "vector_rmse": 0.2, "n": 900}},
                 ref: {"outdoor-hover": {"speed_rmse": 0.2, "vector_rmse": 0.4, "n": 900}}},
                {row: {"outdoor-hover": {"speed_rmse": 1.0, "vector_rmse": 1.0, "n": 100}},
                 ref: {"outdoor-hover": {"speed_rmse": 0.2, "vector_rmse": 0.4, "n": 100}}},
                {row: {"outdoor-hover": {"speed_rmse": math.nan, "vector_rmse": math.nan,
                                         "n": 0}},
                 ref: {"outdoor-hover": {"speed_rmse": math.nan, "vector_rmse": math.nan,
                                         "n": 0}}}]
    low = of.pool(per_seed)
    assert low[row]["outdoor-hover"]["n"] == 1000 and low[row]["outdoor-hover"]["seeds"] == 2
    pooled = math.sqrt((900 * 0.01 + 100 * 1.0) / 1000)
    assert math.isclose(low[row]["outdoor-hover"]["speed_rmse"], pooled)
    gain = of.learning_gains(low, row, ref, "speed_rmse")
    assert set(gain) == {"outdoor-hover"}
    assert math.isclose(gain["outdoor-hover"], 1 - pooled / 0.2)


def test_learning_ratio_per_figure_leaves_out_direction_in_still_air() -> None:
    learning = {"indoor-figure8": {"speed_rmse": [0.33, 0.1], "dir_rmse": [100.0, 5.0],
                                   "vert_rmse": [0.06, 0.0]},
                "tunnel-validation": {"1": {"speed_rmse": [0.2, 0], "dir_rmse": [13.0, 0]},
                                      "0": {"dir_rmse": [90.0, 0]}}}
    trimmed = {"indoor-figure8": {"speed_rmse": [0.30, 0.1], "dir_rmse": [50.0, 5.0],
                                  "vert_rmse": [0.05, 0.0]},
               "tunnel-validation": {"1": {"speed_rmse": [0.25, 0], "dir_rmse": [10.0, 0]},
                                     "0": {"dir_rmse": [30.0, 0]}}}
    r = of.learning_ratios(learning, trimmed, ["indoor-figure8", "tunnel-validation"],
                           cmp.leaves, cmp.direction_undefined)
    assert set(r) == {"indoor-figure8/speed_rmse", "indoor-figure8/vert_rmse",
                      "tunnel-validation/1/speed_rmse", "tunnel-validation/1/dir_rmse"}
    assert math.isclose(r["indoor-figure8/vert_rmse"], 1.2)
    w = of.worst(r)
    assert w["figure"] == "tunnel-validation/1/dir_rmse" and math.isclose(w["ratio"], 1.3)
    assert not w["within"] and of.worst({"a": 1.1})["within"] and of.worst({}) is None
