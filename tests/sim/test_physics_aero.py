"""Aerodynamics: drag matches the configured coefficients; anisotropy; inflow effects."""

from __future__ import annotations

import math

import numpy as np
import pytest

from windd.core.frames import quat_to_dcm_batch
from windd.sim.aero import AeroModel
from windd.sim.airframes import AIRFRAMES, M300
from windd.sim.record import fly
from windd.sim.scenarios import ROTATION_END_S


@pytest.fixture(scope="module", params=["m300", "small"])
def validation(request):
    return fly("tunnel-validation", request.param, rate_hz=20.0)


# total horizontal drag (N) expected at 5 and 10 m/s for each airframe
DRAG_RANGE = {("m300", 5.0): (2.0, 6.0), ("m300", 10.0): (9.0, 20.0),
              ("small", 5.0): (0.4, 1.5), ("small", 10.0): (1.2, 4.0)}


@pytest.mark.parametrize("speed", [5.0, 10.0])
def test_tunnel_drag_matches_configured_coefficients(validation, speed: float) -> None:
    rec = validation
    af = rec.vehicle.airframe
    # each 1 m/s block: 6 s ramp then 20 s steady, starting 10 s after the opening turn
    t0 = ROTATION_END_S + 10.0 + speed * 26.0 + 6.0 + 8.0
    sel = (rec["t_s"] > t0) & (rec["t_s"] < t0 + 10.0)
    rb = quat_to_dcm_batch(rec["true_q"][sel])
    ar_b = np.einsum("nji,nj->ni", rb, rec["ar_n"][sel]).mean(axis=0)
    drag_b = np.einsum("nji,nj->ni", rb, rec["drag_n"][sel]).mean(axis=0)
    assert math.hypot(*ar_b[:2]) == pytest.approx(speed, rel=0.03)
    beta = math.atan2(ar_b[1], ar_b[0])
    aero = AeroModel(af)
    expected = aero.drag_magnitude(math.hypot(*ar_b[:2]), beta, rec["thrust_n"][sel].mean())
    assert math.hypot(*drag_b[:2]) == pytest.approx(expected, rel=0.02)
    horiz = np.linalg.norm(rec["drag_n"][sel][:, :2], axis=1).mean()
    lo, hi = DRAG_RANGE[af.name, speed]
    assert lo < horiz < hi


def test_drag_is_anisotropic_and_biased_in_direction() -> None:
    aero = AeroModel(M300)
    betas = np.radians(np.arange(0, 360, 5.0))
    forces = np.array([aero.forces(8 * math.cos(b), 8 * math.sin(b), 0.0, 64.0)[:2]
                       for b in betas])
    mag = np.linalg.norm(forces, axis=1)
    assert mag.max() / mag.min() > 1.1
    # fore/aft asymmetry: flow towards the nose vs towards the tail
    assert abs(mag[0] - mag[36]) / mag.mean() > 0.03
    bias = np.degrees(np.angle(np.exp(1j * (np.arctan2(forces[:, 1], forces[:, 0]) - betas))))
    assert 0.5 < np.abs(bias).max() < 10.0


def test_quadratic_term_dominates_at_high_speed() -> None:
    for af in AIRFRAMES.values():
        aero = AeroModel(af)
        t_sum = af.mass_kg * 9.80665
        f = [aero.drag_magnitude(v, math.pi / 8, t_sum) for v in (2.0, 4.0, 12.0, 24.0)]
        assert f[1] / f[0] < 3.5  # mostly linear at low speed
        assert f[3] / f[2] > 3.0  # mostly quadratic at high speed


def test_axial_inflow_changes_thrust_in_climbs_and_descents() -> None:
    rec = fly("vertical-sweep", rate_hz=20.0, duration_s=90.0)
    t, fz, vd = rec["t_s"], rec["fe_n"][:, 2], rec["true_vel_n"][:, 2]
    hover = fz[(t > 15) & (t < 28)].mean()
    climb = fz[(vd < -0.95) & (vd > -1.05)].mean()
    descent = fz[(vd > 0.95) & (vd < 1.05)].mean()
    # climbing: the air enters the disk from above, thrust drops below the nominal curve,
    # the missing thrust shows as a downward (+z) external force; descending the reverse
    assert climb > hover + 0.5
    assert descent < hover - 0.5


def test_translational_lift_and_rotor_drag_scale_with_thrust() -> None:
    aero = AeroModel(M300)
    assert aero.edgewise_factor(5.0, 0.0) > aero.edgewise_factor(2.0, 0.0) > 1.0
    f1 = aero.forces(3.0, 0.0, 0.0, 40.0)[0]
    f2 = aero.forces(3.0, 0.0, 0.0, 80.0)[0]
    assert f2 - f1 == pytest.approx(M300.rotor_drag * 40.0 * 3.0, rel=1e-9)


def test_tunnel_sweep_force_map_is_nonlinear_and_anisotropic() -> None:
    rec = fly("tunnel-sweep-short", rate_hz=10.0)
    t, fe = rec["t_s"], rec["fe_n"]
    mags: dict[float, list[float]] = {}
    for k, speed in enumerate((0.0, 2.0, 4.0, 6.0, 8.0)):
        for j in range(8):  # 45° yaw holds of 10 s after a 6 s ramp, blocks of 86 s
            t0 = 10.0 + 86.0 * k + 6.0 + 10.0 * j + 5.0
            sel = (t > t0) & (t < t0 + 5.0)
            mags.setdefault(speed, []).append(float(np.hypot(*fe[sel, :2].mean(axis=0))))
    m = {s: np.array(v) for s, v in mags.items()}
    assert m[0.0].max() < 0.05
    assert m[8.0].max() / m[8.0].min() > 1.1  # the same wind speed, different forces
    mean = {s: v.mean() for s, v in m.items()}
    assert mean[8.0] / mean[4.0] > 2.8  # more than linear: quadratic drag dominates
    assert mean[4.0] / mean[2.0] > 2.2
