"""σ_h carries the flight's heading error against the calibration's: airspeed × the angle,
per axis / √2, the same streaming and batch; none without it; the vehicle file's
``uncertainty.heading_repeat_deg`` sets it (√2 ×: two independent flights)."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from windd import synthetic
from windd.config import load_vehicle
from windd.core.estimates import EstimatorParams, heading_sigma_per_m_s
from windd.core.estimator import WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.core.wind_model import WindModel
from windd.schema import ConfigError

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def model() -> WindModel:
    return fit_wind_model(synthetic.tunnel_table(yaw_step_deg=10.0), "synthetic")


def test_heading_error_adds_airspeed_times_the_angle(model: WindModel) -> None:
    n = 1500
    b, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), np.array([6.0, 2.0, 0.0]))
    base = synthetic.params()
    plain = WindEstimator(base, model).run_batch(b)
    with_h = WindEstimator(dataclasses.replace(base, heading_sd_deg=2.0), model)
    e = with_h.run_batch(b)
    ok = plain.valid & e.valid
    assert ok.sum() > 1000
    speed = np.hypot(e.air_rel_n[ok, 0], e.air_rel_n[ok, 1])
    k = math.sin(math.radians(2.0)) / math.sqrt(2.0)
    assert heading_sigma_per_m_s(2.0) == pytest.approx(k)
    want = np.hypot(plain.sigma_h[ok], k * speed)
    # σ_h is the map-frame airspeed's; the NED airflow has the same length
    np.testing.assert_allclose(e.sigma_h[ok], want, rtol=1e-6)
    assert (e.sigma_h[ok] > plain.sigma_h[ok]).all()
    stream = WindEstimator(dataclasses.replace(base, heading_sd_deg=2.0), model)
    s = [stream.step(b.row(i)) for i in range(n)]
    np.testing.assert_allclose([x.sigma_h for x in s], e.sigma_h, atol=1e-9, equal_nan=True)


def test_heading_sd_is_checked() -> None:
    with pytest.raises(ValueError, match="heading_sd_deg"):
        dataclasses.replace(synthetic.params(), heading_sd_deg=-1.0)
    assert EstimatorParams.__dataclass_fields__["heading_sd_deg"].default == 0.0


def test_the_vehicle_file_sets_it_and_refuses_a_bad_value(tmp_path) -> None:
    src = (ROOT / "configs" / "vehicles" / "sim-m300.yaml").read_text()
    v = load_vehicle(ROOT / "configs" / "vehicles" / "sim-m300.yaml")
    assert v.estimator_params().heading_sd_deg == pytest.approx(
        math.sqrt(2.0) * v.uncertainty.heading_repeat_deg)
    data = yaml.safe_load(src)
    data.setdefault("uncertainty", {})["heading_repeat_deg"] = -2
    bad = tmp_path / "v.yaml"
    bad.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match="heading_repeat_deg"):
        load_vehicle(bad)
