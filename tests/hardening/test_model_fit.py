"""A model used with a vehicle file it was not calibrated for is refused, naming the keys;
a model from before the fingerprint was recorded still loads, with a warning."""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import pytest

from tests.evaluation import synth
from tests.service.harness import MODEL, VEHICLE
from windd.cli import main
from windd.config import load_vehicle
from windd.model_file import FINGERPRINT, ModelFileError, load_model, save_model

SMALL = VEHICLE.with_name("sim-small.yaml")


def _misfit_vehicle(tmp_path: Path) -> Path:
    """sim-small's airframe (1.5 kg, its own thrust curve and gains) under sim-m300's name:
    the name check alone lets the shipped sim-m300 model through."""
    p = tmp_path / "small-as-m300.yaml"
    p.write_text(SMALL.read_text().replace("name: sim-small", "name: sim-m300"))
    return p


def test_the_shipped_model_refuses_a_vehicle_file_it_does_not_fit(tmp_path, capsys):
    veh = _misfit_vehicle(tmp_path)
    assert main(["check-config", "--vehicle", str(veh), "--model", str(MODEL)]) == 78
    err = capsys.readouterr().err
    for key in ("mass_kg", "thrust.rpm.coefficients_n", "thrust.rpm.rpm_max",
                "observer.gain_kg_s"):
        assert key in err, err
    assert "6.5 in the model, 1.5 in the vehicle file" in err
    log = tmp_path / "log.csv"
    b, _ = synth.tunnel_sweep(speeds=(0, 2), yaw_step_deg=180.0)
    synth.write_log(log, b)
    assert main(["replay", "--vehicle", str(veh), "--model", str(MODEL), "--log", str(log),
                 "--out", str(tmp_path / "o")]) == 78
    cfg = tmp_path / "windd.yaml"
    cfg.write_text(f"vehicle: {veh}\nmodel: {MODEL}\nautopilot: {{url: 'tcp:127.0.0.1:9'}}\n")
    assert main(["run", "--config", str(cfg)]) == 78
    assert "mass_kg" in capsys.readouterr().err


@pytest.mark.parametrize("edit, key", [
    (("rotors: 4", "rotors: 6"), "rotors"),
    (("gain_kg_s: [13.0, 13.0, 13.0]", "gain_kg_s: [6.5, 6.5, 6.5]"), "observer.gain_kg_s"),
    (("observer:\n", "filter: {rate_hz: 100}\nobserver:\n"), "filter.rate_hz"),
    (("observer:\n", "observer:\n  horizontal_input: full\n"), "observer.horizontal_input"),
    (("source: rpm", "source: pwm"), "thrust.source"),
])
def test_each_calibration_dependency_is_checked(tmp_path, edit, key):
    p = tmp_path / "v.yaml"
    text = VEHICLE.read_text()
    assert edit[0] in text
    p.write_text(text.replace(edit[0], edit[1], 1))
    v = load_vehicle(p)
    with pytest.raises(ModelFileError) as err:
        load_model(MODEL, vehicle=v.name, fingerprint=v.fingerprint())
    assert key in str(err.value)


def test_a_model_without_fingerprint_loads_with_a_warning(tmp_path):
    v = load_vehicle(VEHICLE)
    m = load_model(MODEL, vehicle=v.name, fingerprint=v.fingerprint())
    assert m.meta[FINGERPRINT] == v.fingerprint()
    del m.meta[FINGERPRINT]
    old = save_model(m, tmp_path / "old.npz", created=datetime.fromisoformat(m.meta["created"]))
    said: list[str] = []
    again = load_model(old, vehicle=v.name, fingerprint=v.fingerprint(), warn=said.append)
    assert FINGERPRINT not in again.meta
    assert len(said) == 1 and "unchecked" in said[0]
    small = load_vehicle(_misfit_vehicle(tmp_path))
    load_model(old, vehicle=small.name, fingerprint=small.fingerprint(), warn=said.append)
    assert len(said) == 2  # unknown is not refused


def test_calibrate_records_the_fingerprint(tmp_path):
    b, wind = synth.tunnel_sweep(speeds=(0, 3, 6), yaw_step_deg=90.0, seed=2)
    log = synth.write_log(tmp_path / "f.csv", b)
    truth = synth.write_truth(tmp_path / "t.csv", b.time_us, wind)
    out = tmp_path / "m.npz"
    assert main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(log), "--truth",
                 str(truth), "--out", str(out), "--no-noise-pass"]) == 0
    v = load_vehicle(synth.VEHICLE)
    assert load_model(out, vehicle=v.name, fingerprint=v.fingerprint()).meta[FINGERPRINT] \
        == v.fingerprint()
    assert out.stat().st_mode & 0o044, "a model only its writer can read"
