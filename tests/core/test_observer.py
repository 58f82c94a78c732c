"""The disturbance observer: its time constant, its batch form, and the gravity sign."""

import math

import numpy as np
import pytest

from windd.core.frames import euler_to_quat, quat_to_dcm
from windd.core.observer import (
    G0,
    ForceObserver,
    measured_force,
    observe_batch,
    observer_alpha,
)


@pytest.mark.parametrize("mass,gain", [(6.5, 13.0), (1.5, 6.0), (6.5, 40.0)])
def test_force_step_tracked_with_first_order_time_constant(mass: float, gain: float) -> None:
    """A constant force step reaches 1 − 1/e of its size after τ = m/k (within 2 %)."""
    dt = 0.002  # fine step: forward Euler's own discretisation error stays ≪ 2 %
    obs = ForceObserver(mass, (gain, gain, gain), dt)
    obs.step((0.0, 0.0, 0.0))
    step = (5.0, -3.0, 2.0)
    t, out = 0.0, []
    while t < 5 * mass / gain:
        out.append(obs.step(step))
        t += dt
    x = np.array([o[0] for o in out]) / step[0]
    t_63 = (np.argmax(x >= 1 - math.exp(-1)) + 1) * dt
    assert t_63 == pytest.approx(mass / gain, rel=0.02)
    assert obs.f_hat == pytest.approx(step, rel=math.exp(-5) * 1.05)


def test_discrete_gain_is_dt_k_over_m_not_half() -> None:
    """α = δt·k/m (the continuous law L = K M⁻¹), not δt·k/(2m)."""
    assert observer_alpha(6.5, (13.0, 13.0, 13.0), 0.02) == pytest.approx((0.04,) * 3)
    with pytest.raises(ValueError):
        observer_alpha(1.0, (100.0, 1.0, 1.0), 0.02)


def test_unforced_hover_measures_zero_force() -> None:
    """With a_imu = (0, 0, −g0) and thrust m·g0, f_e = 0 (not 2 m g0)."""
    dcm = quat_to_dcm(*euler_to_quat(0.0, 0.0, 1.2))
    f = measured_force(dcm, (0.0, 0.0, -G0), 6.5 * G0, 6.5)
    assert f == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_tilted_hover_against_a_side_force() -> None:
    """Leaning into a force from the north: the measured force is that force."""
    mass, fe = 6.5, np.array([-4.0, 0.0, 0.0])           # air pushes towards south
    thrust_vec = mass * G0 * np.array([0, 0, 1.0]) + fe  # u_f z_B
    u_f = np.linalg.norm(thrust_vec)
    pitch = math.atan2(thrust_vec[0], thrust_vec[2])    # < 0: nose down, into the wind
    dcm = quat_to_dcm(*euler_to_quat(0.0, pitch, 0.0))
    assert np.allclose(np.array(dcm)[:, 2] * u_f, thrust_vec)
    a_b = np.array(dcm).T @ (np.zeros(3) - G0 * np.array([0, 0, 1.0]))
    assert measured_force(dcm, tuple(a_b), u_f, mass) == pytest.approx(tuple(fe), abs=1e-9)


def test_batch_equals_streaming() -> None:
    rng = np.random.default_rng(3)
    f = rng.normal(size=(500, 3)) * 2
    obs = ForceObserver(6.5, (13.0, 20.0, 9.0), 0.02)
    stream = np.array([obs.step(tuple(x)) for x in f])
    assert np.abs(stream - observe_batch(f, 6.5, (13.0, 20.0, 9.0), 0.02)).max() < 1e-12


def test_thrust_free_horizontal_ignores_the_thrust_model() -> None:
    """Leaning to accelerate: the thrust-free horizontal force does not move with u_f."""
    rng = np.random.default_rng(4)
    for _ in range(20):
        dcm = quat_to_dcm(*euler_to_quat(*rng.uniform(-0.4, 0.4, 2), rng.uniform(-3, 3)))
        a_b = tuple(rng.normal(size=3) + np.array([0, 0, -G0]))
        lo = measured_force(dcm, a_b, 60.0, 6.5, thrust_free_horizontal=True)
        hi = measured_force(dcm, a_b, 66.0, 6.5, thrust_free_horizontal=True)
        full = measured_force(dcm, a_b, 60.0, 6.5)
        assert lo[:2] == pytest.approx(hi[:2], abs=1e-12)
        assert lo[2] == pytest.approx(full[2]) and hi[2] != pytest.approx(lo[2])
    level = quat_to_dcm(*euler_to_quat(0.0, 0.0, 0.7))
    a_b = (0.3, -0.2, -G0)
    assert measured_force(level, a_b, 63.0, 6.5, True) == pytest.approx(
        measured_force(level, a_b, 63.0, 6.5), abs=1e-12)


def test_thrust_free_batch_equals_scalar() -> None:
    from windd.core.frames import quat_to_dcm_batch
    from windd.core.observer import measured_force_batch

    rng = np.random.default_rng(5)
    q = rng.normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    a = rng.normal(size=(50, 3))
    u = rng.uniform(50, 70, 50)
    batch = measured_force_batch(quat_to_dcm_batch(q), a, u, 6.5, True)
    for i in range(50):
        s = measured_force(quat_to_dcm(*q[i]), tuple(a[i]), float(u[i]), 6.5, True)
        assert np.allclose(batch[i], s, atol=1e-12)
