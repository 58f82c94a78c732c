#!/usr/bin/env python3
"""Rebuild the calibrated model that ships for the simulated vehicle (windd/data/sim-m300.npz).

Flies the simulator's calibration scenarios offline (``tunnel-sweep-short`` — or the full
``tunnel-sweep`` with ``--full`` — and ``vertical-sweep``) and calibrates from them with
``windd calibrate``'s own code (windd.calib.calibrate: the same segment selection, fit and
noise pass an operator gets). Usage::

    python tools/make_demo_model.py [--out windd/data/sim-m300.npz] [--full] [--seed 0]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from windd.calib.calibrate import calibrate  # noqa: E402
from windd.config import load_vehicle  # noqa: E402
from windd.model_file import save_model  # noqa: E402
from windd.sim.offline import run_offline  # noqa: E402

VEHICLE = ROOT / "configs" / "vehicles" / "sim-m300.yaml"
DEFAULT_OUT = ROOT / "windd" / "data" / "sim-m300.npz"


def build(out: Path, full: bool, seed: int, workdir: Path) -> None:
    vehicle = load_vehicle(VEHICLE)
    scenarios = ["tunnel-sweep" if full else "tunnel-sweep-short", "vertical-sweep"]
    sources = []
    for k, sc in enumerate(scenarios):
        t0 = time.perf_counter()
        d = workdir / sc
        s = run_offline(sc, d, seed=seed + k, airframe="m300")
        print(f"flew {sc}: {s.sim_seconds:.0f} s simulated in {time.perf_counter() - t0:.1f} s",
              flush=True)
        sources.append((d / "flight.tlog", d / "truth.csv"))
    model = calibrate(vehicle, sources).model
    model.meta.update(scenarios=scenarios, seed=seed, made_by="tools/make_demo_model.py")
    save_model(model, out, fingerprint=vehicle.fingerprint())
    print(f"{model.meta['n_points']} points -> {out} (form {model.form}, CV RMS per axis "
          f"{model.meta['cv_rms_h_vector']:.3f} m/s vector / "
          f"{model.meta['cv_rms_h_scalar']:.3f} m/s scalar, vertical "
          f"{model.meta['cv_rms_v']:.3f} m/s)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT)
    ap.add_argument("--full", action="store_true", help="the 1.8 h tunnel-sweep")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--keep", type=Path, help="keep the simulated flights in this folder")
    a = ap.parse_args(argv)
    if a.keep:
        build(a.out, a.full, a.seed, a.keep)
    else:
        with tempfile.TemporaryDirectory(prefix="windd-model-") as tmp:
            build(a.out, a.full, a.seed, Path(tmp))
    return 0


if __name__ == "__main__":
    sys.exit(main())
