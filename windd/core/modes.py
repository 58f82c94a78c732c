"""The estimator's mode names, typed, with their allowed values and defaults: one definition
each, used by the core, by model files and by the vehicle configuration.

* :data:`Form` — the horizontal form of a wind model: ``vector`` ((m, n) → (A_r,x, A_r,y)),
  ``scalar`` (the paper's: |A_r| from (m, n), direction = force direction) or ``hybrid``
  (speed from the scalar map, direction corrected, :mod:`windd.core.direction`). The vehicle
  file's ``filter.form`` also takes :data:`FORM_OF_MODEL` (``model``: the model's own form,
  ``None`` in :class:`~windd.core.estimates.EstimatorParams`).
* :data:`HorizontalInput` — the heading-frame force the maps read: ``full`` (R (m a_imu +
  u_f e3), the paper's) or ``thrust-free`` (without the body-z component the thrust model
  enters). A model records the one it was calibrated with; one that records none was
  calibrated with :data:`DEFAULT_HORIZONTAL_INPUT`.
* :data:`ThrustKind` — the thrust input: per-rotor ``rpm``, per-rotor ``pwm`` (µs), or total
  ``thrust`` (N, one value).
* :data:`Frame` — the map frame: ``body`` (force and airflow in the body's x-y plane,
  :mod:`windd.core.body_frame`) or ``heading`` (the paper's heading frame C).
* :data:`VerticalAxis` — what the vertical model reads and gives: ``ned`` (the NED vertical
  force → the NED vertical airflow, the paper's) or ``body`` (the force along the body's z
  axis → the airflow along it, the rotor axis; body frame only). A model records its axis;
  one that records none used ``ned``.
"""

from __future__ import annotations

from typing import Literal, get_args

Form = Literal["vector", "scalar", "hybrid"]
FORMS: tuple[str, ...] = get_args(Form)
DEFAULT_FORM: Form = "vector"
"""The form fitted by default, and the estimator's without a model."""
FORM_OF_MODEL = "model"
"""``filter.form`` value for "the model's own form"."""
FormChoice = Literal["model", "vector", "scalar", "hybrid"]
FORM_CHOICES: tuple[str, ...] = get_args(FormChoice)

HorizontalInput = Literal["full", "thrust-free"]
HORIZONTAL_INPUTS: tuple[str, ...] = get_args(HorizontalInput)
DEFAULT_HORIZONTAL_INPUT: HorizontalInput = "full"
"""The estimator's and the fit's default, and what a model that records none used."""

Frame = Literal["body", "heading"]
FRAMES: tuple[str, ...] = get_args(Frame)
DEFAULT_FRAME: Frame = "heading"
"""The map frame fitted by default, and the estimator's without a model."""

VerticalAxis = Literal["ned", "body"]
VERTICAL_AXES: tuple[str, ...] = get_args(VerticalAxis)
DEFAULT_VERTICAL_AXIS: VerticalAxis = "ned"
"""The vertical axis of a model that records none, and the estimator's without a model."""


ThrustKind = Literal["rpm", "pwm", "thrust"]
THRUST_KINDS: tuple[str, ...] = get_args(ThrustKind)

assert (FORM_OF_MODEL, *FORMS) == FORM_CHOICES


def one_of(choices: tuple[str, ...]) -> str:
    """"one of a, b, c": the words a configuration error uses for the allowed values."""
    return "one of " + ", ".join(choices)


def check_vertical_axis(frame: str, axis: str) -> None:
    """ValueError unless ``axis`` is a :data:`VerticalAxis` that the map frame ``frame``
    has: the body's z axis exists only in the body frame."""
    if axis not in VERTICAL_AXES:
        raise ValueError(f"vertical_axis must be {one_of(VERTICAL_AXES)}, got {axis!r}")
    if axis == "body" and frame != "body":
        raise ValueError(f"vertical_axis 'body' needs the body frame, not {frame!r}")
