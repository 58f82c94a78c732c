"""tools/bench_accuracy.py --reuse-models keeps a model already in the work directory and
calibrates where there is none (a run that fails here names the CLI's error)."""

from pathlib import Path

import accuracy_calibration
import pytest


def test_a_kept_model_is_not_calibrated_again(tmp_path: Path) -> None:
    model = tmp_path / "model.npz"
    model.write_bytes(b"kept")
    missing = [tmp_path / "no-such-flight"]
    out = accuracy_calibration.calibrate_windd(tmp_path / "no-vehicle.yaml", missing, model,
                                               (), True)
    assert out == model and model.read_bytes() == b"kept"
    assert accuracy_calibration.calibrate_pattern(tmp_path / "no-vehicle.yaml", missing,
                                                  "still", model, True) == model
    # without --reuse-models (or without a model) it calibrates: here it fails, and says so
    with pytest.raises(RuntimeError, match="windd calibrate"):
        accuracy_calibration.calibrate_windd(tmp_path / "no-vehicle.yaml", missing, model)
    with pytest.raises(RuntimeError, match="windd calibrate"):
        accuracy_calibration.calibrate_windd(tmp_path / "no-vehicle.yaml", missing,
                                             tmp_path / "other.npz", (), True)
