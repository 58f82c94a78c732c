"""Bad configuration: every key of the daemon config and the vehicle file missing, of the
wrong type, out of range and unknown; unreadable files, YAML syntax errors; broken models.
Each gives one clear message naming the key or the file, and exit code 78 (EX_CONFIG).

The table is derived from the config dataclasses themselves (every field, recursively), so a
key added later is covered without editing this file.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import sys
import typing
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from tests import subproc
from tests.service.harness import MODEL, ROOT, VEHICLE
from windd.cli import main
from windd.config import VehicleConfig, load_vehicle
from windd.service.config import DaemonConfig

EX_CONFIG = 78


def _plain(obj: Any) -> Any:
    """A dataclass as YAML-able plain data (tuples → lists, internal fields dropped)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.metadata.get("internal")}
    if isinstance(obj, tuple | list):
        return [_plain(x) for x in obj]
    return obj


def _vehicle_doc() -> dict:
    doc = _plain(load_vehicle(VEHICLE))
    doc["model"] = str(MODEL)
    return doc


def _daemon_doc() -> dict:
    return {"vehicle": str(VEHICLE), "model": str(MODEL),
            "autopilot": {"url": "tcp:127.0.0.1:9", "baud": 921600, "system_id": 1,
                          "component_id": 1, "reconnect_min_s": 0.5, "reconnect_max_s": 10.0,
                          "silence_timeout_s": 5.0,
                          "signing": {"key_file": "/nonexistent/signing.key",
                                      "allow_unsigned": False, "timestamp_file": None,
                                      "link_id": 0}},
            "gcs": ["udpout:127.0.0.1:14550"],
            **{k: _plain(getattr(DaemonConfig, k, None) or f.default_factory())  # type: ignore[misc]
               for k, f in DaemonConfig.__dataclass_fields__.items()
               if f.default_factory is not dataclasses.MISSING}}


def _cases(cls: type, doc: dict, path: str = "") -> list[tuple[str, str, Any]]:
    """(case id, key path, mutated document) for every field of ``cls`` under ``doc``."""
    out: list[tuple[str, str, Any]] = []
    hints = typing.get_type_hints(cls)
    out.append((f"unknown:{path or '.'}", _join(path, "bogus_key"),
                _set(doc, path, "bogus_key", 1)))
    for f in dataclasses.fields(cls):
        if f.metadata.get("internal"):
            continue
        key = _join(path, f.name)
        tp = hints[f.name]
        inner = [a for a in typing.get_args(tp) if a is not type(None)] or [tp]
        sub = inner[0] if dataclasses.is_dataclass(inner[0]) else None
        required = f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING
        if required:
            out.append((f"missing:{key}", key, _del(doc, path, f.name)))
        wrong = "not-a-mapping" if sub else {"a": 1}
        out.append((f"type:{key}", key, _set(doc, path, f.name, wrong)))
        m = f.metadata
        if "max" in m:
            out.append((f"above:{key}", key, _set(doc, path, f.name, _like(tp, m["max"] + 1))))
        if "min" in m or "gt" in m:
            lo = m["min"] - 1 if "min" in m else m["gt"]
            out.append((f"below:{key}", key, _set(doc, path, f.name, _like(tp, lo))))
        if sub is not None and isinstance(_get(doc, key), dict):
            out += _cases(sub, doc, key)
    return out


def _like(tp: Any, v: float) -> Any:
    """``v`` shaped as field type ``tp`` (a list of it for a tuple field)."""
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) is tuple or any(typing.get_origin(a) is tuple for a in args):
        n = len(_first_tuple(tp))
        return [v] * (n if n and _first_tuple(tp)[-1] is not Ellipsis else 3)
    return int(v) if tp is int or int in args else v


def _first_tuple(tp: Any) -> tuple:
    if typing.get_origin(tp) is tuple:
        return typing.get_args(tp)
    for a in typing.get_args(tp):
        if typing.get_origin(a) is tuple:
            return typing.get_args(a)
    return ()


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _get(doc: dict, path: str) -> Any:
    node: Any = doc
    for part in path.split(".") if path else []:
        node = node[part]
    return node


def _set(doc: dict, path: str, key: str, value: Any) -> dict:
    d = copy.deepcopy(doc)
    _get(d, path)[key] = value
    return d


def _del(doc: dict, path: str, key: str) -> dict:
    d = copy.deepcopy(doc)
    _get(d, path).pop(key, None)
    return d


VEHICLE_CASES = _cases(VehicleConfig, _vehicle_doc())
DAEMON_CASES = _cases(DaemonConfig, _daemon_doc())


def _write(p: Path, doc: Any) -> Path:
    p.write_text(yaml.safe_dump(doc, sort_keys=False))
    return p


def _one_error(capsys, *names: str) -> str:
    err = capsys.readouterr().err.strip()
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("windd: configuration error: "), err
    for n in names:
        assert n in err, (n, err)
    return err


def test_the_table_covers_every_kind():
    kinds = {c[0].split(":")[0] for c in VEHICLE_CASES + DAEMON_CASES}
    assert kinds == {"unknown", "missing", "type", "above", "below"}
    assert len(VEHICLE_CASES) > 40 and len(DAEMON_CASES) > 50


def test_base_documents_are_valid(tmp_path):
    assert main(["check-config", "--vehicle", str(_write(tmp_path / "v.yaml",
                                                         _vehicle_doc()))]) == 0
    from windd.service.config import load_daemon_config

    load_daemon_config(_write(tmp_path / "d.yaml", _daemon_doc()))


@pytest.mark.parametrize("case", VEHICLE_CASES, ids=[c[0] for c in VEHICLE_CASES])
def test_vehicle_file_errors(tmp_path, capsys, case):
    _, key, doc = case
    f = _write(tmp_path / "v.yaml", doc)
    assert main(["check-config", "--vehicle", str(f)]) == EX_CONFIG
    _one_error(capsys, str(f), key)


@pytest.mark.timeout(40)
@pytest.mark.parametrize("case", DAEMON_CASES, ids=[c[0] for c in DAEMON_CASES])
def test_daemon_config_errors(tmp_path, capsys, case):
    _, key, doc = case
    f = _write(tmp_path / "windd.yaml", doc)
    assert main(["run", "--config", str(f)]) == EX_CONFIG
    # a bad vehicle/model path is reported with that file's name
    _one_error(capsys, key if not key.endswith(("vehicle", "model")) else "")


def test_bad_vehicle_file_via_run(tmp_path, capsys):
    v = _write(tmp_path / "v.yaml", _set(_vehicle_doc(), "", "mass_kg", -3))
    d = _write(tmp_path / "windd.yaml", {**_daemon_doc(), "vehicle": str(v)})
    assert main(["run", "--config", str(d)]) == EX_CONFIG
    _one_error(capsys, str(v), "mass_kg")


def _unreadable(tmp: Path) -> Path:
    p = tmp / "dir.yaml"
    p.mkdir()  # a directory: open() fails with EISDIR even for root
    return p


FILE_CASES = {
    "unreadable": (_unreadable, "a readable file"),
    "absent": (lambda tmp: tmp / "nope.yaml", "a readable file"),
    "syntax": (lambda tmp: _text(tmp, "name: [unclosed\n"), "syntax error"),
    "not_utf8": (lambda tmp: _bytes(tmp, b"\xff\xfe\x00bad"), "UTF-8"),
    "not_mapping": (lambda tmp: _text(tmp, "- 1\n- 2\n"), "a mapping"),
}


def _text(tmp: Path, s: str) -> Path:
    p = tmp / "f.yaml"
    p.write_text(s)
    return p


def _bytes(tmp: Path, b: bytes) -> Path:
    p = tmp / "f.yaml"
    p.write_bytes(b)
    return p


@pytest.mark.parametrize("which", ["vehicle", "daemon"])
@pytest.mark.parametrize("name", list(FILE_CASES))
def test_file_errors(tmp_path, capsys, which, name):
    make, words = FILE_CASES[name]
    f = make(tmp_path)
    if which == "vehicle":
        rc = main(["check-config", "--vehicle", str(f)])
    else:
        rc = main(["run", "--config", str(f)])
    assert rc == EX_CONFIG
    _one_error(capsys, str(f), words)


def _model_with_meta(tmp: Path, **changes: Any) -> Path:
    with np.load(MODEL, allow_pickle=False) as npz:
        arrays = {k: np.asarray(npz[k]) for k in npz.files}
    meta = json.loads(str(arrays.pop("meta")))
    meta.update(changes)
    p = tmp / "m.npz"
    np.savez(p, meta=np.array(json.dumps(meta)), **arrays)
    return p


def _truncated(tmp: Path) -> Path:
    p = tmp / "m.npz"
    p.write_bytes(MODEL.read_bytes()[: MODEL.stat().st_size // 2])
    return p


def _missing_member(tmp: Path) -> Path:
    p = tmp / "m.npz"
    with zipfile.ZipFile(MODEL) as zin, zipfile.ZipFile(p, "w") as zout:
        for item in zin.infolist():
            if item.filename != "f_c.npy":
                zout.writestr(item, zin.read(item.filename))
    return p


MODEL_CASES = {
    "truncated": (_truncated, "truncated or corrupt"),
    "garbage": (lambda tmp: _bytes(tmp, b"PK\x03\x04" + b"\x00" * 64), "corrupt"),
    "absent": (lambda tmp: tmp / "none.npz", "no such model file"),
    "schema": (lambda tmp: _model_with_meta(tmp, schema_version=999), "schema version"),
    "format": (lambda tmp: _model_with_meta(tmp, format="something-else"), "not a windd model"),
    "other_vehicle": (lambda tmp: _model_with_meta(tmp, vehicle="other-drone"),
                      "calibrated for vehicle 'other-drone'"),
    "member_missing": (_missing_member, "m.npz"),
}


@pytest.mark.timeout(40)
@pytest.mark.parametrize("via", ["check-config", "run"])
@pytest.mark.parametrize("name", list(MODEL_CASES))
def test_model_errors(tmp_path, capsys, via, name):
    make, words = MODEL_CASES[name]
    m = make(tmp_path)
    if via == "check-config":
        rc = main(["check-config", "--vehicle", str(VEHICLE), "--model", str(m)])
    else:
        rc = main(["run", "--autopilot", "tcp:127.0.0.1:9", "--vehicle", str(VEHICLE),
                   "--model", str(m)])
    assert rc == EX_CONFIG
    _one_error(capsys, str(m), words)


@pytest.mark.timeout(120)
def test_windd_run_process_exits_78_with_one_line(tmp_path):
    f = _write(tmp_path / "windd.yaml", _set(_daemon_doc(), "max_age", "imu_ms", 0))
    p = subproc.run([sys.executable, "-m", "windd", "run", "--config", str(f)], cwd=ROOT,
                    timeout=100, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert p.returncode == EX_CONFIG
    assert p.stderr.strip().count("\n") == 0 and "max_age.imu_ms" in p.stderr


@pytest.mark.parametrize(("key", "field", "allowed"), [
    ("filter", "form", "one of model, vector, scalar, hybrid"),
    ("observer", "horizontal_input", "one of full, thrust-free"),
])
def test_a_bad_mode_names_the_key_and_the_allowed_values(tmp_path, capsys, key, field,
                                                         allowed):
    f = _write(tmp_path / "v.yaml", _set(_vehicle_doc(), key, field, "vectr"))
    assert main(["check-config", "--vehicle", str(f)]) == EX_CONFIG
    _one_error(capsys, str(f), f"{key}.{field}", allowed, "vectr")
