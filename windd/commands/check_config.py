"""``windd check-config``: load and validate a vehicle file (and its model) without running."""

from __future__ import annotations

import argparse
import sys

from windd.config import load_vehicle
from windd.model_file import load_model


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check-config", help="validate a vehicle file and its model",
                       description="Load a vehicle file (and the model it names, if any); "
                       "print a summary, or the first error with its key (exit 78).")
    p.add_argument("--vehicle", required=True, help="vehicle YAML file")
    p.add_argument("--model", help="model file (overrides the vehicle file's)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cfg = load_vehicle(args.vehicle)
    k = cfg.gains_kg_s
    print(f"vehicle {cfg.name!r}: {cfg.mass_kg} kg, {cfg.rotors} rotors, thrust from "
          f"{cfg.thrust.source}, observer τ = {cfg.mass_kg / k[0]:.2f}/{cfg.mass_kg / k[1]:.2f}/"
          f"{cfg.mass_kg / k[2]:.2f} s, {cfg.filter.rate_hz:g} Hz")
    path = args.model or cfg.model_path()
    if path:
        m = load_model(path, vehicle=cfg.name, fingerprint=cfg.fingerprint(),
                       warn=lambda t: print(f"warning: {t}", file=sys.stderr))
        print(f"model {path}: {m.meta.get('n_points')} points, form {m.form}, "
              f"λ {m.vector.smoothing:g}/{m.scalar.smoothing:g}, vertical degree "
              f"{m.vertical.degree}, made {m.meta.get('created')}")
    return 0
