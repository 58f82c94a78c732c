"""Vehicle files: the shipped ones load; every kind of bad value names its key (exit 78)."""

import copy
import math
from pathlib import Path

import pytest
import yaml

from windd.cli import main
from windd.config import load_vehicle
from windd.schema import ConfigError

ROOT = Path(__file__).resolve().parents[2]
VEHICLES = sorted((ROOT / "configs" / "vehicles").glob("*.yaml"))

GOOD = {
    "name": "t", "mass_kg": 6.5, "rotors": 4,
    "thrust": {"source": "rpm", "rpm": {"coefficients_n": [0.01, 11.0, 207.0], "rpm_max": 9551}},
    "observer": {"gain_kg_s": [13, 13, 13]},
    "filter": {"rate_hz": 50, "schedule_speed_m_s": [0, 5], "schedule_tau_s": [2, 0.5]},
}


@pytest.mark.parametrize("path", VEHICLES, ids=lambda p: p.name)
def test_shipped_vehicle_files_load(path: Path) -> None:
    cfg = load_vehicle(path)
    assert cfg.mass_kg > 0 and cfg.rotors >= 1
    params = cfg.estimator_params()
    assert 0 < params.dt_s * min(params.gains_kg_s) / params.mass_kg <= 1


def test_m300_thrust_curve_is_the_papers() -> None:
    cfg = load_vehicle(ROOT / "configs/vehicles/m300-barrel.yaml")
    omega = 3000 * 1.047e-4
    per_rotor = 207 * omega**2 + 11.34 * omega + 0.01315
    assert cfg.thrust_model().total((3000.0,) * 4) == pytest.approx(4 * per_rotor)


def _set(d: dict, path: str, value: object) -> dict:
    d = copy.deepcopy(d)
    keys = path.split(".")
    cur = d
    for k in keys[:-1]:
        cur = cur[k]
    if value is KeyError:
        del cur[keys[-1]]
    else:
        cur[keys[-1]] = value
    return d


BAD = [
    ("name", KeyError, "name", "missing"),
    ("mass_kg", KeyError, "mass_kg", "missing"),
    ("mass_kg", "heavy", "mass_kg", "a number > 0"),
    ("mass_kg", -1.0, "mass_kg", "> 0"),
    ("mass_kg", True, "mass_kg", "a number"),
    ("rotors", 2.5, "rotors", "an integer"),
    ("rotors", 0, "rotors", ">= 1"),
    ("thrust.source", "magic", "thrust.source", "one of rpm, pwm, thrust"),
    ("thrust.rpm", KeyError, "thrust.rpm", "missing"),
    ("thrust.rpm.rpm_max", -5, "thrust.rpm.rpm_max", "> 0"),
    ("thrust.rpm.coefficients_n", [], "thrust.rpm.coefficients_n", "1 to 6"),
    ("thrust.rpm.coefficients_n", [1, "x"], "thrust.rpm.coefficients_n[1]", "a number"),
    ("thrust.rpm.colour", "red", "thrust.rpm.colour", "not a known key"),
    ("observer.gain_kg_s", [1, 2], "observer.gain_kg_s", "a list of 3 values"),
    ("observer.gain_kg_s", [13, 13, 1e6], "observer.gain_kg_s (z)", "stable"),
    ("filter.rate_hz", 0, "filter.rate_hz", ">= 1"),
    ("filter.schedule_tau_s", [1, 2, 3], "filter.schedule_tau_s", "as many values"),
    ("filter.schedule_speed_m_s", [5, 1], "filter.schedule_speed_m_s", "increasing"),
    ("filter.lag_matching", "yes", "filter.lag_matching", "true or false"),
    ("offset_learning", {"bound_n": 0}, "offset_learning.bound_n", "> 0"),
    ("extra", 1, "extra", "not a known key"),
]


@pytest.mark.parametrize("key,value,path,words", BAD, ids=[f"{b[0]}={b[1]!r}" for b in BAD])
def test_bad_value_names_key_and_expectation(tmp_path: Path, key: str, value: object,
                                             path: str, words: str) -> None:
    f = tmp_path / "v.yaml"
    f.write_text(yaml.safe_dump(_set(GOOD, key, value)))
    with pytest.raises(ConfigError) as info:
        load_vehicle(f)
    msg = str(info.value)
    assert msg.startswith(f"{f}: {path}:"), msg
    assert words in msg, msg


def test_exactly_one_rpm_scale(tmp_path: Path) -> None:
    f = tmp_path / "v.yaml"
    f.write_text(yaml.safe_dump(_set(GOOD, "thrust.rpm.omega_per_rpm", 1e-4)))
    with pytest.raises(ConfigError, match="exactly one of rpm_max or omega_per_rpm"):
        load_vehicle(f)


def test_unreadable_and_syntax_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="a readable file"):
        load_vehicle(tmp_path / "nope.yaml")
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\nmass_kg: [1, 2\n")
    with pytest.raises(ConfigError, match=r"valid YAML \(syntax error at line"):
        load_vehicle(f)
    f.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match="a mapping"):
        load_vehicle(f)


def test_cli_exits_78_with_the_message(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    f = tmp_path / "v.yaml"
    f.write_text(yaml.safe_dump(_set(GOOD, "mass_kg", -3)))
    assert main(["check-config", "--vehicle", str(f)]) == 78
    err = capsys.readouterr().err
    assert "mass_kg: expected a number > 0 and <= 1000, got -3" in err
    assert main(["check-config", "--vehicle", str(VEHICLES[0])]) == 0


def test_config_errors_cross_a_process_boundary_whole() -> None:
    """A calibration in a worker process that meets a bad vehicle file reports the key."""
    import pickle

    from windd.schema import ConfigError

    err = pickle.loads(pickle.dumps(ConfigError("filter.rate_hz", "a number > 0", -1, "v.yaml")))
    assert (err.key, err.got, str(err)) == (
        "filter.rate_hz", -1, "v.yaml: filter.rate_hz: expected a number > 0, got -1")
    err = pickle.loads(pickle.dumps(ConfigError("mass_kg", "required", source="v.yaml")))
    assert str(err) == "v.yaml: mass_kg: required"


def test_an_unmeasured_imu_gets_the_wide_prior_and_the_simulators_state_theirs(
        tmp_path: Path) -> None:
    # A file that says nothing of its IMU gets 4 mg (too tight a prior is the costly
    # mistake: tools/offset_prior_sweep.py); the example file shows that default; the
    # simulator's airframes state their calibrated IMU's 1.5 mg.
    p = tmp_path / "v.yaml"
    p.write_text(yaml.safe_dump(GOOD))
    v = load_vehicle(p)
    assert v.uncertainty.accel_repeat_m_s2 == pytest.approx(0.04)
    assert v.force_bias_sd_n[0] == pytest.approx(0.04 * 6.5)
    example = yaml.safe_load((ROOT / "configs" / "vehicles" / "example.yaml").read_text())
    assert example["uncertainty"]["accel_repeat_m_s2"] == pytest.approx(0.04)
    for af in ("m300", "light", "small"):
        sim = load_vehicle(ROOT / "configs" / "vehicles" / f"sim-{af}.yaml")
        assert sim.uncertainty.accel_repeat_m_s2 == pytest.approx(0.015), af


def test_the_offset_bound_follows_the_prior_unless_the_file_sets_it(tmp_path: Path) -> None:
    p = tmp_path / "v.yaml"
    heavy = _set(_set(GOOD, "mass_kg", 25.0), "uncertainty", {"accel_repeat_m_s2": 0.04})
    p.write_text(yaml.safe_dump(heavy))
    off = load_vehicle(p).estimator_params().offset
    assert off is not None and off.bound_n is None
    assert off.for_force(False).bound == pytest.approx(5.0)      # the accelerometer's 1 N
    level = 25.0 * 9.80665 * math.sin(math.radians(0.2))         # and, where it enters,
    assert off.for_force(True).bound == pytest.approx(5.0 * math.hypot(1.0, level))  # tilt
    p.write_text(yaml.safe_dump(_set(heavy, "offset_learning", {"bound_n": 2.0})))
    assert load_vehicle(p).estimator_params().offset.for_force(False).bound == 2.0
