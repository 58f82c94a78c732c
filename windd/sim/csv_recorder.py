"""Numeric CSV output of the simulator's recorders (truth.csv, anemometer.csv, flight.csv)."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import IO

import numpy as np


class CsvRecorder:
    """Numeric rows buffered and written with a fixed header (``flush`` appends)."""

    def __init__(self, path: Path, header: str, fmt: str = "%.6f") -> None:
        self._fh: IO[str] = open(path, "w", encoding="ascii")  # noqa: SIM115
        self._fh.write(header + "\n")
        self._rows: list[Iterable[float]] = []
        self._fmt = fmt
        self.rows = 0

    def add(self, row: Iterable[float]) -> None:
        self._rows.append(row)
        self.rows += 1
        if len(self._rows) >= 20000:  # keep memory flat on hour-long flights
            self.flush()

    def flush(self) -> None:
        if self._rows:
            np.savetxt(self._fh, np.asarray(self._rows, dtype=float), fmt=self._fmt,
                       delimiter=",")
            self._rows.clear()
        self._fh.flush()

    def close(self) -> None:
        self.flush()
        self._fh.close()
