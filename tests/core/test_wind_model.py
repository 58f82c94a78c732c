"""The force-to-wind model: both horizontal forms, the vertical polynomial, σ that means it."""

import numpy as np
import pytest

from windd import synthetic
from windd.core.model_fit import fit_wind_model
from windd.core.vertical import choose_vertical, fit_vertical
from windd.core.wind_model import CalibrationTable, model_from_arrays


def test_vector_form_learns_an_anisotropic_airframe_better() -> None:
    """With a side force (arms), the force direction is not the airflow's: the scalar form
    inherits that bias, the vector form learns it."""
    t = synthetic.tunnel_table(yaw_step_deg=10.0, noise=0.02, side=0.15)
    m = fit_wind_model(t, "s", form="auto")
    assert m.meta["cv_rms_h_vector"] < m.meta["cv_rms_h_scalar"]
    assert m.form == "hybrid"            # the vector family; its direction from the hybrid
    straight = fit_wind_model(synthetic.tunnel_table(yaw_step_deg=10.0, noise=0.02), "s",
                              form="auto")
    assert straight.form in ("hybrid", "scalar")


def test_observer_bias_is_absorbed_by_the_vector_form() -> None:
    """A constant force bias (as the paper's DOB table shows) maps to zero wind at rest."""
    t = synthetic.tunnel_table(yaw_step_deg=10.0)
    bias = np.array([-0.27, -0.72, -1.87])
    m = fit_wind_model(CalibrationTable(t.f_c + bias, t.ar_c), "s")
    zero = m.predict(bias[None, :], "vector")[0]
    assert np.abs(zero).max() < 0.05


def test_vertical_cv_finds_the_degree_and_the_intercept() -> None:
    rng = np.random.default_rng(0)
    fz = rng.uniform(-8, 8, 300)
    fh = rng.uniform(0, 10, 300)
    v = -0.4 + 0.5 * fz - 0.02 * fz**3 + 0.01 * fh**2 + rng.normal(scale=0.02, size=300)
    (k, j), scores = choose_vertical(fz, fh, v)
    assert k == 3 and j >= 2
    model = fit_vertical(fz, fh, v, k, j)
    assert model.fz_coeffs[0] == pytest.approx(-0.4, abs=0.02)
    assert scores[(1, 0)] > 5 * scores[(k, j)]


def test_vertical_fh_shape_over_a_wide_range_and_held_beyond_it() -> None:
    """Over the 0–16 N of f_h that a calibration in a steady wind reaches (12 m/s), a cubic
    lift term is found (J ≤ 2, the earlier limit, misses it near hover, where few points
    are); beyond the calibrated f_h the f_h terms stay at their last value."""
    rng = np.random.default_rng(1)
    fz = rng.uniform(-4, 4, 200)
    fh = np.r_[rng.uniform(0.5, 16.0, 190), rng.uniform(0.1, 0.5, 10)]
    lift = lambda x: 0.25 * x - 0.03 * x**2 + 0.0012 * x**3  # noqa: E731
    v = 0.4 + 0.35 * fz + lift(fh) + rng.normal(scale=0.03, size=200)
    (k, j), _ = choose_vertical(fz, fh, v)
    assert j == 3
    low = np.linspace(0.0, 0.5, 6)
    for jj, tol in ((j, 0.03), (2, None)):
        err = np.abs(fit_vertical(fz, fh, v, k, jj)(np.zeros(6), low) - 0.4 - lift(low)).max()
        assert err < tol if tol else err > 0.1
    m = fit_vertical(fz, fh, v, k, j)
    assert m.fh_max == pytest.approx(fh.max())
    far = m(np.zeros(2), np.array([fh.max(), 3 * fh.max()]))
    assert far[1] == pytest.approx(far[0])
    assert m.eval1(0.0, 3 * fh.max()) == pytest.approx(far[1])


def test_sigma_covers_about_68_percent_of_held_out_errors() -> None:
    """σ_h from calibration residuals: fresh noisy points fall inside ±1σ about 68 % of the
    time (per axis) and inside ±2σ about 95 %."""
    train = synthetic.tunnel_table(yaw_step_deg=5.0, noise=0.25, seed=1)
    m = fit_wind_model(train, "s")
    test = synthetic.tunnel_table(yaw_step_deg=7.0, noise=0.25, seed=2)
    pred = m.predict(test.f_c)
    err = (pred[:, :2] - test.ar_c[:, :2]).ravel()
    sig = np.repeat(m.sigma_h_vector(np.hypot(test.ar_c[:, 0], test.ar_c[:, 1])), 2)
    inside1 = float(np.mean(np.abs(err) <= sig))
    inside2 = float(np.mean(np.abs(err) <= 2 * sig))
    assert 0.58 < inside1 < 0.80
    assert inside2 > 0.90


def test_bad_tables_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 10"):
        CalibrationTable(np.zeros((3, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN"):
        f = np.zeros((20, 3))
        f[3, 1] = np.nan
        CalibrationTable(f, np.zeros((20, 3)))
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        CalibrationTable(np.zeros((20, 2)), np.zeros((20, 2)))


def test_hybrid_form_learns_the_direction_without_the_calibrations_heading_error() -> None:
    """The hybrid form takes its speed from the vector TPS and its direction from the force
    (offset removed, side-force bias corrected). A calibration flown with a 2° heading error
    rotates every truth in C: the vector TPS learns that rotation and hands it on to every
    later flight; the hybrid form does not."""
    t = synthetic.tunnel_table(yaw_step_deg=10.0, noise=0.01, side=0.05)
    e = np.radians(2.0)
    c, s = np.cos(e), np.sin(e)
    ar = t.ar_c.copy()
    ar[:, :2] = t.ar_c[:, :2] @ np.array([[c, -s], [s, c]])  # truth seen 2° rotated
    bias = np.array([0.3, -0.25, 0.0])
    m = fit_wind_model(CalibrationTable(t.f_c + bias, ar), "s")
    test = synthetic.tunnel_table(speeds=(3, 5, 7), yaw_step_deg=7.0, side=0.05)
    fast = np.hypot(test.ar_c[:, 0], test.ar_c[:, 1]) > 0
    truth = np.arctan2(test.ar_c[fast, 1], test.ar_c[fast, 0])

    def err_deg(form: str) -> np.ndarray:
        p = m.predict(test.f_c[fast] + bias, form)
        return np.degrees(np.angle(np.exp(1j * (np.arctan2(p[:, 1], p[:, 0]) - truth))))

    vec, hyb = err_deg("vector"), err_deg("hybrid")
    assert abs(vec.mean()) > 1.5           # carries the calibration's heading error
    assert abs(hyb.mean()) < 0.5
    assert np.sqrt(np.mean(hyb**2)) < 0.6 * np.sqrt(np.mean(vec**2))
    # speed is the vector TPS's own
    pv, ph = m.predict(test.f_c, "vector"), m.predict(test.f_c, "hybrid")
    assert np.allclose(np.hypot(pv[:, 0], pv[:, 1]), np.hypot(ph[:, 0], ph[:, 1]))
    assert m.sigma_h_table("hybrid") is m.sigma_h_hybrid
    assert "cv_rms_h_hybrid" in m.meta


def test_hybrid_single_point_equals_batch_and_version_1_models_still_load() -> None:
    m = fit_wind_model(synthetic.tunnel_table(yaw_step_deg=15.0, noise=0.02, side=0.1), "s")
    f = np.random.default_rng(3).normal(size=(200, 3)) * 4
    batch = m.predict(f, "hybrid")
    one = np.array([m.predict1(*row, "hybrid") for row in f])
    assert np.abs(batch - one).max() < 1e-9
    arrays, meta = m.to_arrays()
    back = model_from_arrays(arrays, meta)
    assert back.direction == m.direction
    assert np.array_equal(back.predict(f, "hybrid"), batch)
    old = {k: v for k, v in meta.items() if k not in ("direction", "sigma_h_hybrid")}
    old["schema_version"] = 1
    v1 = model_from_arrays(arrays, old)  # fitted again from the stored training points
    assert v1.direction == m.direction
    assert np.abs(v1.predict(f, "hybrid") - batch).max() < 1e-12
    with pytest.raises(ValueError, match="schema version 5"):
        model_from_arrays(arrays, {**meta, "schema_version": 5})


def test_levels_cv_leaves_whole_levels_out() -> None:
    """Each speed level carries its own force offset (a calibration flight's drift): random
    folds let the TPS learn it as structure, leave-one-level-out folds see it as the error it
    is and pick a smoother map."""
    rng = np.random.default_rng(3)
    t = synthetic.tunnel_table(yaw_step_deg=15.0, noise=0.01, seed=2)
    lv = np.round(np.hypot(t.ar_c[:, 0], t.ar_c[:, 1])).astype(int)
    lv[np.abs(t.ar_c[:, 2]) > 0.3] = 100
    f = t.f_c.copy()
    for k in np.unique(lv):
        f[lv == k, :2] += rng.normal(scale=0.08, size=2)
    table = CalibrationTable(f, t.ar_c, group=lv)
    rnd = fit_wind_model(table, "x", "vector")
    lvl = fit_wind_model(table, "x", "vector", cv="levels")
    assert rnd.meta["cv"] == "random" and lvl.meta["cv"] == "levels"
    assert lvl.vector.smoothing > 100 * rnd.vector.smoothing
    # held-out errors are larger when a whole level is out, and σ is built from them
    assert lvl.meta["cv_rms_h_vector"] > rnd.meta["cv_rms_h_vector"]
    two = np.where(lv > 4, 1, 0)            # two labels only: nothing to leave out
    assert fit_wind_model(CalibrationTable(f, t.ar_c, group=two), "x", "vector",
                          cv="levels").meta["cv"] == "random"
    with pytest.raises(ValueError, match="cv must be one of"):
        fit_wind_model(table, "x", "vector", cv="loo")
    with pytest.raises(ValueError, match="group labels"):
        fit_wind_model(CalibrationTable(f, t.ar_c), "x", "vector", cv="levels")
