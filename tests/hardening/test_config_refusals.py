"""Configuration that used to be silently misread is refused with the key's path (exit 78):
``windd replay --config`` validates with the daemon's loader, a key given twice, an output
rate that does not divide the tick rate, an unknown horizontal form."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from tests.evaluation import synth
from tests.service.harness import MODEL, VEHICLE
from windd.cli import main
from windd.config import load_vehicle
from windd.core.estimator import EstimatorParams, WindEstimator
from windd.schema import ConfigError
from windd.service.config import load_daemon_config
from windd.service.daemon import Daemon

EX_CONFIG = 78


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("log")
    b, _ = synth.tunnel_sweep(speeds=(0, 2), yaw_step_deg=180.0)
    return synth.write_log(d / "f.csv", b)


def _cfg(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "windd.yaml"
    p.write_text(text)
    return p


def test_replay_config_is_validated_by_the_daemons_loader(tmp_path, log, capsys):
    bad = _cfg(tmp_path, f"vehicle: {VEHICLE}\nmodel: {MODEL}\n"
                         "autopilot: {url: 'tcp:127.0.0.1:9'}\noutput: {wind_cov_hz: -1}\n")
    assert main(["replay", "--config", str(bad), "--log", str(log), "--out",
                 str(tmp_path / "o")]) == EX_CONFIG
    err = capsys.readouterr().err
    assert "output.wind_cov_hz" in err and str(bad) in err, err


def test_replay_config_gives_vehicle_model_and_trim_limits(tmp_path, log, capsys):
    """Paths relative to the config file; ``--bias-trim`` takes the config's limits."""
    (tmp_path / "v").mkdir()
    (tmp_path / "v" / "veh.yaml").write_text(VEHICLE.read_text())
    (tmp_path / "v" / "m.npz").write_bytes(MODEL.read_bytes())
    cfg = _cfg(tmp_path, "vehicle: v/veh.yaml\nmodel: v/m.npz\n"
                         "autopilot: {url: 'tcp:127.0.0.1:9'}\n")
    assert main(["replay", "--config", str(cfg), "--log", str(log), "--out",
                 str(tmp_path / "o"), "--bias-trim", "2:8"]) == 0
    out = capsys.readouterr()
    assert "ticks" in out.out, out
    assert (tmp_path / "o" / "trims.json").exists()


@pytest.mark.parametrize("text, key", [
    ("vehicle: a.yaml\nvehicle: b.yaml\nautopilot: {url: 'tcp:127.0.0.1:9'}\n", "vehicle"),
    ("vehicle: v.yaml\nautopilot:\n  url: 'tcp:127.0.0.1:9'\n  system_id: 1\n"
     "  system_id: 2\n", "autopilot.system_id"),
    ("vehicle: v.yaml\nautopilot: {url: 'tcp:127.0.0.1:9'}\ngcs: [{a: 1, a: 2}]\n",
     "gcs[0].a"),
])
def test_a_key_given_twice_is_refused(tmp_path, text, key):
    cfg = _cfg(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_daemon_config(cfg)
    assert f"{key}: a key given once" in str(err.value) and str(cfg) in str(err.value)


def test_a_vehicle_key_given_twice_is_refused(tmp_path, capsys):
    v = tmp_path / "v.yaml"
    v.write_text(VEHICLE.read_text() + "mass_kg: 7.0\n")
    assert main(["check-config", "--vehicle", str(v)]) == EX_CONFIG
    assert "mass_kg: a key given once" in capsys.readouterr().err


@pytest.mark.parametrize("key, hz", [("wind_cov_hz", 15.0), ("wind_cov_hz", 20.0),
                                     ("external_wind_hz", 0.3)])
def test_an_output_rate_that_does_not_divide_the_tick_rate_is_refused(tmp_path, key, hz):
    """Built as ``windd run`` builds it (exit 78 from the CLI: the ConfigError)."""
    cfg = _cfg(tmp_path, f"vehicle: {VEHICLE}\nmodel: {MODEL}\n"
                         f"autopilot: {{url: 'tcp:127.0.0.1:9'}}\noutput: {{{key}: {hz}}}\n")
    with pytest.raises(ConfigError) as err:
        Daemon(load_daemon_config(cfg))
    text = str(err.value)
    assert f"output.{key}" in text and "divides the vehicle's tick rate 50 Hz" in text, text
    assert str(cfg) in text


def test_an_unknown_form_is_refused(tmp_path, capsys):
    v = tmp_path / "v.yaml"
    v.write_text(VEHICLE.read_text() + "filter: {form: vectr}\n")
    assert main(["check-config", "--vehicle", str(v)]) == EX_CONFIG
    assert "filter.form" in capsys.readouterr().err
    params = load_vehicle(VEHICLE).estimator_params()
    with pytest.raises(ValueError, match="form"):
        dataclasses.replace(params, form="vectr")
    with pytest.raises(ValueError, match="form"):
        WindEstimator(EstimatorParams(6.5, (13.0, 13.0, 13.0), params.thrust, form="vectr"))
