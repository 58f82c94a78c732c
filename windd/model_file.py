"""The model file: a fitted :class:`WindModel` as a versioned ``.npz`` (NumPy zip archive).

Members: the training arrays (``f_c``, ``ar_c`` and optional ``noise_h``, ``noise_v``,
``group``) and ``meta``, a JSON document holding ``format`` = "windd-model", the schema
version, the windd version, the vehicle name, λ, K, J, σ tables, training ranges, CV
scores and the creation time. Loading rebuilds the TPS exactly from the training data and λ.
Pickles are never loaded. Writing is atomic (temporary file, then rename), so a reader
never sees half a model.

The vehicle fingerprint (``meta["vehicle_fingerprint"]``, :meth:`windd.config.
VehicleConfig.fingerprint`) records what the calibration depended on — mass, rotor count,
thrust source and curve, observer gains, tick rate, horizontal input — keyed by the vehicle
file's own key paths. Loading with a fingerprint refuses a model whose recorded values
differ, naming each key; a model without one (written before it was recorded) is loaded
with a warning that the fit is unchecked.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
import warnings
import zipfile
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from windd import __version__
from windd.core.wind_model import READABLE_SCHEMA_VERSIONS, WindModel, model_from_arrays

FORMAT = "windd-model"
FINGERPRINT = "vehicle_fingerprint"
"""The meta key of the vehicle fingerprint."""


class ModelFileError(ValueError):
    """A model file that cannot be used; the message names the file and the reason."""


class ModelFingerprintWarning(UserWarning):
    """A model without a vehicle fingerprint: whether it fits the vehicle file is unknown."""


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool | str) or isinstance(b, bool | str) or a is None or b is None:
        return a == b
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    except (TypeError, ValueError):
        return a == b


def fingerprint_mismatches(stored: Mapping[str, Any], current: Mapping[str, Any]
                           ) -> list[str]:
    """``"KEY: VALUE in the model, VALUE in the vehicle file"`` for each key whose values
    differ (numbers to a relative 1e-9); keys on one side only count as differing."""
    out = []
    for key in sorted(set(stored) | set(current)):
        a, b = stored.get(key, "(absent)"), current.get(key, "(absent)")
        if not _same(a, b):
            out.append(f"{key}: {a} in the model, {b} in the vehicle file")
    return out


def save_model(model: WindModel, path: str | Path, created: datetime | None = None,
               fingerprint: Mapping[str, Any] | None = None) -> Path:
    """Write ``model`` to ``path`` (``.npz``); returns the path written. ``fingerprint``
    (:meth:`windd.config.VehicleConfig.fingerprint` of the calibrated vehicle) is recorded
    in the meta; without it the model's own (if any) is kept."""
    path = Path(path)
    arrays, meta = model.to_arrays()
    meta = dict(meta)
    if fingerprint is not None:
        meta[FINGERPRINT] = dict(fingerprint)
    meta.update(
        format=FORMAT,
        windd_version=__version__,
        created=(created or datetime.now(UTC)).isoformat(timespec="seconds"),
        training_ranges={
            "f_c_min": np.min(arrays["f_c"], axis=0).tolist(),
            "f_c_max": np.max(arrays["f_c"], axis=0).tolist(),
            "ar_c_min": np.min(arrays["ar_c"], axis=0).tolist(),
            "ar_c_max": np.max(arrays["ar_c"], axis=0).tolist(),
        },
    )
    payload = {k: np.asarray(v, float) for k, v in arrays.items()}
    payload["meta"] = np.array(json.dumps(meta, sort_keys=True))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".model-", suffix=".npz", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # as open() would: the daemon's user must read it
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **payload)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load_model(path: str | Path, vehicle: str | None = None,
               fingerprint: Mapping[str, Any] | None = None,
               warn: Callable[[str], None] | None = None) -> WindModel:
    """Read a model file; refuse it (:class:`ModelFileError`) when it is truncated or
    corrupt, of another schema version, (``vehicle`` given) made for another vehicle, or
    (``fingerprint`` given) calibrated with other vehicle values than ``fingerprint``'s — the
    message names every key that differs. A model without a fingerprint is loaded, and
    ``warn(text)`` says so (default: a :class:`ModelFingerprintWarning`)."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k]) for k in npz.files}
    except FileNotFoundError:
        raise ModelFileError(f"{path}: no such model file") from None
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise ModelFileError(
            f"{path}: not a readable windd model (truncated or corrupt: {exc})"
        ) from None
    if "meta" not in arrays:
        raise ModelFileError(f"{path}: not a windd model (no 'meta' member)")
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{path}: model metadata is corrupt ({exc})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise ModelFileError(f"{path}: not a windd model (format is not {FORMAT!r})")
    if meta.get("schema_version") not in READABLE_SCHEMA_VERSIONS:
        readable = ", ".join(map(str, READABLE_SCHEMA_VERSIONS))
        raise ModelFileError(
            f"{path}: model schema version {meta.get('schema_version')!r} is not supported "
            f"(this windd {__version__} reads versions {readable}); recalibrate"
        )
    if vehicle is not None and meta.get("vehicle") != vehicle:
        raise ModelFileError(
            f"{path}: model was calibrated for vehicle {meta.get('vehicle')!r}, "
            f"not {vehicle!r}"
        )
    if fingerprint is not None:
        stored = meta.get(FINGERPRINT)
        if stored is None:
            text = (f"{path}: the model records no vehicle fingerprint (made before windd "
                    f"recorded one), so whether it fits this vehicle file (mass, thrust curve, "
                    f"rotors, observer gains, tick rate, horizontal input) is unchecked; "
                    f"recalibrate to have it checked")
            if warn is not None:
                warn(text)
            else:
                warnings.warn(ModelFingerprintWarning(text), stacklevel=2)
        else:
            diff = fingerprint_mismatches(stored, fingerprint)
            if diff:
                raise ModelFileError(
                    f"{path}: the model was calibrated with other vehicle values than the "
                    f"vehicle file's — {'; '.join(diff)}; recalibrate, or use the vehicle "
                    f"file the model was made with")
    try:
        return model_from_arrays(arrays, meta)
    except ValueError as exc:
        raise ModelFileError(f"{path}: {exc}") from None
