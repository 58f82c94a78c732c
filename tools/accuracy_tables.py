"""The printed tables of tools/bench_accuracy.py: plain text, one table per experiment.

Every figure is ``[mean, sd]`` over the seeds (printed ``mean±sd``); a missing or
non-finite figure prints "—". Pure formatting: the numbers come in as dicts.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def fmt(x: list[float] | None, nd: int = 2) -> str:
    """``mean±sd`` of a ``[mean, sd]`` figure, "—" when missing."""
    if x is None or x[0] is None or not math.isfinite(x[0]):
        return "—"
    return f"{x[0]:.{nd}f}±{x[1]:.{nd}f}"


def pfmt(x: float | None, nd: int = 2) -> str:
    """A plain number (the paper's), "—" when missing."""
    return "—" if x is None or not math.isfinite(x) else f"{x:.{nd}f}"


def table(title: str, header: list[str], rows: list[list[str]]) -> str:
    """``title``, then the header, a rule and the rows; first column left-aligned, the
    others right-aligned."""
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  " + "  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                for i, (c, w) in enumerate(zip(cells, widths, strict=True)))

    return "\n".join([title, line(header), "  " + "  ".join("-" * w for w in widths),
                      *(line(r) for r in rows)])


def get(tree: dict, *keys: str) -> object:
    """``tree[k1][k2]…``, or None where a key is missing."""
    node: object = tree
    for k in keys:
        if not isinstance(node, dict) or k not in node:
            return None
        node = node[k]
    return node


def render(agg: dict, all_methods: list[str], scenarios: list[str], paper: dict,
           levels: tuple[float, ...]) -> str:
    """The paper's tables (``agg``: {method: {scenario: …}}); each lists the rows that have
    figures for its scenario, then the paper's rows."""
    out = []

    def g(m: str, *ks: str) -> list[float] | None:
        return get(agg, m, *ks)  # type: ignore[return-value]

    def rows_for(sc: str) -> list[str]:
        return [m for m in all_methods if g(m, sc) is not None]

    if "tunnel-validation" in scenarios:
        hdr = ["method"] + [f"{v:g} m/s {q}" for v in levels for q in ("v", "θ°")]
        rows = [[m] + [fmt(g(m, "tunnel-validation", f"{v:g}", k), nd)
                       for v in levels for k, nd in (("speed_rmse", 2), ("dir_rmse", 1))]
                for m in rows_for("tunnel-validation")]
        rows += [[p] + [pfmt(vals[f"{v:g}"][i], nd) for v in levels
                        for i, nd in ((0, 2), (1, 1))]
                 for p, vals in paper["tunnel-validation"].items()]
        out.append(table("Wind tunnel validation: RMSE of speed (m/s) and direction (deg)",
                         hdr, rows))
    for sc, title in (("outdoor-hover", "Outdoor hover"), ("outdoor-circle", "Outdoor circle")):
        if sc not in scenarios:
            continue
        hdr = ["method", "anem v RMSE", "r", "anem θ RMSE", "r", "vehicle v RMSE", "r",
               "vehicle θ RMSE", "r"]
        rows = []
        for m in rows_for(sc):
            row = [m]
            for ref in ("anemometer", "vehicle"):
                for k, nd in (("speed_rmse", 2), ("speed_r", 2), ("dir_rmse", 1),
                              ("dir_r", 2)):
                    row.append(fmt(g(m, sc, ref, k), nd))
            rows.append(row)
        rows += [[p, pfmt(v[0]), pfmt(v[1]), pfmt(v[2], 1), pfmt(v[3]), "", "", "", ""]
                 for p, v in paper[sc].items()]
        out.append(table(f"{title}: RMSE (m/s, deg) and Pearson r, against the anemometer "
                         "(as the paper) and the wind at the vehicle", hdr, rows))
    for sc, title in (("indoor-figure8", "Indoor figure-eight (still air)"),
                      ("indoor-translation", "Indoor fast translation (still air)")):
        if sc not in scenarios:
            continue
        hdr = ["method", "horizontal RMSE", "direction RMSE", "vertical RMSE"]
        rows = [[m, fmt(g(m, sc, "speed_rmse")), fmt(g(m, sc, "dir_rmse"), 1),
                 fmt(g(m, sc, "vert_rmse"))] for m in rows_for(sc)]
        rows += [[p, pfmt(v[0]), pfmt(v[1], 1), pfmt(v[2])] for p, v in paper[sc].items()]
        out.append(table(f"{title}: RMSE (m/s, deg)", hdr, rows))
    if "outdoor-free" in scenarios:
        hdr = ["method", "anem v RMSE", "anem θ RMSE", "vehicle v RMSE", "vehicle θ RMSE"]
        rows = [[m, fmt(g(m, "outdoor-free", "anemometer", "speed_rmse")),
                 fmt(g(m, "outdoor-free", "anemometer", "dir_rmse"), 1),
                 fmt(g(m, "outdoor-free", "vehicle", "speed_rmse")),
                 fmt(g(m, "outdoor-free", "vehicle", "dir_rmse"), 1)]
                for m in rows_for("outdoor-free")]
        for p, trials in paper["outdoor-free"].items():
            dyn = np.array(trials[2:])
            rows.append([f"{p}, trials 3-5", f"{dyn[:, 0].mean():.2f}±{dyn[:, 0].std(ddof=1):.2f}",
                         f"{dyn[:, 1].mean():.1f}±{dyn[:, 1].std(ddof=1):.1f}", "", ""])
        out.append(table("Outdoor extended free flight (dynamic): RMSE (m/s, deg)", hdr, rows))
    return "\n\n".join(out)


def render_coverage(cover: dict, rows: list[str], scenarios: list[str]) -> str:
    """σ coverage (``cover``: {row: {scenario: {"sigma_cover_1": [mean, sd], …}}}): two
    tables, horizontal then vertical; per row and scenario the shares within ±1σ / ±2σ."""

    def cell(r: str, sc: str, a: str, b: str) -> str:
        x, y = get(cover, r, sc, a), get(cover, r, sc, b)
        if not isinstance(x, list) or not isinstance(y, list) or x[0] is None \
                or y[0] is None or not math.isfinite(x[0]) or not math.isfinite(y[0]):
            return "—"
        return f"{x[0]:.2f} / {y[0]:.2f}"

    out = []
    for what, keys, rule in (("horizontal", ("sigma_cover_1", "sigma_cover_2"),
                              "|e_h| ≤ k√2·σ_h, σ_h per axis"),
                             ("vertical", ("sigma_cover_v_1", "sigma_cover_v_2"),
                              "|e_z| ≤ k·σ_v")):
        body = [[r] + [cell(r, sc, *keys) for sc in scenarios] for r in rows if r in cover]
        out.append(table(f"σ coverage, {what} ({rule}): share of errors against the wind at "
                         "the vehicle within ±1σ / ±2σ, mean over seeds (honest: 0.68 / "
                         "0.95; the tunnel: its steady levels)", ["row", *scenarios], body))
    return "\n\n".join(out)


def render_vertical(vert: dict, rows: list[str], scenarios: list[str]) -> str:
    """Vertical error against the wind at the vehicle (``vert``: {row: {scenario:
    {"vert_rmse": [mean, sd], "vert_bias": …}}}): RMSE (mean error) per row and scenario."""

    def cell(r: str, sc: str) -> str:
        x, b = get(vert, r, sc, "vert_rmse"), get(vert, r, sc, "vert_bias")
        if not isinstance(x, list) or x[0] is None or not math.isfinite(x[0]):
            return "—"
        return f"{x[0]:.2f} ({b[0]:+.2f})" if isinstance(b, list) and b[0] is not None \
            else f"{x[0]:.2f}"

    body = [[r] + [cell(r, sc) for sc in scenarios] for r in rows if r in vert]
    return table("Vertical wind against the wind at the vehicle: RMSE (mean error), m/s, on "
                 "the ticks of the σ coverage", ["row", *scenarios], body)


def render_offset(ratio: dict, worst: dict | None, gain: dict, gain_vec: dict, low: dict,
                  rows: tuple[str, str], allowed: float, wanted_gain: float,
                  low_wind_m_s: float, noise_floor: Sequence[str] = ()) -> str:
    """The offset rows against their references: learning / still-air trimmed per figure
    (``ratio``: {figure: r}), and the gain at low wind (``gain``, ``gain_vec``: {scenario:
    g}; ``low``: {row: {scenario: {"speed_rmse": m/s, "vector_rmse": …, "n": ticks,
    "seeds": …}}}, pooled over the seeds); ``noise_floor``: the figures above ``allowed`` by
    less than one standard error of the per-seed excess ("noise")."""
    learning, untrimmed = rows
    body = [[fig, f"{r:.2f}", "yes" if r <= allowed else "noise" if fig in noise_floor
             else "NO"] for fig, r in ratio.items()]
    head = (f"Offset learning ({learning}) / still-air trim, per figure (allowed ≤ "
            f"{allowed:.2f})")
    if worst:
        head += f"; worst {worst['ratio']:.2f} ({worst['figure']})"
    out = [table(head, ["figure", "ratio", "within"], body or [["—", "—", "—"]])]
    def v(row: str, sc: str, k: str) -> str:
        x = get(low, row, sc, k)
        return pfmt(x) if isinstance(x, int | float) else "—"

    body = []
    for sc in gain:
        body.append([sc, v(untrimmed, sc, "speed_rmse"), v(learning, sc, "speed_rmse"),
                     pfmt(gain[sc]), v(untrimmed, sc, "vector_rmse"),
                     v(learning, sc, "vector_rmse"), pfmt(gain_vec.get(sc)),
                     str(get(low, learning, sc, "n") or 0),
                     str(get(low, learning, sc, "seeds") or 0)])
    out.append(table(f"Offset learning at true wind ≤ {low_wind_m_s:g} m/s (the ticks of every "
                     f"seed pooled): RMSE (m/s) untrimmed → learning, gain 1 − learning / "
                     f"untrimmed (wanted ≥ {wanted_gain:.2f})",
                     ["scenario", "speed untrimmed", "speed learning", "gain",
                      "vector untrimmed", "vector learning", "gain", "ticks", "seeds"],
                     body or [["—"] * 9]))
    return "\n\n".join(out)


def low_wind_table(title: str, low: dict, untrimmed: str, rows: Sequence[str]) -> str:
    """One table of low-wind errors (``low`` as :func:`render_offset`'s): per scenario, for
    speed and vector RMSE, ``untrimmed``'s, then each of ``rows`` with its gain
    1 − row / untrimmed, and the ticks of ``untrimmed``."""
    def x(row: str, sc: str, k: str) -> float | None:
        v = get(low, row, sc, k)
        return float(v) if isinstance(v, int | float) and math.isfinite(v) else None

    def g(row: str, sc: str, k: str) -> str:
        a, b = x(row, sc, k), x(untrimmed, sc, k)
        return pfmt(1.0 - a / b) if a is not None and b else "—"

    head = ["scenario"]
    for k in ("speed", "vector"):
        head += [f"{k} untrimmed", *(c for r in rows for c in (f"{k} {r}", "gain"))]
    body = []
    for sc in low.get(untrimmed, {}):
        cells = [sc]
        for k in ("speed_rmse", "vector_rmse"):
            cells.append(pfmt(x(untrimmed, sc, k)))
            for r in rows:
                cells += [pfmt(x(r, sc, k)), g(r, sc, k)]
        body.append([*cells, str(get(low, untrimmed, sc, "n") or 0)])
    return table(title, [*head, "ticks"], body or [["—"] * (len(head) + 1)])


def render_ceiling(low: dict, rows: tuple[str, str]) -> str:
    """The hindsight ceiling of the low-wind gain (tools/offset_ceiling.py): the untrimmed
    row corrected by the constant offset fitted on the truth (``rows``: ceiling, untrimmed;
    ``low`` as :func:`render_offset`'s)."""
    ceiling, untrimmed = rows
    return low_wind_table("The same ticks corrected by the constant offset fitted on the truth "
                          "to them, per flight (an upper bound on any offset learning or "
                          "trim, not a method): RMSE (m/s), gain 1 − hindsight / untrimmed",
                          {"hindsight": low.get(ceiling, {}), untrimmed: low.get(untrimmed, {})},
                          untrimmed, ["hindsight"])


def render_poor_imu(low: dict, rows: tuple[str, str, str], accel_mg: float,
                    low_wind_m_s: float, cover: dict | None = None,
                    ratio: dict | None = None, noise_floor: Sequence[str] = (),
                    allowed: float = 1.15) -> str:
    """Every validation flight again with a poorer IMU (``accel_mg``: its per-flight offset
    SD): RMSE at true wind ≤ ``low_wind_m_s`` of ``rows`` (untrimmed, learning, hindsight
    ceiling), pooled over the seeds (``low`` as :func:`render_offset`'s), and the gains
    1 − row / untrimmed; ``cover`` ({"sigma_cover_1", "sigma_cover_2": {scenario: share}})
    the learning row's σ coverage per flight; ``ratio`` ({figure: learning / still-air
    trimmed}) with ``noise_floor`` as :func:`render_offset`'s."""
    untrimmed, learning, ceiling = rows
    cover, ratio = cover or {}, ratio or {}
    short = {untrimmed: low.get(untrimmed, {}), "learning": low.get(learning, {}),
             "hindsight": low.get(ceiling, {})}
    out = [low_wind_table(f"Every validation flight again with a poorer IMU (accelerometer "
                          f"offset {accel_mg:.1f} mg per flight; the vehicle file says so): "
                          f"RMSE (m/s) at true wind ≤ {low_wind_m_s:g} m/s untrimmed, "
                          f"learning, hindsight offset, and gains 1 − row / untrimmed",
                          short, untrimmed, ["learning", "hindsight"])]
    c1, c2 = cover.get("sigma_cover_1", {}), cover.get("sigma_cover_2", {})
    scs = list(c1)
    out.append(table(f"With the poorer IMU: σ coverage of {learning} within ±1σ / ±2σ",
                     ["row", *scs],
                     [[learning, *(f"{pfmt(c1.get(sc))} / {pfmt(c2.get(sc))}"
                                   for sc in scs)]]))
    rb = [[fig, f"{r:.2f}", "yes" if r <= allowed else "noise" if fig in noise_floor
           else "NO"] for fig, r in ratio.items()]
    out.append(table(f"With the poorer IMU: offset learning / still-air trim, per figure "
                     f"(allowed ≤ {allowed:.2f})", ["figure", "ratio", "within"],
                     rb or [["—", "—", "—"]]))
    return "\n\n".join(out)


def render_trims(trims: dict) -> str:
    """What each trimmed row's mark gave (``trims``: {row: {scenario: [record per seed]}},
    records as trims.json): kind, accepted, heading turned, offset, or why refused."""
    body = []
    for row, by_sc in trims.items():
        for sc, recs in by_sc.items():
            for k, r in enumerate(recs):
                if r is None:
                    continue
                b = r.get("trim_n") or [math.nan] * 3
                body.append([row, sc, str(k), r.get("kind", "?"),
                             "yes" if r.get("accepted") else "NO",
                             f"{r.get('heading_range_deg', math.nan):.1f}",
                             ", ".join(f"{x:+.3f}" for x in b) if r.get("accepted") else "",
                             r.get("reason", "")])
    return table("Trims (per seed): kind, accepted, heading turned during the mark (deg), "
                 "offset x, y, z (N) or why refused",
                 ["row", "scenario", "seed", "kind", "accepted", "turned", "offset", "reason"],
                 body or [["—"] * 8])
