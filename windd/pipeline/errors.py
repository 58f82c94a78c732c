"""Errors of calibration and evaluation inputs, with the exit code each maps to.

``InputDataError`` (and subclasses) = bad data, exit 65 (EX_DATAERR); a missing file is a
plain ``FileNotFoundError``, exit 66 (EX_NOINPUT); configuration problems stay
``windd.schema.ConfigError`` / ``windd.model_file.ModelFileError``, exit 78 (EX_CONFIG).
"""

from __future__ import annotations

EX_DATAERR = 65
EX_NOINPUT = 66
EX_CONFIG = 78


class InputDataError(ValueError):
    """Input data that cannot be used; the message names the file and the reason."""

    exit_code = EX_DATAERR


class TruthError(InputDataError):
    """A truth file with missing columns, bad values, or a time span not covering the log."""


class NoSteadySegmentsError(InputDataError):
    """Calibration found no (or too few) steady segments to fit a model."""
