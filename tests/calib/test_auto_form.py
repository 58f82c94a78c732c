"""windd calibrate --form auto within the vector family: the hybrid, unless the vehicle file
is a motion-capture lab's (no accelerometer offset, a heading to better than 0.1°)."""

from pathlib import Path

import yaml

from windd import synthetic
from windd.calib.calibrate import auto_vector_form
from windd.config import load_vehicle
from windd.core.model_fit import fit_wind_model

ROOT = Path(__file__).resolve().parents[2]
SIM = ROOT / "configs" / "vehicles" / "sim-m300.yaml"


def _with(tmp_path: Path, **u: float):
    data = yaml.safe_load(SIM.read_text())
    data["uncertainty"] = u
    p = tmp_path / "v.yaml"
    p.write_text(yaml.safe_dump(data))
    return load_vehicle(p)


def test_a_compass_or_an_imu_gets_the_hybrid_and_a_mocap_lab_the_vector(tmp_path) -> None:
    assert auto_vector_form(load_vehicle(SIM)) == "hybrid"
    assert auto_vector_form(load_vehicle(ROOT / "configs" / "vehicles" / "example.yaml")
                            ) == "hybrid"
    mocap = dict(accel_repeat_m_s2=0.0, heading_repeat_deg=0.01)
    assert auto_vector_form(_with(tmp_path, **mocap)) == "vector"
    # either error alone makes the vector TPS learn the calibration flight's own bias
    assert auto_vector_form(_with(tmp_path, accel_repeat_m_s2=0.0,
                                  heading_repeat_deg=0.5)) == "hybrid"
    assert auto_vector_form(_with(tmp_path, accel_repeat_m_s2=0.01,
                                  heading_repeat_deg=0.01)) == "hybrid"


def test_auto_takes_the_callers_vector_family_form_and_scalar_only_on_cv() -> None:
    t = synthetic.tunnel_table(yaw_step_deg=10.0, noise=0.02, side=0.15)
    assert fit_wind_model(t, "s", form="auto").form == "hybrid"
    assert fit_wind_model(t, "s", form="auto", auto_vector="vector").form == "vector"
