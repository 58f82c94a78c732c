"""Calibration: logs with known (or unknown, steady) wind → a fitted force-to-wind model.

Reads its logs through :mod:`windd.pipeline`; side by side with :mod:`windd.evaluation`,
neither imports the other (contracts in pyproject.toml)."""
