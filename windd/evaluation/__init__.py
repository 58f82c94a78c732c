"""Evaluation: logs replayed through the daemon's estimator (and its variants), scored on
ground truth.

Reads its logs through :mod:`windd.pipeline`; side by side with :mod:`windd.calib`, neither
imports the other (contracts in pyproject.toml)."""
