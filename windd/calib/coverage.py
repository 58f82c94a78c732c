"""What the calibration points cover, and what they lack.

Horizontal: points are grouped by speed level (|A_r| in the horizontal, rounded to whole
m/s) and by the direction the air comes from relative to the nose (deg, clockwise from the
nose: 0 = head-on, 90 = from the right), in sectors of ``sector_deg``. Vertical: the levels
of A_r,z (rounded m/s; positive = air moving down past the vehicle, as in a climb).
A speed level is "missing" if none of 0..max level has points; a sector is missing if a
level > 0 has no point in it. The calibration report reads the same structure to tell the
operator which legs to add.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ZERO_AIRSPEED_GAP = (
    "no point at zero airspeed (below 0.5 m/s): the force at zero airspeed and the vertical "
    "map's |f_h| terms are extrapolated to hover; add a hover in still air or, in a steady "
    "wind, a leg flown downwind at the wind speed")


@dataclass(frozen=True)
class Coverage:
    """Counts of calibration points by (speed level, sector) and by vertical level."""

    sector_deg: float
    levels: tuple[int, ...]
    """Horizontal speed levels (m/s) that have points."""
    counts: dict[int, tuple[int, ...]]
    """Per level > 0: points per sector (sector k centred on k × sector_deg)."""
    missing_levels: tuple[int, ...]
    """Whole m/s levels between 0 and the largest with no points."""
    vertical_levels: tuple[int, ...]
    """A_r,z levels (m/s, signed) that have points."""
    max_speed_m_s: float
    vz_range_m_s: tuple[float, float]

    def missing_sectors(self, level: int) -> tuple[float, ...]:
        """Sector centres (deg from the nose) without points at ``level``."""
        c = self.counts.get(level, ())
        return tuple(k * self.sector_deg for k, n in enumerate(c) if n == 0)

    def missing_vertical(self) -> tuple[int, ...]:
        """Signed A_r,z levels between the extremes (and ±1 m/s at least) without points."""
        have = set(self.vertical_levels)
        lo = min(-1, *have) if have else -1
        hi = max(1, *have) if have else 1
        return tuple(v for v in range(lo, hi + 1) if v not in have)

    def gaps(self) -> list[str]:
        """Plain-language list of what the data lack (empty when nothing obvious)."""
        out = []
        if self.missing_levels:
            out.append("no steady points at horizontal airspeed level(s) "
                       + ", ".join(f"{v} m/s" for v in self.missing_levels))
        if 0 in self.missing_levels:
            out.append(ZERO_AIRSPEED_GAP)
        for lv in self.levels:
            if lv == 0:
                continue
            miss = self.missing_sectors(lv)
            if miss:
                out.append(f"{lv} m/s: no airflow from {_ranges(miss, self.sector_deg)} "
                           f"(deg from the nose, clockwise)")
        mv = self.missing_vertical()
        up = [v for v in mv if v > 0]
        down = [v for v in mv if v < 0]
        if up:
            out.append("no climbs (A_r,z > 0) at " + ", ".join(f"{v} m/s" for v in up))
        if down:
            out.append("no descents (A_r,z < 0) at " + ", ".join(f"{-v} m/s" for v in down))
        out.append(f"horizontal airspeeds beyond {self.max_speed_m_s:.1f} m/s and vertical "
                   f"beyond {self.vz_range_m_s[0]:+.1f}..{self.vz_range_m_s[1]:+.1f} m/s are "
                   f"extrapolated (estimates flagged, σ grows)")
        return out

    def as_dict(self) -> dict:
        """JSON-able summary."""
        return {
            "sector_deg": self.sector_deg,
            "levels_m_s": list(self.levels),
            "missing_levels_m_s": list(self.missing_levels),
            "missing_sectors_deg": {str(lv): list(self.missing_sectors(lv))
                                    for lv in self.levels if lv},
            "vertical_levels_m_s": list(self.vertical_levels),
            "missing_vertical_m_s": list(self.missing_vertical()),
            "max_speed_m_s": self.max_speed_m_s,
            "vz_range_m_s": list(self.vz_range_m_s),
            "gaps": self.gaps(),
        }


def _ranges(centres: tuple[float, ...], step: float) -> str:
    parts, run = [], [centres[0]]
    for c in centres[1:]:
        if abs(c - run[-1] - step) < 1e-9:
            run.append(c)
        else:
            parts.append(run)
            run = [c]
    parts.append(run)
    return ", ".join(f"{r[0]:.0f}°" if len(r) == 1 else f"{r[0]:.0f}–{r[-1]:.0f}°"
                     for r in parts)


def airflow_from_deg(ar_c: np.ndarray) -> np.ndarray:
    """Direction (P,) the air comes from, deg clockwise from the nose, for A_r in C (P, 2+)."""
    return np.degrees(np.arctan2(-ar_c[:, 1], -ar_c[:, 0])) % 360.0


def coverage_of(ar_c: np.ndarray, sector_deg: float = 30.0,
                air_z_ned: np.ndarray | None = None) -> Coverage:
    """Coverage of calibration targets A_r in C (P, 3), m/s; the climb levels from
    ``air_z_ned`` (P,) m/s, the NED vertical airflow (None: ``ar_c``'s z, which is NED for a
    vertical model in NED; along the body axis it also holds the tilt's share of the
    horizontal airflow)."""
    ar_c = np.asarray(ar_c, float).reshape(-1, 3)
    az = ar_c[:, 2] if air_z_ned is None else np.asarray(air_z_ned, float).reshape(-1)
    sp = np.hypot(ar_c[:, 0], ar_c[:, 1])
    lv = np.round(sp).astype(int)
    n_sec = round(360.0 / sector_deg)
    sec = np.round(airflow_from_deg(ar_c) / sector_deg).astype(int) % n_sec
    levels = tuple(sorted({int(v) for v in lv}))
    counts = {int(v): tuple(int(((lv == v) & (sec == k)).sum()) for k in range(n_sec))
              for v in levels if v > 0}
    top = max(levels) if levels else 0
    missing = tuple(v for v in range(top + 1) if v not in levels)
    vz = np.round(az).astype(int)
    return Coverage(
        sector_deg=sector_deg,
        levels=levels,
        counts=counts,
        missing_levels=missing,
        vertical_levels=tuple(sorted({int(v) for v in vz})),
        max_speed_m_s=float(sp.max()) if len(sp) else 0.0,
        vz_range_m_s=(float(az.min()), float(az.max())) if len(sp) else
        (0.0, 0.0),
    )
