"""Model files: exact round trip; truncated, corrupt, wrong-schema and foreign ones refused."""

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from windd import synthetic
from windd.core.model_fit import fit_wind_model
from windd.model_file import ModelFileError, load_model, save_model


@pytest.fixture(scope="module")
def model():
    return fit_wind_model(synthetic.tunnel_table(noise=0.05), "synthetic")


def test_round_trip_predicts_identically(tmp_path: Path, model) -> None:
    p = save_model(model, tmp_path / "m.npz")
    back = load_model(p, vehicle="synthetic")
    f = np.random.default_rng(0).normal(size=(500, 3)) * 5
    for form in ("vector", "scalar"):
        assert np.array_equal(back.predict(f, form), model.predict(f, form))
    assert back.meta["windd_version"] and back.meta["created"]
    assert back.vertical == model.vertical and back.range == model.range
    assert back.sigma_h_vector == model.sigma_h_vector


def test_truncated_file_is_refused(tmp_path: Path, model) -> None:
    p = save_model(model, tmp_path / "m.npz")
    data = p.read_bytes()
    for cut in (10, len(data) // 2, len(data) - 30):
        q = tmp_path / f"cut{cut}.npz"
        q.write_bytes(data[:cut])
        with pytest.raises(ModelFileError, match=f"{q}: .*truncated or corrupt"):
            load_model(q)


def test_flipped_bytes_are_refused(tmp_path: Path, model) -> None:
    p = save_model(model, tmp_path / "m.npz")
    data = bytearray(p.read_bytes())
    data[200] ^= 0xFF
    q = tmp_path / "flip.npz"
    q.write_bytes(bytes(data))
    with pytest.raises(ModelFileError, match=str(q)):
        load_model(q)


def _rewrite_meta(src: Path, dst: Path, **changes) -> None:
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(str(arrays["meta"]))
    meta.update(changes)
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(dst, **arrays)


def test_wrong_schema_version_and_other_vehicle(tmp_path: Path, model) -> None:
    p = save_model(model, tmp_path / "m.npz")
    q = tmp_path / "v99.npz"
    _rewrite_meta(p, q, schema_version=99)
    with pytest.raises(ModelFileError, match="schema version 99 is not supported"):
        load_model(q)
    with pytest.raises(ModelFileError, match="calibrated for vehicle 'synthetic', not 'm300'"):
        load_model(p, vehicle="m300")


def test_not_a_model(tmp_path: Path) -> None:
    q = tmp_path / "other.npz"
    np.savez(q, x=np.zeros(3))
    with pytest.raises(ModelFileError, match="no 'meta' member"):
        load_model(q)
    z = tmp_path / "zip.npz"
    with zipfile.ZipFile(z, "w") as f:
        f.writestr("hello.txt", "hi")
    with pytest.raises(ModelFileError):
        load_model(z)
    with pytest.raises(ModelFileError, match="no such model file"):
        load_model(tmp_path / "missing.npz")


def test_stored_tps_coefficients_load_without_a_refit(tmp_path: Path, model) -> None:
    """The file carries the fitted sums: loading needs neither a refit nor scipy.interpolate
    (a subprocess shows the module is not imported), and predicts bit for bit as the fit."""
    import subprocess
    import sys

    p = save_model(model, tmp_path / "m.npz")
    with np.load(p) as npz:
        assert {"tps_vector_coeffs", "tps_scalar_coeffs", "tps_vector_shift_scale"} <= set(
            npz.files)
    code = ("import sys; from windd.model_file import load_model; "
            f"m = load_model({str(p)!r}); "
            "print('scipy.interpolate' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=Path(__file__).resolve().parents[2], check=True).stdout
    assert out.strip() == "False"
    f = np.random.default_rng(1).normal(size=(300, 3)) * 6
    back = load_model(p)
    for form in ("vector", "scalar", "hybrid"):
        assert np.array_equal(back.predict(f, form), model.predict(f, form))
    # Reference evaluation (SciPy's own, refitted on demand) agrees with the stored sums.
    assert np.allclose(back.vector.reference(f[:, :2]), back.vector(f[:, :2]), atol=1e-9)


def test_coefficients_that_do_not_fit_are_refused(tmp_path: Path, model) -> None:
    p = save_model(model, tmp_path / "m.npz")
    with np.load(p) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["tps_vector_coeffs"] = arrays["tps_vector_coeffs"][:-5]
    q = tmp_path / "bad.npz"
    np.savez(q, **arrays)
    with pytest.raises(ModelFileError, match=f"{q}: the stored vector TPS does not fit"):
        load_model(q)
    arrays["tps_vector_coeffs"] = np.load(p)["tps_vector_coeffs"] * (1 + 1e-4)
    np.savez(q, **arrays)
    with pytest.raises(ModelFileError, match="differs from its rebuild by"):
        load_model(q)
