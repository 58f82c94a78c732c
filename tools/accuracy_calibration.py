"""The calibrations of tools/bench_accuracy.py: windd's models and the baselines' maps.

windd is calibrated by its own command (``windd calibrate``, :func:`windd.cli.main`, run in
this process with its output in a ``.log`` beside the model): from the tunnel and vertical
sweeps with the simulator's truth (:func:`calibrate_windd`; its ``--cv levels`` twin at
:func:`levels_model_path`), or from the calibration pattern without it
(:func:`calibrate_pattern`). The baselines (windd.baselines) are fitted on the same logs'
steady windows against the true airflow (:func:`fit_baseline_maps`).
"""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
from accuracy_flights import load_flight

from windd.baselines import Selection, TrainingSet, fit_baselines, training_set
from windd.config import load_vehicle


def _windd_cli(args: list[str], log_path: Path) -> int:
    """``windd ARGS`` in this process (windd.cli.main), its output into ``log_path``."""
    from windd.cli import main as windd_main

    log_path.parent.mkdir(parents=True, exist_ok=True)
    with log_path.open("w") as fh, contextlib.redirect_stdout(fh), \
            contextlib.redirect_stderr(fh):
        try:
            return windd_main(args)
        except SystemExit as exc:  # argparse
            return int(exc.code or 0)


def _tail(path: Path, n: int = 800) -> str:
    """The last ``n`` characters of ``path`` (a failed command's output), "" without it."""
    return path.read_text(errors="replace")[-n:] if path.exists() else ""


def fit_baseline_maps(vehicle_path: Path, dirs: list[Path], sel: Selection) -> dict:
    """The baselines' maps from the calibration logs (steady windows, true airflow)."""
    vehicle = load_vehicle(vehicle_path)
    params = vehicle.estimator_params()
    sets = []
    for d in dirs:
        f = load_flight(vehicle, d)
        ar_true = f.wind_true - np.asarray(f.batch.vel_n, float)
        sets.append(training_set(params, f.batch, ar_true, sel))
    ts = TrainingSet.concat(sets)
    return {"maps": [m.to_dict() for m in fit_baselines(ts)], "points": len(ts)}


def calibrate_windd(vehicle_path: Path, dirs: list[Path], model_path: Path,
                    extra: tuple[str, ...] = (), reuse: bool = False) -> Path:
    """``windd calibrate`` (its defaults, plus ``extra`` flags) from the logs and their
    truth; its output in ``model_path``'s ``.log`` beside it. ``reuse``: a model already at
    ``model_path`` is kept (``--reuse-models``)."""
    if reuse and model_path.exists():
        return model_path
    args = ["calibrate", "--vehicle", str(vehicle_path)]
    for d in dirs:
        args += ["--log", str(d / "flight.tlog"), "--truth", str(d / "truth.csv")]
    log = model_path.with_suffix(".log")
    rc = _windd_cli([*args, *extra, "--out", str(model_path)], log)
    if rc != 0:
        raise RuntimeError(f"windd calibrate {' '.join(extra)} failed ({rc}): {_tail(log)}")
    return model_path


def calibrate(vehicle_path: Path, dirs: list[Path], model_path: Path, sel: Selection
              ) -> dict:
    """windd's model (``windd calibrate``) and its ``--cv levels`` twin
    (:func:`levels_model_path`), and the baselines' maps, from the same logs."""
    out = fit_baseline_maps(vehicle_path, dirs, sel)
    calibrate_windd(vehicle_path, dirs, model_path)
    calibrate_windd(vehicle_path, dirs, levels_model_path(model_path), ("--cv", "levels"))
    return {**out, "windd_path": "cli"}


def levels_model_path(model_path: Path) -> Path:
    """Where :func:`calibrate` writes the ``--cv levels`` model beside ``model_path``."""
    return model_path.with_name(model_path.stem + "-levels-cv.npz")


def calibrate_pattern(vehicle_path: Path, dirs: list[Path], truth: str, model_path: Path,
                      reuse: bool = False) -> Path:
    """``windd calibrate`` from pattern flights with ``truth`` for each ("still" or
    "unknown-steady[:S]": the simulator's truth.csv is not given to it); ``reuse`` as
    :func:`calibrate_windd`'s."""
    if reuse and model_path.exists():
        return model_path
    logs = [a for d in dirs for a in ("--log", str(d / "flight.tlog"), "--truth", truth)]
    log = model_path.with_suffix(".log")
    rc = _windd_cli(["calibrate", "--vehicle", str(vehicle_path), *logs, "--out",
                     str(model_path)], log)
    if rc != 0:
        raise RuntimeError(f"windd calibrate --truth {truth} failed ({rc}): {_tail(log)}")
    return model_path
