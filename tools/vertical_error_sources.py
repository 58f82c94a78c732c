#!/usr/bin/env python3
"""What windd's vertical error follows, on the flights and models a
``tools/bench_accuracy.py --work DIR`` run kept.

windd as shipped (:data:`accuracy_rows.SIGMA_ROW`: hybrid form, offset learning on) on every
seed's validation flight; the vertical error e_z = estimate − the true wind at the vehicle
(m/s, NED, > 0 downward) on the benchmark's ticks (:func:`accuracy_scoring.vehicle_ticks`),
pooled over the seeds, is regressed on the two airflows a rotor disc feels along its axis
(:func:`error_sources`):

* ``a_z``: the vertical airflow, NED (m/s; the true wind minus the logged ground velocity:
  a vertical gust or a climb);
* ``disc``: the horizontal airflow through the tilted disc, A_h · z_b,h (m/s; the true wind
  minus the logged velocity, dotted with the horizontal part of the logged attitude's body
  z axis: what a tilt into, or away from, the airflow adds to the airflow along the rotor
  axis).

Reported per scenario: the RMS of e_z and of σ_v, the ±1σ / ±2σ vertical coverage, the
regression's coefficients (m/s of error per m/s of airflow; 0 where the estimate follows
that airflow) with each regressor's correlation with e_z and SD, the residual RMS, and each
flight's mean e_z.

Usage::

    python tools/vertical_error_sources.py --work /tmp/ba5 [--airframes m300,light]
        [--scenarios outdoor-circle,…] [--jobs 2] [--model model.npz] [--seeds 0,1]

``--model`` reads another model file of each seed directory (one calibrated with other
flags, e.g. ``windd calibrate --vertical-axis body``); ``--seeds`` scores only those seeds.

Prints a table, then one JSON line: {airframe: {scenario: figures}}.
"""

from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from accuracy_flights import VEHICLES, airframe_dir, chosen, load_flight, work_parser  # noqa: E402
from accuracy_rows import COMPARED_ROW, SIGMA_ROW, WINDD_ROWS, RowSpec, windd_estimates  # noqa: E402
from accuracy_scoring import vehicle_ticks  # noqa: E402
from bench_common import die_with_parent, report  # noqa: E402
from sigma_coverage import vertical_coverage  # noqa: E402

from windd.cli import single_blas_thread  # noqa: E402
from windd.config import load_vehicle  # noqa: E402
from windd.core.frames import quat_to_dcm_batch  # noqa: E402

REGRESSORS = ("a_z", "disc")


def disc_flow(q: np.ndarray, air: np.ndarray) -> np.ndarray:
    """The horizontal airflow through the tilted disc (N,) m/s: ``air`` (N, 3) the airflow
    A = wind − velocity (NED m/s) dotted with the horizontal part of the body z axis of the
    attitudes ``q`` (N, 4; w, x, y, z body → NED). A zero quaternion (no attitude yet)
    gives NaN."""
    q = np.asarray(q, float)
    ok = np.linalg.norm(q, axis=1) > 0.5
    out = np.full(len(q), np.nan)
    zb = quat_to_dcm_batch(q[ok])[:, :, 2]          # body z in NED, (M, 3)
    out[ok] = air[ok, 0] * zb[:, 0] + air[ok, 1] * zb[:, 1]
    return out


def error_sources(ez: np.ndarray, a_z: np.ndarray, disc: np.ndarray, sigma_v: np.ndarray
                  ) -> dict:
    """Least squares ez ≈ c₀ + c_z a_z + c_d disc over the ticks (M,) where all are finite
    (module doc; m/s): ``coef`` {const, a_z, disc}, ``corr`` and ``sd`` per regressor, the
    residual RMS, the RMS of ez and σ_v, and the vertical coverage."""
    x = np.c_[ez, a_z, disc, sigma_v]
    x = x[np.isfinite(x).all(axis=1)]
    ez, a_z, disc, sv = x.T
    design = np.c_[np.ones(len(ez)), a_z, disc]
    coef, *_ = np.linalg.lstsq(design, ez, rcond=None)
    res = ez - design @ coef
    c1, c2 = vertical_coverage(ez, sv)
    return {"n": len(ez), "err": float(np.sqrt(np.mean(ez**2))),
            "sigma": float(np.sqrt(np.mean(sv**2))), "cover_1": c1, "cover_2": c2,
            "coef": dict(zip(("const", *REGRESSORS), map(float, coef), strict=True)),
            "corr": {k: float(np.corrcoef(ez, v)[0, 1]) for k, v in zip(REGRESSORS,
                                                                         (a_z, disc),
                                                                         strict=True)},
            "sd": {k: float(v.std()) for k, v in zip(REGRESSORS, (a_z, disc), strict=True)},
            "residual": float(np.sqrt(np.mean(res**2)))}


def scenario(work: str, airframe: str, sc: str, model: str = "model.npz",
             seeds: list[int] | None = None) -> dict:
    """One airframe's scenario over every seed (or ``seeds``) with each seed's ``model``
    file (module doc)."""
    single_blas_thread()
    root = airframe_dir(Path(work), airframe)
    out_dir = root / "vertical-sources" / f"{sc}-{model}"   # one per job: its vehicle variant
    out_dir.mkdir(parents=True, exist_ok=True)
    vpath = VEHICLES[airframe]
    vehicle = load_vehicle(vpath)
    spec = RowSpec(SIGMA_ROW, "tunnel", WINDD_ROWS[COMPARED_ROW][0], learning=True)
    cols, means, eh = [], [], []
    dirs = sorted(root.glob("seed*")) if seeds is None else [root / f"seed{k}" for k in seeds]
    for seed_dir in dirs:
        f = load_flight(vehicle, seed_dir / sc)
        e = windd_estimates(vpath, seed_dir / model, f, spec, out_dir)
        sel = vehicle_ticks(sc, f, e)
        air = f.wind_true - np.asarray(f.batch.vel_n, float)
        ez = e.wind[:, 2] - f.wind_true[:, 2]
        cols.append(np.c_[ez, air[:, 2], disc_flow(f.batch.q, air), e.sigma_v][sel])
        eh.append((e.wind[:, :2] - f.wind_true[:, :2])[sel])
        means.append(float(np.nanmean(ez[sel])))
    out = error_sources(*np.concatenate(cols).T)
    out["flight_mean"] = means
    out["err_h"] = float(np.sqrt(np.mean(np.concatenate(eh) ** 2)))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = work_parser(__doc__)
    ap.add_argument("--model", default="model.npz",
                    help="the model file of each seed directory to score")
    ap.add_argument("--seeds", default=None, help="comma-separated seeds (default: all)")
    a = ap.parse_args(argv)
    airframes, scenarios = chosen(ap, a)
    try:
        seeds = None if a.seeds is None else [int(x) for x in a.seeds.split(",")]
    except ValueError:
        ap.error(f"--seeds: expected comma-separated integers, got {a.seeds!r}")
    for af in airframes:
        root = airframe_dir(a.work, af)
        dirs = (sorted(root.glob("seed*")) if seeds is None
                else [root / f"seed{k}" for k in seeds])
        if missing := [str(d) for d in dirs if not (d / a.model).is_file()]:
            ap.error(f"--model: no {a.model} in {', '.join(missing)}")
    keys = [(af, sc) for af in airframes for sc in scenarios]
    with ProcessPoolExecutor(a.jobs, initializer=die_with_parent) as pool:
        futs = {k: pool.submit(scenario, str(a.work), *k, a.model, seeds) for k in keys}
        done = {k: f.result() for k, f in futs.items()}
    out: dict = {}
    rows = []
    for (af, sc), r in done.items():
        out.setdefault(af, {})[sc] = r
        c, k = r["coef"], r["corr"]
        rows.append((f"{af} {sc}", f"{r['err']:.3f} / {r['sigma']:.3f}",
                     f"m/s (e_z / σ_v RMS; e_h {r['err_h']:.3f} per axis); "
                     f"±1σ {r['cover_1']:.2f}, ±2σ {r['cover_2']:.2f}; "
                     f"per m/s of a_z {c['a_z']:+.2f} (r {k['a_z']:+.2f}), of disc flow "
                     f"{c['disc']:+.2f} (r {k['disc']:+.2f}); residual {r['residual']:.3f}"))
    report("windd's vertical error against the airflow along the rotor axis", rows, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
