"""The offset's prior follows the physics of the force the map reads: an attitude error
moves the heading frame's full force (the thrust vector turned by the estimate), not the
body frame's accelerometer force."""

import dataclasses
import math
from pathlib import Path

import pytest

from windd.config import load_vehicle
from windd.core.estimates import EstimatorParams
from windd.core.estimator import WindEstimator
from windd.core.offset import OffsetParams, attitude_enters_force
from windd.core.thrust import DirectThrust

ROOT = Path(__file__).resolve().parents[2]

P = OffsetParams(prior_sd_n=(0.1, 0.1), level_sd_n=(0.2, 0.2), wander_sd_n=(0.15, 0.15))


@pytest.mark.parametrize(("frame", "horizontal_input", "enters"), [
    ("body", "full", False), ("body", "thrust-free", False),
    ("heading", "full", True), ("heading", "thrust-free", False)])
def test_the_attitude_enters_only_the_heading_frames_full_force(frame, horizontal_input,
                                                                 enters) -> None:
    assert attitude_enters_force(frame, horizontal_input) is enters


def test_without_the_attitude_the_level_error_and_its_wander_leave_the_prior() -> None:
    q = P.for_force(False)
    assert q.prior_sd_n == (0.1, 0.1)
    assert q.wander_sd_n == (0.0, 0.0)
    w = P.for_force(True)
    assert w.prior_sd_n[0] == pytest.approx(math.hypot(0.1, 0.2))
    assert w.wander_sd_n == (0.15, 0.15)


def test_acceleration_from_velocity_puts_the_level_error_back() -> None:
    derived = OffsetParams(prior_sd_n=(0.0, 0.0), level_sd_n=(0.2, 0.2),
                           wander_sd_n=(0.1, 0.1), attitude_in_force=True)
    assert derived.for_force(False).prior_sd_n == (0.2, 0.2)
    assert derived.for_force(False).wander_sd_n == (0.1, 0.1)


@pytest.mark.parametrize(("frame", "horizontal_input", "var"), [
    ("body", "full", 0.1 ** 2), ("heading", "full", 0.1 ** 2 + 0.2 ** 2 + 0.15 ** 2)])
def test_the_estimator_carries_the_prior_of_its_frame(frame, horizontal_input, var) -> None:
    params = EstimatorParams(mass_kg=2.0, gains_kg_s=(4.0, 4.0, 4.0), thrust=DirectThrust(),
                             frame=frame, horizontal_input=horizontal_input, offset=P)
    cov = WindEstimator(params).offset_state().cov
    assert cov[0][0] == pytest.approx(var)


def test_a_vehicle_file_gives_the_level_error_only_where_it_enters() -> None:
    v = load_vehicle(ROOT / "configs" / "vehicles" / "sim-m300.yaml")
    acc = v.uncertainty.accel_repeat_m_s2 * v.mass_kg
    assert v.horizontal_bias_sd_n("body")[0] == pytest.approx(acc)
    assert v.level_sd_n == pytest.approx(
        v.mass_kg * 9.80665 * math.sin(math.radians(v.uncertainty.level_error_deg)))
    full = dataclasses.replace(v, observer=dataclasses.replace(v.observer,
                                                               horizontal_input="full"))
    assert full.horizontal_bias_sd_n("heading")[0] == pytest.approx(math.hypot(acc,
                                                                               v.level_sd_n))
    assert full.horizontal_bias_sd_n("body")[0] == pytest.approx(acc)
