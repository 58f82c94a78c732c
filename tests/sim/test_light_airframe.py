"""The light (~2.6 kg) airframe: its vehicle file, its hover throttle and its drag."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from windd.cli import main
from windd.config import load_vehicle
from windd.core.frames import quat_to_dcm_batch
from windd.sim.airframes import AIRFRAMES, G0, LIGHT
from windd.sim.record import fly
from windd.sim.scenarios import FAN_PREROLL_S, FAN_SPINUP_S

ROOT = Path(__file__).resolve().parents[2]


def test_the_vehicle_file_validates_and_says_only_what_a_user_knows(capsys) -> None:
    path = ROOT / "configs" / "vehicles" / "sim-light.yaml"
    assert main(["check-config", "--vehicle", str(path)]) == 0
    assert LIGHT.vehicle_file.resolve() == path.resolve()  # shipped via windd/data/vehicles
    cfg = load_vehicle(path)
    assert cfg.rotors == LIGHT.n_rotors == 4
    assert cfg.mass_kg != LIGHT.mass_kg and abs(cfg.mass_kg / LIGHT.mass_kg - 1) < 0.02
    assert tuple(cfg.thrust.rpm.coefficients_n) == LIGHT.thrust_nominal
    assert cfg.thrust.rpm.rpm_max == LIGHT.rpm_max
    tau = [cfg.mass_kg / k for k in cfg.observer.gain_kg_s]
    assert tau == pytest.approx([0.5] * 3, abs=0.02)


def test_a_light_quad_with_its_own_drag() -> None:
    assert set(AIRFRAMES) >= {"m300", "small", "light"}
    assert 2.4 < LIGHT.mass_kg < 2.8 and LIGHT.barrel_area_m2 == 0.0
    half_diag = math.hypot(*LIGHT.rotor_xy[0])
    assert half_diag == pytest.approx(0.35)
    assert LIGHT.rotor_diameter_m == pytest.approx(0.254, abs=0.03)  # ~10-inch props
    others = [a for a in AIRFRAMES.values() if a is not LIGHT]
    for field in ("cda_body", "body_4fold", "body_foreaft", "rotor_drag", "k_axial",
                  "thrust_scale", "mocap_misalign_deg"):
        assert all(getattr(LIGHT, field) != getattr(a, field) for a in others), field
    assert all(LIGHT.sensors != a.sensors for a in others)
    t_max = LIGHT.nominal_thrust(1.0) * LIGHT.n_rotors
    assert 2.2 < t_max / (LIGHT.mass_kg * G0) < 3.5  # thrust-to-weight of a lab quad


def test_hovers_at_the_right_throttle() -> None:
    rec = fly("indoor-hover", "light", rate_hz=20.0, duration_s=15.0)
    late = rec["t_s"] > 5.0
    weight = LIGHT.mass_kg * G0
    assert rec["thrust_n"][late].mean() == pytest.approx(weight, rel=2e-3)
    omega = rec["rpm"][late].mean() / LIGHT.rpm_max  # ESC telemetry
    assert 0.55 < omega < 0.68  # ~60 % of full speed: margin to manoeuvre in 12 m/s wind
    # the user's thrust-stand curve at the reported RPM is close to the weight, not exact
    cfg = load_vehicle(LIGHT.vehicle_file)
    c0, c1, c2 = cfg.thrust.rpm.coefficients_n
    om = rec["rpm"][late] / cfg.thrust.rpm.rpm_max
    u_file = (c0 + c1 * om + c2 * om * om).sum(axis=1).mean()
    assert 0.005 < abs(u_file / weight - 1) < 0.05
    pwm = np.asarray(rec["pwm"][late], float).mean()
    assert 1450 < pwm < 1750


def test_few_newtons_of_drag_and_a_moderate_tilt_in_12_m_s() -> None:
    rec = fly("fig8-fan-12.1", "light", rate_hz=20.0, duration_s=FAN_PREROLL_S)
    steady = (rec["t_s"] > FAN_SPINUP_S[1] + 2.0) & (rec["t_s"] < FAN_PREROLL_S)
    drag = np.linalg.norm(rec["drag_n"][steady, :2], axis=1).mean()
    assert 3.0 < drag < 8.0
    z = quat_to_dcm_batch(rec["true_q"][steady])[:, :, 2]
    tilt = np.degrees(np.arccos(z[:, 2])).mean()
    assert 10.0 < tilt < 15.0
