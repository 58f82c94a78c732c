"""Fitting choices: contiguous-block folds, the load input only where the data need it."""

import numpy as np

from windd.core.model_fit import cv_tests, fit_wind_model
from windd.core.wind_model import CalibrationTable, model_from_arrays


def _table(load_effect: float, n: int = 800, seed: int = 0) -> CalibrationTable:
    """Airflow → force through a drag law whose linear part grows with the load factor
    (rotor drag ∝ thrust) by ``load_effect``; the table maps force (and load) → airflow."""
    rng = np.random.default_rng(seed)
    v = rng.uniform(-8, 8, size=(n, 2))
    load = 1.0 + 0.25 * np.sin(np.arange(n) / 7.0) + rng.normal(0, 0.02, n)
    sp = np.hypot(v[:, 0], v[:, 1])[:, None]
    f = (0.35 * (1 + load_effect * (load[:, None] - 1)) + 0.12 * sp) * v
    f += rng.normal(0, 0.03, f.shape)
    ar = np.c_[v, np.zeros(n)]
    return CalibrationTable(np.c_[f, np.zeros(n)], ar, load=load,
                            block=np.arange(n) // 50, weight=np.full(n, 0.25))


def test_blocks_folds_never_split_a_block_and_short_logs_get_contiguous_folds() -> None:
    t = _table(0.0)
    tests, mode = cv_tests(t, "blocks")
    assert mode == "blocks"
    for a in tests:
        for b in tests:
            if a is not b:
                assert not set(t.block[a]) & set(t.block[b])
    short = CalibrationTable(t.f_c[:100], t.ar_c[:100], block=np.zeros(100))
    tests, mode = cv_tests(short, "blocks")
    assert mode == "blocks" and len(tests) == 5
    assert all(np.array_equal(x, np.arange(x[0], x[-1] + 1)) for x in tests)  # contiguous


def test_the_load_input_is_used_where_drag_depends_on_it_and_not_elsewhere() -> None:
    with_load = fit_wind_model(_table(1.0), "x", "vector", cv="blocks", frame="body")
    without = fit_wind_model(_table(0.0), "x", "vector", cv="blocks", frame="body")
    assert with_load.load_scale > 0 and without.load_scale == 0
    off = fit_wind_model(_table(1.0), "x", "vector", cv="blocks", frame="body", load="off")
    assert with_load.meta["cv_rms_h_vector"] < 0.7 * off.meta["cv_rms_h_vector"]
    # Beyond the calibrated load factors the map holds the edge: flagged, not extrapolated.
    lo, hi = with_load.load_range
    f = np.array([[2.0, 0.5, 0.0]])
    edge = with_load.predict(f, load=np.array([hi]))
    assert np.array_equal(with_load.predict(f, load=np.array([hi + 0.5])), edge)
    assert with_load.outside(f, np.array([hi + 0.5]))[0]
    assert not with_load.outside(f, np.array([(lo + hi) / 2]))[0]
    arrays, meta = with_load.to_arrays()
    back = model_from_arrays(arrays, meta)
    assert np.array_equal(back.predict(f, load=np.array([1.1])),
                          with_load.predict(f, load=np.array([1.1])))
    assert back.frame == "body" and back.load_scale == with_load.load_scale
