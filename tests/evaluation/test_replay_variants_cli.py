"""The replay command's variants: listed without a log, the baselines fitted at calibration
and run side by side, a ``valid`` column in every variant CSV, and a log without an
accelerometer said so."""

import numpy as np
import pytest

from tests.evaluation import synth
from windd.cli import main
from windd.model_file import load_model


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory):
    d = tmp_path_factory.mktemp("variants")
    b, wind = synth.tunnel_sweep(speeds=(0.0, 2.0, 4.0, 6.0), yaw_step_deg=45.0, seed=5)
    log = synth.write_log(d / "tunnel.csv", synth.noisy(b, 5))
    truth = synth.write_truth(d / "truth.csv", b.time_us, wind)
    assert main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(log), "--truth",
                 str(truth), "--out", str(d / "m.npz"), "--no-noise-pass"]) == 0
    return d, log, truth


def test_list_variants_needs_no_log_and_names_the_baselines(capsys) -> None:
    assert main(["replay", "--list-variants"]) == 0
    out = capsys.readouterr().out
    for name in ("tilt", "polynomial", "drag", "windd-nolag"):
        assert any(line.split()[0] == name for line in out.splitlines()), name
    assert main(["replay", "--out", "/tmp/x"]) == 2
    assert "--log required" in capsys.readouterr().err


def test_baselines_run_as_variants_with_a_valid_column(calibrated, tmp_path, capsys) -> None:
    d, log, truth = calibrated
    fitted = {b["kind"] for b in load_model(d / "m.npz").meta["baselines"]}
    assert fitted == {"tilt", "polynomial", "drag"}
    out = tmp_path / "r"
    assert main(["replay", "--vehicle", str(synth.VEHICLE), "--model", str(d / "m.npz"),
                 "--log", str(log), "--truth", str(truth), "--out", str(out), "--no-plots",
                 "--variant", "drag", "--variant", "tilt"]) == 0
    for name in ("drag", "tilt"):
        path = out / f"estimates_{name}.csv"
        head = path.read_text().splitlines()[0].split(",")
        assert head[-1] == "valid"
        data = np.loadtxt(path, delimiter=",", skiprows=1)
        v = data[:, head.index("valid")]
        assert v.any() and set(np.unique(v)) <= {0.0, 1.0}
        wind = data[:, [head.index("wind_n"), head.index("wind_e")]]
        assert np.array_equal(np.isfinite(wind).all(axis=1), v == 1)
        assert np.isfinite(data[v == 1, head.index("dir_from_deg")]).all()


def test_a_log_without_accelerometer_is_said_to_derive_it(calibrated, tmp_path, capsys) -> None:
    d, log, truth = calibrated
    lines = log.read_text().splitlines()
    head = lines[0].split(",")
    keep = [i for i, h in enumerate(head) if h not in ("ax", "ay", "az")]
    no_acc = tmp_path / "noacc.csv"
    no_acc.write_text("\n".join(",".join(row.split(",")[i] for i in keep) for row in lines)
                      + "\n")
    assert main(["replay", "--vehicle", str(synth.VEHICLE), "--model", str(d / "m.npz"),
                 "--log", str(no_acc), "--out", str(tmp_path / "r"), "--no-plots"]) == 0
    assert "acceleration derived from velocity" in capsys.readouterr().err
    assert main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(no_acc),
                 "--truth", str(truth), "--out", str(tmp_path / "m2.npz"),
                 "--no-noise-pass"]) == 0
    assert "no accelerometer: acceleration derived from velocity" in capsys.readouterr().out
