"""Calibration report: text, JSON and figures.

* ``report.txt`` / ``report.json`` — logs and segments, points, chosen form, λ (both
  forms), vertical degrees K and J, cross-validated error overall and per speed level,
  σ tables, and what the coverage lacks;
* ``coverage.png`` — the training data as the paper's figure 5(a): horizontal observer force
  in C in polar form (radius |f_h|, angle atan2(n, m) clockwise from the nose), coloured by
  the true horizontal airspeed; and the vertical data (f_z against A_r,z);
* ``surface.png`` — the fitted horizontal map over (m, n) (figure 5(b)) for the scalar and
  vector forms, and the vertical polynomial.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from windd.calib.calibrate import CalibrationResult
from windd.core.model_fit import cv_tests
from windd.core.tps import MAX_CENTRES, tps_cv_predictions
from windd.core.vertical import vertical_cv_residuals


def _vertical_words(axis: str) -> tuple[str, str]:
    """What a vertical model of ``axis`` reads and gives, in words for the report."""
    if axis == "body":
        return "f_z along the body z axis", "airflow along the body z axis"
    return "f_z (NED)", "A_r,z (NED)"

def cv_by_level(result: CalibrationResult, folds: int = 5, seed: int = 0) -> dict[str, Any]:
    """Held-out errors per speed level, on the folds the fit used: horizontal per-axis RMS
    (m/s) of each form, and the vertical RMS per A_r,z level."""
    m = result.model
    t = m.table
    f, ar = t.f_c, t.ar_c
    tests, _ = cv_tests(t, str(m.meta.get("cv", "random")), folds, seed)
    x = m.tps_inputs(f[:, :2], t.load)   # the inputs the maps were fitted on
    w = None if t.weight is None else np.asarray(t.weight, float) / np.mean(t.weight)
    cap = int(m.meta.get("max_centres", MAX_CENTRES))
    speed = np.hypot(ar[:, 0], ar[:, 1])
    th = np.arctan2(f[:, 1], f[:, 0])
    ps = np.maximum(tps_cv_predictions(x, speed, m.scalar.smoothing, tests=tests, weights=w,
                                       max_centres=cap)[:, 0], 0.0)
    es = np.c_[ps * np.cos(th), ps * np.sin(th)] - ar[:, :2]
    ev = tps_cv_predictions(x, ar[:, :2], m.vector.smoothing, tests=tests, weights=w,
                            max_centres=cap) - ar[:, :2]
    fh = np.hypot(f[:, 0], f[:, 1])
    ez = vertical_cv_residuals(f[:, 2], fh, ar[:, 2], m.vertical.degree,
                               len(m.vertical.fh_coeffs), tests, w)
    lv = np.round(speed).astype(int)
    lz = np.round(ar[:, 2]).astype(int)

    def rms(e: np.ndarray) -> float:
        e = e[np.isfinite(e)]
        return float(math.sqrt(np.mean(e * e))) if e.size else math.nan

    horiz = {str(v): {"n": int((lv == v).sum()), "scalar": rms(es[lv == v]),
                      "vector": rms(ev[lv == v])} for v in np.unique(lv)}
    vert = {str(v): {"n": int((lz == v).sum()), "rms": rms(ez[lz == v])} for v in np.unique(lz)}
    return {"horizontal_per_axis_m_s": horiz, "vertical_m_s": vert}


def report_data(result: CalibrationResult) -> dict[str, Any]:
    """The report as a JSON-able dict."""
    m = result.model
    meta = m.meta
    return {
        "vehicle": m.vehicle,
        "points": len(result.points),
        "logs": [{"log": d.log_path, "truth": d.truth.source, "ticks": len(d.samples),
                  "segments": len(d.segments),
                  **({"mode": lp.mode, "points": lp.points, "used_s": lp.used_s,
                      "dropped_s": lp.dropped_s} if lp is not None else {})}
                 for d, lp in zip(result.logs, result.log_points or [None] * len(result.logs),
                                  strict=True)],
        "frame": m.frame,
        "load_scale": m.load_scale,
        "cv": meta.get("cv"),
        "form": m.form,
        "lambda_scalar": m.scalar.smoothing,
        "lambda_vector": m.vector.smoothing,
        "vertical_axis": m.vertical_axis,
        "vertical_degree_K": m.vertical.degree,
        "vertical_h_degree_J": len(m.vertical.fh_coeffs),
        "cv_rms_h_scalar_m_s": meta.get("cv_rms_h_scalar"),
        "cv_rms_h_vector_m_s": meta.get("cv_rms_h_vector"),
        "cv_rms_v_m_s": meta.get("cv_rms_v"),
        "cv_by_level": cv_by_level(result),
        "sigma_h": {"speeds_m_s": list(m.sigma_h_table().speeds),
                    "sigma_m_s": list(m.sigma_h_table().sigmas)},
        "sigma_v": {"speeds_m_s": list(m.sigma_v.speeds), "sigma_m_s": list(m.sigma_v.sigmas)},
        "noise_h_median_m_s": None if result.noise_h is None else float(
            np.median(result.noise_h)),
        "noise_v_median_m_s": None if result.noise_v is None else float(
            np.median(result.noise_v)),
        "coverage": result.coverage.as_dict(),
    }


def report_text(data: dict[str, Any]) -> str:
    """Human-readable report from :func:`report_data`."""
    lines = [f"windd calibration for vehicle {data['vehicle']!r}: {data['points']} points, "
             f"{data['frame']} frame, load input "
             f"{'on' if data['load_scale'] else 'off'}, {data['cv']} cross-validation"]
    for lg in data["logs"]:
        drops = ", ".join(f"{k} {v:.1f} s" for k, v in lg.get("dropped_s", {}).items() if v)
        lines.append(f"  {lg['log']}  (truth {lg['truth']}): {lg['ticks']} ticks, "
                     f"{lg['segments']} segments"
                     + (f"; {lg['points']} points ({lg['mode']}, {lg['used_s']:.1f} s used)"
                        if "mode" in lg else "")
                     + (f"; dropped {drops}" if drops else ""))
    lines.append(f"form used: {data['form']}  (CV RMS per horizontal axis: scalar "
                 f"{data['cv_rms_h_scalar_m_s']:.3f} m/s, vector {data['cv_rms_h_vector_m_s']:.3f}"
                 f" m/s)")
    lines.append(f"TPS smoothing λ: scalar {data['lambda_scalar']:g}, vector "
                 f"{data['lambda_vector']:g}")
    lines.append(f"vertical polynomial: K = {data['vertical_degree_K']} in f_z, J = "
                 f"{data['vertical_h_degree_J']} in |f_h|; CV RMS {data['cv_rms_v_m_s']:.3f} m/s")
    lines.append("cross-validated error per horizontal speed level (per axis, m/s):")
    lines.append("  level   n   scalar  vector")
    for lv, d in data["cv_by_level"]["horizontal_per_axis_m_s"].items():
        lines.append(f"  {lv:>4} {d['n']:4d}  {d['scalar']:7.3f} {d['vector']:7.3f}")
    lines.append(f"cross-validated vertical error per "
                 f"{_vertical_words(data.get('vertical_axis', 'ned'))[1]} level (m/s):")
    for lv, d in data["cv_by_level"]["vertical_m_s"].items():
        lines.append(f"  {lv:>4} {d['n']:4d}  {d['rms']:7.3f}")
    sh = data["sigma_h"]
    lines.append("σ_h table: " + ", ".join(f"{s:.1f} m/s → {v:.3f}" for s, v in
                                           zip(sh["speeds_m_s"], sh["sigma_m_s"], strict=True)))
    sv = data["sigma_v"]
    lines.append("σ_v table: " + ", ".join(f"{s:.1f} m/s → {v:.3f}" for s, v in
                                           zip(sv["speeds_m_s"], sv["sigma_m_s"], strict=True)))
    lines.append("coverage gaps:")
    lines += [f"  - {g}" for g in data["coverage"]["gaps"]]
    return "\n".join(lines) + "\n"


def plot_coverage(result: CalibrationResult, path: Path) -> Path:
    """The paper's training-data figure (polar force, coloured by airspeed) + vertical data."""
    f, ar = result.points.f_c, result.points.ar_c
    sp = np.hypot(ar[:, 0], ar[:, 1])
    fig = plt.figure(figsize=(10, 4.6))
    ax = fig.add_subplot(1, 2, 1, projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    sc = ax.scatter(np.arctan2(f[:, 1], f[:, 0]), np.hypot(f[:, 0], f[:, 1]), c=sp, s=14,
                    cmap="viridis")
    fig.colorbar(sc, ax=ax, pad=0.1, label="true horizontal airspeed |A_r| (m/s)")
    ax.set_title("horizontal force in C: |f_h| (N), direction atan2(n, m)", fontsize=9)
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.scatter(f[:, 2], ar[:, 2], c=sp, s=14, cmap="viridis")
    fz_word, az_word = _vertical_words(result.model.vertical_axis)
    ax2.set_xlabel(f"observer {fz_word} (N)")
    ax2.set_ylabel(f"true {az_word} (m/s, + = air moving down)")
    ax2.grid(alpha=0.3)
    ax2.set_title("vertical training data", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_surface(result: CalibrationResult, path: Path) -> Path:
    """Fitted horizontal maps over (m, n) and the vertical polynomial."""
    m = result.model
    f, ar = m.table.f_c, m.table.ar_c
    lim = float(np.hypot(f[:, 0], f[:, 1]).max()) * 1.1 or 1.0
    g = np.linspace(-lim, lim, 81)
    gm, gn = np.meshgrid(g, g)
    pts = np.c_[gm.ravel(), gn.ravel(), np.zeros(gm.size)]  # at load factor 1 (level hover)
    zs = np.hypot(*m.predict(pts, "scalar")[:, :2].T).reshape(gm.shape)
    zv = np.hypot(*m.predict(pts, "vector")[:, :2].T).reshape(gm.shape)
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.4))
    sp = np.hypot(ar[:, 0], ar[:, 1])
    for a, z, title in ((ax[0], zs, f"scalar TPS, λ={m.scalar.smoothing:g}"),
                        (ax[1], zv, f"vector TPS |A_r|, λ={m.vector.smoothing:g}")):
        cs = a.contourf(gn, gm, z, levels=20, cmap="viridis")
        a.scatter(f[:, 1], f[:, 0], c=sp, s=10, cmap="viridis", edgecolors="k", linewidths=0.3,
                  vmin=float(z.min()), vmax=float(z.max()))
        fig.colorbar(cs, ax=a, label="|A_r| (m/s)")
        a.set_xlabel(f"n = f_y (N, right; {m.frame} frame)")
        a.set_ylabel(f"m = f_x (N, forward; {m.frame} frame)")
        a.set_title(title + (" (used)" if title.startswith(m.form) else ""), fontsize=9)
        a.set_aspect("equal")
    fz = np.linspace(float(f[:, 2].min()), float(f[:, 2].max()), 200)
    ax[2].scatter(f[:, 2], ar[:, 2], s=10, c="k", label="points")
    for fh in (0.0, float(np.median(np.hypot(f[:, 0], f[:, 1])))):
        ax[2].plot(fz, m.vertical(fz, np.full_like(fz, fh)), label=f"model, |f_h| = {fh:.1f} N")
    fz_word, az_word = _vertical_words(m.vertical_axis)
    ax[2].set_xlabel(f"{fz_word} (N)")
    ax[2].set_ylabel(f"{az_word} (m/s)")
    ax[2].set_title(f"vertical: K={m.vertical.degree}, J={len(m.vertical.fh_coeffs)}", fontsize=9)
    ax[2].grid(alpha=0.3)
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(result: CalibrationResult, out_dir: str | Path) -> list[Path]:
    """Write report.txt, report.json, coverage.png and surface.png into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = report_data(result)
    (out / "report.txt").write_text(report_text(data), encoding="utf-8")
    (out / "report.json").write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    return [out / "report.txt", out / "report.json", plot_coverage(result, out / "coverage.png"),
            plot_surface(result, out / "surface.png")]
