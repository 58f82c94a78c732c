"""The fan-array figure-eight protocol (O'Connell et al. 2022): scenarios, path and wind."""

from __future__ import annotations

import numpy as np
import pytest

from windd.sim.scenarios import (
    FAN_PREROLL_S,
    FAN_SPEEDS_MPS,
    FAN_SPINUP_S,
    FIG8_S,
    SCENARIOS,
)
from windd.sim.wind_field import WindField

NAMES = [f"fig8-fan-{v:g}" for v in FAN_SPEEDS_MPS]


def test_one_scenario_per_fan_speed() -> None:
    assert NAMES == ["fig8-fan-0", "fig8-fan-4.2", "fig8-fan-8.5", "fig8-fan-12.1"]
    for name in NAMES:
        sc = SCENARIOS[name]
        assert sc.mocap and not sc.outdoor
        assert sc.duration_s >= FAN_PREROLL_S + FIG8_S
        assert 8.0 <= FAN_PREROLL_S <= 12.0 and FIG8_S == 50.0


def test_the_path_is_the_vertical_figure_eight_with_the_heading_fixed() -> None:
    setup = SCENARIOS["fig8-fan-8.5"].build(0)
    traj = setup.trajectory
    t = np.arange(0.0, traj.duration, 0.01)
    sp = np.array([traj.setpoint(x) for x in t])
    c = np.array(setup.start_p)
    hold = t < FAN_PREROLL_S
    np.testing.assert_allclose(sp[hold, :3], np.broadcast_to(c, (hold.sum(), 3)))
    assert np.ptp(sp[:, 9]) == 0.0 and sp[0, 10] == 0.0  # heading fixed
    # past the 1 s phase ramp-in the phase is t - t0 - 0.5 (rate 1 rad/s)
    full = (t > FAN_PREROLL_S + 1.0) & (t < FAN_PREROLL_S + FIG8_S - 1.0)
    th = t[full] - FAN_PREROLL_S - 0.5
    np.testing.assert_allclose(sp[full, 0] - c[0], 1.25 * np.sin(th), atol=1e-9)  # along wind
    np.testing.assert_allclose(sp[full, 1], c[1], atol=1e-12)
    np.testing.assert_allclose(c[2] - sp[full, 2], 0.75 * np.sin(2 * th), atol=1e-9)  # up
    # velocity and acceleration feed-forward consistent with the path
    dt = 0.01
    np.testing.assert_allclose(np.gradient(sp[:, 0], dt)[full], sp[full, 3], atol=2e-3)
    np.testing.assert_allclose(np.gradient(sp[:, 5], dt)[full], sp[full, 8], atol=2e-3)
    assert np.abs(sp[:, 8]).max() == pytest.approx(3.0, rel=0.02)  # 0.75 m × (2 rad/s)²


@pytest.mark.parametrize("speed", FAN_SPEEDS_MPS)
def test_fan_speed_spin_up_and_turbulence_intensity(speed: float) -> None:
    sc = SCENARIOS[f"fig8-fan-{speed:g}"]
    setup = sc.build(0)
    w = setup.wind
    assert w.towards_deg == 0.0
    assert np.interp(FAN_SPINUP_S[0], w.knots_t, w.knots_speed) == 0.0
    assert np.interp(FAN_SPINUP_S[1], w.knots_t, w.knots_speed) == speed
    assert FAN_SPINUP_S[1] <= FAN_PREROLL_S - 3.0  # a few seconds to settle
    field = WindField(w, sc.duration_s, np.random.SeedSequence(5))
    t = np.arange(FAN_PREROLL_S, sc.duration_s, 0.01)
    wind = field.at_batch(t, np.array(setup.start_p))
    mean = wind.mean(axis=0)
    assert mean[0] == pytest.approx(speed, abs=0.02 + 0.01 * speed)
    assert abs(mean[1]) < 0.05 + 0.01 * speed and abs(mean[2]) < 0.05 + 0.01 * speed
    sd = wind.std(axis=0)
    assert np.all(sd < 0.04 + 0.035 * speed)
    if speed > 5:
        intensity = sd / speed
        assert 0.018 < intensity[0] < 0.033, intensity
        assert np.all((intensity[1:] > 0.013) & (intensity[1:] < 0.028)), intensity


def test_fan_eddies_are_metre_scale_and_the_jet_is_mildly_non_uniform() -> None:
    sc = SCENARIOS["fig8-fan-12.1"]
    w = sc.build(0).wind
    assert max(w.lengths_m) <= 1.5 and w.lateral_coherence_m <= 1.0
    field = WindField(w, sc.duration_s, np.random.SeedSequence(1))
    t = np.arange(FAN_PREROLL_S, sc.duration_s, 0.02)
    at = {x: field.at_batch(t, np.array([x, 0.0, -1.5]))[:, 0].mean() for x in (-1.25, 1.25)}
    # 1.5 %/m slower downstream: about 3.75 % over the figure eight's ±1.25 m
    assert (at[-1.25] - at[1.25]) / 12.1 == pytest.approx(0.0375, abs=0.015)
    top = field.at_batch(t, np.array([0.0, 0.0, -2.25]))[:, 0].mean()
    mid = field.at_batch(t, np.array([0.0, 0.0, -1.5]))[:, 0].mean()
    assert 0.0 < (mid - top) / 12.1 < 0.05
    # the temporal spectrum at a point: eddies of ~1 m pass at 12 m/s, a corner near U/L
    u = field.at_batch(np.arange(FAN_PREROLL_S, sc.duration_s, 0.005),
                       np.array([0.0, 0.0, -1.5]))[:, 0]
    u = u - u.mean()
    lag = round(1.0 / 12.1 / 0.005)  # 1 m of advection
    r = np.dot(u[:-lag], u[lag:]) / np.dot(u, u)
    assert 0.1 < r < 0.7, r  # Dryden u, L = 1 m: exp(−1) ≈ 0.37
