"""Ground-truth wind for calibration and evaluation.

A truth source is either a CSV file with columns ``time_s,wind_n,wind_e,wind_d`` (air
velocity over the ground, NED, "towards", m/s; ``time_s`` in the log's time base, i.e. the
autopilot's time since boot; extra columns ignored; ``#`` comment lines allowed) or the word
``still`` (still air: zero wind at all times). The simulator's truth.csv and anemometer.csv
are both of that form.

Values are linearly interpolated onto tick times. A tick may lie beyond the truth's first or
last row by at most ``edge_tolerance_s`` (default: 1.5 × the median row spacing, at least
0.5 s); there the end value is held. Further out the truth does not cover the tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from windd.pipeline.errors import TruthError

STILL = "still"
COLUMNS = ("time_s", "wind_n", "wind_e", "wind_d")


@dataclass(frozen=True)
class Truth:
    """Known wind: ``time_us`` (M,) int64 µs and ``wind_n`` (M, 3) NED m/s, or ``still``."""

    source: str
    time_us: np.ndarray | None = None
    wind_n: np.ndarray | None = None

    @property
    def still(self) -> bool:
        """True for still air (no file)."""
        return self.time_us is None

    @property
    def edge_tolerance_s(self) -> float:
        """How far (s) beyond its first/last row the truth still counts (end value held)."""
        if self.still or len(self.time_us) < 2:  # type: ignore[arg-type]
            return math.inf if self.still else 0.5
        spacing = float(np.median(np.diff(self.time_us))) / 1e6  # type: ignore[arg-type]
        return max(0.5, 1.5 * spacing)

    def covered(self, ticks_us: np.ndarray) -> np.ndarray:
        """(N,) bool: ticks the truth covers."""
        ticks_us = np.asarray(ticks_us, np.int64)
        if self.still:
            return np.ones(len(ticks_us), bool)
        tol = self.edge_tolerance_s * 1e6
        t = self.time_us
        return (ticks_us >= t[0] - tol) & (ticks_us <= t[-1] + tol)  # type: ignore[index]

    def span_s(self) -> tuple[float, float]:
        """First and last truth time (s); (−inf, inf) for still air."""
        if self.still:
            return (-math.inf, math.inf)
        return (self.time_us[0] / 1e6, self.time_us[-1] / 1e6)  # type: ignore[index]

    def wind_at(self, ticks_us: np.ndarray) -> np.ndarray:
        """Wind (N, 3) NED m/s at ``ticks_us``; NaN where the truth does not cover a tick."""
        ticks_us = np.asarray(ticks_us, np.int64)
        if self.still:
            return np.zeros((len(ticks_us), 3))
        t = self.time_us.astype(float)  # type: ignore[union-attr]
        out = np.column_stack([np.interp(ticks_us.astype(float), t, self.wind_n[:, k])  # type: ignore[index]
                               for k in range(3)])
        out[~self.covered(ticks_us)] = np.nan
        return out

    def require_cover(self, ticks_us: np.ndarray, what: str, min_share: float = 1.0) -> None:
        """Raise :class:`TruthError` unless at least ``min_share`` of the ticks of ``what``
        (a log name) are covered (1: every tick)."""
        ticks_us = np.asarray(ticks_us, np.int64)
        if len(ticks_us) == 0 or self.still:
            return
        ok = self.covered(ticks_us)
        if ok.all() or (min_share < 1.0 and ok.mean() >= min_share):
            return
        a, b = self.span_s()
        raise TruthError(
            f"{self.source}: truth covers {a:.2f}–{b:.2f} s but {what} runs "
            f"{ticks_us[0] / 1e6:.2f}–{ticks_us[-1] / 1e6:.2f} s ({int((~ok).sum())} ticks "
            f"uncovered, tolerance {self.edge_tolerance_s:.2f} s); the truth's time_s must be "
            f"in the log's time base (autopilot time since boot)"
        )


def load_truth(spec: str | Path) -> Truth:
    """``"still"`` or the path of a truth CSV (see the module doc).

    Raises ``FileNotFoundError`` for a missing file, :class:`TruthError` for a file without
    the needed columns, with non-numeric or non-finite values, or with time not increasing.
    """
    if str(spec).strip().lower() == STILL:
        return Truth(STILL)
    path = Path(spec)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such truth file (or use 'still' for still air)")
    with path.open(encoding="utf-8", errors="replace") as fh:
        header_line, skip = "", 0
        for line in fh:
            skip += 1
            if line.strip() and not line.lstrip().startswith("#"):
                header_line = line
                break
    header = [h.strip() for h in header_line.strip().split(",")]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise TruthError(f"{path}: truth CSV lacks column(s) {', '.join(missing)} (has: "
                         f"{', '.join(h for h in header if h) or 'no header'}); needs "
                         f"{','.join(COLUMNS)}")
    cols = [header.index(c) for c in COLUMNS]
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=skip, usecols=cols, comments="#",
                          ndmin=2)
    except ValueError as exc:
        raise TruthError(f"{path}: unreadable truth values ({exc})") from None
    if len(data) < 2:
        raise TruthError(f"{path}: truth CSV has {len(data)} data row(s); need at least 2")
    bad = ~np.isfinite(data).all(axis=1)
    if bad.any():
        raise TruthError(f"{path}: non-finite value in data row {int(np.argmax(bad)) + 1}")
    dt = np.diff(data[:, 0])
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 2
        raise TruthError(f"{path}: time_s is not strictly increasing at data row {i}")
    t_us = np.round(data[:, 0] * 1e6).astype(np.int64)
    return Truth(str(path), t_us, data[:, 1:4].copy())
