"""The TPS map: scipy's RBFInterpolator semantics, its limits in λ, and cross-validation."""

import numpy as np
import pytest

from windd.core.tps import TpsMap, choose_smoothing, tps_cv_error


def _data(n: int = 150, noise: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-10, 10, size=(n, 2))
    y = np.sqrt(np.hypot(x[:, 0], x[:, 1]) * 4) + 0.1 * x[:, 0]
    return x, y + rng.normal(scale=noise, size=n)


def test_fast_evaluation_equals_rbfinterpolator() -> None:
    x, y = _data()
    for lam in (0.0, 0.1, 10.0):
        m = TpsMap(x, np.c_[y, -y], lam)
        pts = np.random.default_rng(1).uniform(-12, 12, size=(2000, 2))
        ref = m.reference(pts)
        assert np.abs(m(pts) - ref).max() < 1e-10
        for p in pts[:20]:
            assert np.abs(np.array(m.eval1(*p)) - ref[np.all(pts == p, axis=1)][0]).max() < 1e-10


def test_small_lambda_reproduces_training_data() -> None:
    x, y = _data(noise=0.2)
    m = TpsMap(x, y, 1e-10)
    assert np.abs(m(x)[:, 0] - y).max() < 1e-6


def test_large_lambda_tends_to_least_squares_plane() -> None:
    x, y = _data(noise=0.2)
    a = np.c_[np.ones(len(x)), x]
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    pts = np.random.default_rng(2).uniform(-10, 10, size=(100, 2))
    plane = np.c_[np.ones(len(pts)), pts] @ coef
    far = TpsMap(x, y, 1e9)
    assert np.abs(far(pts)[:, 0] - plane).max() < 1e-3
    nearer = TpsMap(x, y, 1e3)
    assert np.abs(nearer(pts)[:, 0] - plane).max() > np.abs(far(pts)[:, 0] - plane).max()


def test_cross_validation_beats_both_ends_on_noisy_data() -> None:
    x, y = _data(n=289, noise=0.3)
    best, scores = choose_smoothing(x, y)
    lo, hi = min(scores), max(scores)
    assert lo < best < hi
    assert scores[best] < scores[lo] and scores[best] < scores[hi]
    assert tps_cv_error(x, y, best) == pytest.approx(scores[best])


def test_vector_form_fits_each_column_like_a_scalar_form() -> None:
    x, y = _data(noise=0.1)
    both = TpsMap(x, np.c_[y, 2 * y], 0.5)
    one = TpsMap(x, y, 0.5)
    pts = np.random.default_rng(4).uniform(-10, 10, size=(50, 2))
    assert np.allclose(both(pts)[:, 0], one(pts)[:, 0])
    assert np.allclose(both(pts)[:, 1], 2 * one(pts)[:, 0])


def test_large_batches_split_over_threads_give_the_same_numbers() -> None:
    x, y = _data()
    m = TpsMap(x, np.c_[y, -y], 0.1)
    pts = np.random.default_rng(5).uniform(-12, 12, size=(60_001, 2))
    assert np.abs(m(pts) - m.reference(pts)).max() < 1e-10


def test_cv_folds_leave_one_group_out_and_fall_back_to_k_fold() -> None:
    from windd.core.tps import cv_folds, kfold_indices

    g = np.array([2, 0, 1, 2, 0, 1, 1])
    folds = cv_folds(7, 5, 0, g)
    assert [f.tolist() for f in folds] == [[1, 4], [2, 5, 6], [0, 3]]
    two = np.array([0, 1, 0, 1, 0, 1, 0])   # fewer than 3 labels: random folds
    assert [f.tolist() for f in cv_folds(7, 3, 4, two)] == \
        [f.tolist() for f in kfold_indices(7, 3, 4)]
    with pytest.raises(ValueError, match="labels for"):
        cv_folds(6, 5, 0, g)


def test_three_inputs_and_per_point_weights_equal_rbfinterpolator() -> None:
    rng = np.random.default_rng(7)
    x = rng.uniform(-5, 5, size=(200, 3))
    y = np.c_[np.sin(x[:, 0]) + 0.3 * x[:, 2], x[:, 1] * x[:, 2]]
    w = rng.uniform(0.2, 5.0, 200)
    m = TpsMap(x, y, 0.3, weights=w)
    pts = rng.uniform(-6, 6, size=(500, 3))
    assert np.abs(m(pts) - m.reference(pts)).max() < 1e-9   # smoothing λ / w_i in SciPy
    assert np.abs(np.array(m.eval1(*pts[3])) - m(pts[3:4])[0]).max() < 1e-12
    heavy = TpsMap(x, y, 0.3, weights=np.where(np.arange(200) == 5, 1e6, 1.0))
    assert np.abs(heavy(x[5:6])[0] - y[5]).max() < 1e-3       # a heavy point is interpolated


def test_reduction_caps_the_centres_with_weighted_cell_means() -> None:
    from windd.core.tps import reduce_points

    rng = np.random.default_rng(8)
    x = rng.uniform(0, 1, size=(5000, 2))
    v = np.c_[x[:, 0] + 2 * x[:, 1]]
    w = rng.uniform(0.5, 2.0, 5000)
    c, cv, cw = reduce_points(x, v, 300, w)
    assert len(c) <= 300 and len(c) > 100
    assert cw.sum() == pytest.approx(w.sum())
    assert np.abs(cv[:, 0] - (c[:, 0] + 2 * c[:, 1])).max() < 1e-9   # linear: means agree
    same = reduce_points(x[:50], v[:50], 300)
    assert same[0] is not None and len(same[0]) == 50
    capped = TpsMap(x, v, 1e-3, w, max_centres=300)
    assert len(capped.centers) <= 300
    assert np.abs(capped(x[:100])[:, 0] - v[:100, 0]).max() < 0.02


def test_cv_predictions_equal_a_refit_without_each_fold() -> None:
    from windd.core.tps import cv_folds, cv_predictions

    x, y = _data(n=120, noise=0.1)
    tests = cv_folds(120, 4, 1)
    pred = cv_predictions(x, y, (0.05, 5.0), tests, max_centres=None)
    for lam in (0.05, 5.0):
        for test in tests:
            train = np.setdiff1d(np.arange(120), test)
            ref = TpsMap(x[train], y[train], lam)(x[test])[:, 0]
            assert np.abs(pred[lam][test, 0] - ref).max() < 1e-9


def test_grouped_k_fold_keeps_every_group_whole() -> None:
    from windd.core.tps import cv_folds

    g = np.repeat(np.arange(23), 7)
    folds = cv_folds(len(g), 5, 3, g, grouped_kfold=True)
    assert len(folds) == 5 and sorted(np.concatenate(folds).tolist()) == list(range(len(g)))
    for f in folds:
        for other in folds:
            if other is not f:
                assert not set(g[f]) & set(g[other])
