"""Vehicle and model paths from the daemon's config file, for ``windd replay --config``.

The daemon's own loader (``windd.service.config.load_config``) reads the file, so a config
the daemon would refuse is refused here too, naming the key. Without it (a stripped-down
install) the file is read as YAML and its ``vehicle`` (a path) and optional ``model`` (a
path) keys are taken, relative to the config file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from windd.config import read_yaml
from windd.schema import ConfigError


def _rel(base: Path, p: Any) -> str:
    q = Path(str(p)).expanduser()
    return str(q if q.is_absolute() else base.parent / q)


def vehicle_and_model(path: str | Path) -> tuple[str | None, str | None]:
    """(vehicle file, model file) named by the daemon config at ``path``."""
    try:
        from windd.service.config import load_config  # type: ignore[import-not-found]
    except ImportError:
        load_config = None
    if load_config is not None:
        cfg = load_config(path)
        veh = getattr(cfg, "vehicle_path", None) or getattr(cfg, "vehicle", None)
        model = getattr(cfg, "model_path", None) or getattr(cfg, "model", None)
        if isinstance(veh, str | Path) or veh is None:
            return (None if veh is None else str(veh), None if model is None else str(model))
        src = getattr(veh, "source", None)
        mp = veh.model_path() if hasattr(veh, "model_path") else None
        return (src, str(model) if model else (str(mp) if mp else None))
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(str(path), "a mapping with a 'vehicle' key")
    base = Path(path)
    veh = data.get("vehicle")
    if isinstance(veh, dict):
        veh = veh.get("file") or veh.get("path")
    if veh is None:
        raise ConfigError(f"{path}: vehicle", "the path of a vehicle file")
    model = data.get("model")
    return _rel(base, veh), None if model is None else _rel(base, model)
