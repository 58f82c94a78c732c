"""The in-flight offset filter: it learns a body-fixed force offset when the heading turns,
not while it holds, stays bounded, carries its covariance into σ, and its batch path equals
its streaming path."""

import dataclasses
import math

import numpy as np
import pytest

from windd import synthetic
from windd.core.estimator import WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.core.offset import OffsetParams
from windd.core.telemetry import SampleBatch, SampleFlag

DT = 0.02
LEARN = OffsetParams(enabled=True, prior_sd_n=(0.3, 0.3), wander_sd_n=(0.02, 0.02))


@pytest.fixture(scope="module")
def model():
    return fit_wind_model(synthetic.tunnel_table(yaw_step_deg=10.0), "synthetic", "vector",
                          sigma_bias="live", force_bias_sd_n=(0.3, 0.3, 0.5))


def _flight(yaw: np.ndarray, wind: np.ndarray, offset_m_s2: tuple[float, float],
            seed: int = 0, vel: np.ndarray | None = None) -> SampleBatch:
    n = len(yaw)
    vel = np.zeros((n, 3)) if vel is None else vel
    b, _ = synthetic.flight(vel, yaw, wind)
    rng = np.random.default_rng(seed)
    acc = b.accel_b + np.array([*offset_m_s2, 0.0]) + rng.normal(0, 0.05, (n, 3))
    return SampleBatch(b.time_us, b.q, acc, b.vel_n, b.thrust, b.flags)


def _turns(seconds: float, deg_per_s: float) -> np.ndarray:
    y = np.radians(deg_per_s) * np.arange(int(seconds / DT)) * DT
    return (y + math.pi) % (2 * math.pi) - math.pi


def test_a_turn_in_wind_teaches_the_offset_and_a_held_heading_does_not(model) -> None:
    wind = np.array([2.0, 1.5, 0.0])
    off = np.array([0.05, -0.04])                      # m/s²: 0.33 N, −0.26 N
    params = synthetic.params(offset=LEARN)
    turning = WindEstimator(params, model)
    b = _flight(_turns(80.0, 12.0), wind, tuple(off))
    out = turning.run_batch(b)
    for i in range(len(b)):
        turning.step(b.row(i))
    st = turning.offset_state()
    assert st.learning and st.updates > 50
    assert np.abs(np.array(st.b) - off * synthetic.MASS).max() < 0.06, st.b
    late = out.valid & (out.time_us > out.time_us[0] + 60e6)
    assert np.abs(out.wind_n[late, :2] - wind[:2]).max() < 0.3
    # The same offset and wind, the heading held: nothing to separate them; b stays put.
    holding = WindEstimator(params, model)
    hb = _flight(np.full(4000, 0.4), wind, tuple(off), seed=1)
    for i in range(len(hb)):
        holding.step(hb.row(i))
    sh = holding.offset_state()
    assert not sh.learning and sh.updates == 0 and sh.b == (0.0, 0.0)
    # what it learnt shows in σ: the offset's share shrank
    assert math.sqrt(st.cov[0][0]) < 0.5 * math.sqrt(sh.cov[0][0])
    untaught = WindEstimator(synthetic.params(), model).run_batch(b)
    assert np.nanmedian(out.sigma_h[late]) < np.nanmedian(untaught.sigma_h[late])


def test_the_offset_is_bounded(model) -> None:
    p = synthetic.params(offset=dataclasses.replace(LEARN, bound_n=0.1))
    est = WindEstimator(p, model)
    b = _flight(_turns(60.0, 15.0), np.array([2.0, 0.0, 0.0]), (0.1, 0.0))   # 0.65 N
    for i in range(len(b)):
        est.step(b.row(i))
    bx, by = est.offset_state().b
    assert abs(bx) <= 0.2 + 1e-12 and abs(by) <= 0.2 + 1e-12   # c and g each ±0.1 N


def test_the_default_bound_grows_with_the_prior() -> None:
    light = OffsetParams(prior_sd_n=(0.04, 0.03))             # 1.5 mg on 2.6 kg
    assert light.bound == pytest.approx(0.6)                   # the floor
    heavy = OffsetParams(prior_sd_n=(1.0, 0.8))                # 4 mg on 25 kg
    assert heavy.bound == pytest.approx(5.0)
    tilted = OffsetParams(prior_sd_n=(0.1, 0.1), level_sd_n=(0.3, 0.0))
    assert tilted.bound == pytest.approx(5.0 * math.hypot(0.1, 0.3))
    assert tilted.for_force(True).bound == pytest.approx(tilted.bound)
    assert dataclasses.replace(heavy, bound_n=0.7).bound == 0.7
    with pytest.raises(ValueError, match="bound_n"):
        OffsetParams(bound_n=0.0)


def test_a_heavy_airframes_offset_is_learnt_not_clipped(model) -> None:
    """An offset of 1.2 N (a heavy airframe's 4 σ of a 0.3 N prior): the default bound,
    1.5 N, lets the filter learn it; the old fixed 0.6 N held it at the bound."""
    off = (1.2 / synthetic.MASS, 0.0)
    b = _flight(_turns(80.0, 12.0), np.array([2.0, 1.5, 0.0]), off)
    learnt = {}
    for bound in (None, 0.6):
        est = WindEstimator(synthetic.params(offset=dataclasses.replace(LEARN, bound_n=bound)),
                            model)
        for i in range(len(b)):
            est.step(b.row(i))
        learnt[bound] = est.offset_state().b[0]
    assert abs(learnt[None] - 1.2) < 0.15, learnt
    assert learnt[0.6] < 1.2 - 0.4, learnt     # c and g each at most 0.6, g small


def test_the_bound_is_about_the_trim_the_filter_started_from(model) -> None:
    """A trim of 0.8 N, beyond the filter's 0.6 N bound, is kept, learning goes on from it,
    and nothing reads as held at the bound; through a gap the trim stays the centre."""
    off = (0.8 / synthetic.MASS, 0.0)
    b = _flight(_turns(80.0, 12.0), np.array([2.0, 1.5, 0.0]), off)
    tt = b.time_us.copy()
    tt[2000:] += 1_500_000                                   # a gap keeps the offset
    b = dataclasses.replace(b, time_us=tt)
    est = WindEstimator(synthetic.params(offset=dataclasses.replace(LEARN, bound_n=0.6)),
                        model)
    est.set_offset((0.8, 0.0, 0.0), (0.05, 0.05))
    for i in range(len(b)):
        est.step(b.row(i))
    st = est.offset_state()
    assert st.updates > 50 and abs(st.b[0] - 0.8) < 0.1 and not st.at_bound, st
    assert st.bound_n == 0.6
    # the same flight learnt from zero under a 0.3 N bound: held there, and it says so
    low = WindEstimator(synthetic.params(offset=dataclasses.replace(LEARN, bound_n=0.3)),
                        model)
    for i in range(len(b)):
        low.step(b.row(i))
    assert low.offset_state().at_bound


def test_learning_batch_equals_streaming_through_gaps_and_reboots(model) -> None:
    yaw = _turns(120.0, 10.0)
    n = len(yaw)
    t = np.arange(n) * DT
    vel = np.c_[1.5 * np.sin(t / 4), 1.0 * np.cos(t / 5), np.zeros(n)]
    b = _flight(yaw, np.array([3.0, -1.0, 0.0]), (0.03, 0.02), vel=vel)
    tt = b.time_us.copy()
    tt[3000:] += 1_500_000                                   # a gap: keeps the offset
    flags = b.flags.copy()
    flags[4500] = int(SampleFlag.REBOOT)                     # a reboot: back to the prior
    b = dataclasses.replace(b, time_us=tt, flags=flags)
    est = WindEstimator(synthetic.params(offset=LEARN), model)
    est.set_offset((0.05, 0.0, 0.0), (0.1, 0.1))             # an earlier trim
    batch = est.run_batch(b)
    stream = [est.step(b.row(i)) for i in range(n)]
    for k, s in enumerate(stream):
        assert int(s.flags) == int(batch.flags[k]), k
        a = np.asarray(s.wind_n)
        assert np.array_equal(np.isnan(a), np.isnan(batch.wind_n[k])), k
        assert np.nanmax(np.abs(a - batch.wind_n[k]), initial=0.0) < 1e-9, k
        if math.isfinite(s.sigma_h):
            assert abs(s.sigma_h - batch.sigma_h[k]) < 1e-9, k
    _same_state(est.offset_state(), batch.offset)
    assert batch.offset.updates > 50 and batch.offset.b != (0.05, 0.0)
    # a reboot after the last update tick: both end back at the trim
    flags = flags.copy()
    flags[n - 3] = int(SampleFlag.REBOOT)
    late = dataclasses.replace(b, flags=flags)
    est2 = WindEstimator(synthetic.params(offset=LEARN), model)
    est2.set_offset((0.05, 0.0, 0.0), (0.1, 0.1))
    batch2 = est2.run_batch(late)
    for i in range(n):
        est2.step(late.row(i))
    _same_state(est2.offset_state(), batch2.offset)
    assert batch2.offset.b == (0.05, 0.0) and batch2.offset.updates == 0


def _same_state(a, b) -> None:
    """Two OffsetStates equal to 1e-9 (b) and 1e-12 (covariance)."""
    assert b is not None
    assert np.abs(np.subtract(a.b, b.b)).max() < 1e-9, (a, b)
    assert np.abs(np.subtract(a.cov, b.cov)).max() < 1e-12, (a, b)
    assert (a.learning, a.updates) == (b.learning, b.updates)


def _readings(yaw: np.ndarray, wind: tuple[float, float], b_n: tuple[float, float],
              seed: int = 0) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The filter's measurements y = rows(ψ) w + J b + noise along the headings ``yaw``."""
    rng = np.random.default_rng(seed)
    jac = np.array([[4.0, 0.3], [-0.2, 3.5]])
    out = []
    for psi in yaw:
        c, s = math.cos(psi), math.sin(psi)
        rows = np.array([[c, s], [-s, c]])
        y = rows @ np.array(wind) + jac @ np.array(b_n) + rng.normal(0, 0.05, 2)
        out.append((rows, y, jac))
    return out


def test_the_readings_before_the_gate_opens_are_read_again_with_the_offset_free() -> None:
    from windd.core.offset import OffsetFilter

    params = dataclasses.replace(LEARN, update_every_s=0.5)
    yaw = np.radians(12.0) * 0.5 * np.arange(80)                  # 12 °/s for 40 s
    readings = _readings(yaw, (2.0, 1.0), (0.1, -0.08))
    gated = OffsetFilter(params)
    free = OffsetFilter(dataclasses.replace(params, min_heading_spread=0.0))
    opened = None
    for k, (psi, (rows, y, jac)) in enumerate(zip(yaw, readings, strict=True)):
        for f in (gated, free):
            f.heading(float(psi), 0.5)
            f.update(rows, y, jac, 0.1, 0.5)
        if opened is None and gated.learning:
            opened = k
        if opened is None:
            assert gated.b == (0.0, 0.0) and gated.n_learnt == 0
    # the gate opens well into the turn; once its copy has caught up the gated filter is
    # the free one: every reading of the turn's start counts
    assert opened is not None and opened > 10
    np.testing.assert_allclose(gated.x, free.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(gated.p, free.p, rtol=0, atol=1e-12)
    assert gated.n_learnt == len(yaw)
    assert np.abs(np.array(gated.b) - (0.1, -0.08)).max() < 0.03, gated.b


def test_a_long_held_heading_keeps_one_window_and_rereads_it_a_few_readings_per_update(
        monkeypatch) -> None:
    from windd.core import offset
    from windd.core.offset import REREAD_PER_UPDATE, OffsetFilter

    steps = []
    step = OffsetFilter._step

    def counted(self, *a):
        steps[-1] += 1
        return step(self, *a)

    monkeypatch.setattr(offset.OffsetFilter, "_step", counted)
    params = dataclasses.replace(LEARN, update_every_s=0.5, heading_window_s=20.0)
    yaw = np.r_[np.full(400, 0.3), 0.3 + np.radians(20.0) * 0.5 * np.arange(1, 60)]
    f = OffsetFilter(params)
    window = 40                                                   # 20 s of readings
    for psi, (rows, y, jac) in zip(yaw, _readings(yaw, (3.0, -1.0), (-0.1, 0.05), 1),
                                   strict=True):
        f.heading(float(psi), 0.5)
        steps.append(0)
        f.update(rows, y, jac, 0.1, 0.5)
        # one window held, plus what arrives while the copy catches up
        assert len(f._held) <= window + window // (REREAD_PER_UPDATE - 1) + 1
    # never a burst: the live step, and at most a few of the held ones, per update
    assert max(steps) <= REREAD_PER_UPDATE + 1
    assert f.learning and f._shadow is None and f.n_learnt < 400
    assert np.abs(np.array(f.b) - (-0.1, 0.05)).max() < 0.03, f.b


def test_a_prior_tighter_than_the_offset_is_overconfident_and_a_wider_one_is_not(model
                                                                                   ) -> None:
    # One 360° turn in wind with a 0.33 N offset (why an unmeasured IMU's default prior is
    # wide, config.UncertaintyConfig.accel_repeat_m_s2): a prior of a third of it holds
    # the estimate back and claims a posterior SD the error exceeds; one wider than the
    # offset learns it to within its own SD.
    wind = np.array([3.0, -1.0, 0.0])
    off = np.array([0.05, 0.0])                        # m/s²: 0.33 N along x
    b = _flight(_turns(30.0, 12.0), wind, tuple(off), seed=3)
    truth = off * synthetic.MASS
    res = {}
    for sd in (0.1, 0.4):
        p = synthetic.params(offset=dataclasses.replace(LEARN, prior_sd_n=(sd, sd)))
        est = WindEstimator(p, model)
        for i in range(len(b)):
            est.step(b.row(i))
        st = est.offset_state()
        res[sd] = (abs(st.b[0] - truth[0]), math.sqrt(st.cov[0][0]))
    (e_tight, sd_tight), (e_wide, sd_wide) = res[0.1], res[0.4]
    assert e_tight > 2.0 * sd_tight, res
    assert e_wide < 2.0 * sd_wide and e_wide < 0.5 * e_tight, res
