"""Autopilot reboot: the autopilot's time since boot stepping back by more than
:data:`REBOOT_BACKSTEP_US`.

Every input carries the autopilot's time since boot (µs). Within one boot a stream's time
only steps back through a reordered, duplicated or late packet — a few of its periods, tens
of milliseconds. A rebooted autopilot starts its clock again near zero and takes seconds to
boot before it sends again, so its time steps back by more than a second (unless it had
been up for less than one, and a vehicle in flight has not). Hence one threshold, 1 s: above
it a new time base, at or below it a packet out of order.

:func:`is_reboot` is the one test, used by the MAVLink decoder (per stream and against the
link's latest time; :mod:`windd.mavlink.decode`), the tick aligner (against its latest
input; :class:`~windd.core.alignment.TickAligner`, which flags the next sample REBOOT) and
the log readers (a log's boots). The estimator takes reboots from that REBOOT flag; a tick
earlier than its previous one restarts its filters as well, but keeps the force offset.
"""

from __future__ import annotations

import numpy as np

REBOOT_BACKSTEP_US = 1_000_000
"""A time since boot stepping back by more than this (µs) is an autopilot reboot; by this
much or less, a packet out of order. Also the tolerance within which frames agree on a new
time base (:func:`windd.mavlink.time_guards.confirm_jump`)."""


def is_reboot(last_us: int | None, t_us: int) -> bool:
    """True when autopilot time ``t_us`` (µs), following ``last_us`` (None: nothing before),
    is earlier by more than :data:`REBOOT_BACKSTEP_US`."""
    return last_us is not None and last_us - t_us > REBOOT_BACKSTEP_US


def reboot_steps(t_us: np.ndarray) -> np.ndarray:
    """:func:`is_reboot` along a sequence of times (N,) µs: (N − 1,) bool, True where
    ``t_us[i + 1]`` starts a new boot."""
    return np.diff(np.asarray(t_us)) < -REBOOT_BACKSTEP_US
