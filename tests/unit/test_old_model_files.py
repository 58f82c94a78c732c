"""A model file written by an older windd (schema 2, whose TPS coefficients came from
SciPy's RBFInterpolator internals) still evaluates as it did: windd rebuilds the TPS with
its own solve on load, checks it against the stored sums, and the predictions equal the
recorded ones to 1e-9 m/s — and SciPy's public RBFInterpolator, refitted on the same
centres, agrees with windd's evaluation to 1e-9 whatever SciPy version is installed."""

import json
from pathlib import Path

import numpy as np
import pytest

from windd.model_file import load_model

DATA = Path(__file__).resolve().parents[1] / "data"
OLD = DATA / "sim-m300-schema2.npz"
"""The demo model as shipped before schema 3 (git 91823ea), kept as it was written."""
RECORDED = DATA / "sim-m300-schema2.predictions.json"
"""Its predictions (vector, scalar, hybrid; NED-relative m/s) at 60 forces in its range."""


@pytest.fixture(scope="module")
def old():
    return load_model(OLD)


@pytest.mark.parametrize("form", ["vector", "scalar", "hybrid"])
def test_an_old_model_file_predicts_what_it_did(old, form: str) -> None:
    rec = json.loads(RECORDED.read_text())
    got = np.asarray(old.predict(np.asarray(rec["forces_n"]), form))
    assert np.allclose(got, np.asarray(rec[form]), rtol=0.0, atol=1e-9)


def test_scipy_public_rbf_agrees_with_the_stored_map(old) -> None:
    rec = np.asarray(json.loads(RECORDED.read_text())["forces_n"])[:, :2]
    assert old.meta.get("schema_version", 2) <= 2
    assert np.allclose(old.vector.reference(rec), old.vector(rec), rtol=0.0, atol=1e-9)
