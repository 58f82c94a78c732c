"""Guards of the autopilot's time base on a live link.

Time jumps on a live link: one CRC-valid frame with a wild timestamp must neither fake a
reboot nor move the daemon's clock. Guards of :class:`~windd.mavlink.decode.MavlinkDecoder`,
off by default (log readers keep its plain per-stream rule) and set by the daemon:

* ``horizon_us`` — the latest autopilot time plausible now (the daemon's clock plus
  :data:`TIME_AHEAD_US`): a message stamped later is rejected as ``time_jump``, and never
  becomes a new time base (an autopilot's clock does not jump forward);
* ``confirm_jumps`` with ``now_local_us`` — a step back of more than
  :data:`~windd.core.reboot.REBOOT_BACKSTEP_US` (from its stream, or from the link's latest
  time) is a new time base only when ``confirm_jumps`` agreeing messages of
  :data:`REBOOT_CONFIRM_STREAMS` streams arrived over :data:`REBOOT_CONFIRM_US` with no
  message of the old time base in between (a rebooted autopilot stops sending in the old
  one; an outlier or a spoofer among the vehicle's frames does not stop them); until then
  each is rejected as ``time_jump``;
* ``clock_sample`` — which accepted frames the daemon's clock may use: only those that
  advance their stream no faster than local time (:data:`CLOCK_SLACK_US`).
"""

from __future__ import annotations

from windd.core.reboot import REBOOT_BACKSTEP_US

TIME_AHEAD_US = 150_000
"""How far (µs) past the daemon's estimate of the autopilot's present time a timestamp may
lie (the daemon's ``horizon_us`` margin) once its clock has settled. A genuine frame is
never ahead of that estimate (it is the link's least-delayed arrival), so this only absorbs
drift and the spread of the streams' delays."""
TIME_AHEAD_START_US = 1_000_000
"""The margin while the daemon's clock is still settling (its first seconds)."""
CLOCK_SLACK_US = 50_000
"""A frame is a clock sample (:attr:`MavlinkDecoder.clock_sample`) only when its stream's
time advanced by at most the local time since that stream's previous frame plus this (µs):
a corrupted or spoofed time a little ahead is accepted in its stream, but never moves the
daemon's clock."""
REBOOT_CONFIRM_US = 300_000
"""With the live-link guards on, a new time base (reboot) needs its frames to arrive over at
least this long (µs, local arrival time) with no frame of the old time base in between."""
REBOOT_CONFIRM_STREAMS = 2
"""... from at least this many timestamped streams (attitude, IMU, velocity, thrust)."""

PendingJump = tuple[int, int, frozenset[int] | set[int], int | None]
"""A new time base being confirmed: (its latest time µs, messages, streams, first local
arrival µs or None)."""


def confirm_jump(pending: PendingJump | None, t: int, stream: int, now: int | None,
                 confirm_jumps: int) -> tuple[bool, PendingJump | None]:
    """Count a message at autopilot time ``t`` (µs) of ``stream`` (0..3), arrived at local
    time ``now`` (µs, None: unknown), towards the new time base ``pending``. Returns
    (confirmed, the pending state to keep: None once confirmed). Confirmed once
    ``confirm_jumps`` messages agree (within ``REBOOT_BACKSTEP_US`` of each other); with
    ``confirm_jumps`` > 1 they must also come from :data:`REBOOT_CONFIRM_STREAMS` streams and
    (when arrival times are known) arrive over :data:`REBOOT_CONFIRM_US`. The caller drops
    ``pending`` whenever a frame of the old time base arrives, so the count starts again."""
    j = pending
    if j is not None and abs(t - j[0]) <= REBOOT_BACKSTEP_US:
        t_ref, n, streams, first = max(t, j[0]), j[1] + 1, j[2] | {stream}, j[3]
    else:
        t_ref, n, streams, first = t, 1, {stream}, now
    ok = n >= confirm_jumps
    if ok and confirm_jumps > 1:
        ok = (len(streams) >= REBOOT_CONFIRM_STREAMS
              and (now is None or first is None or now - first >= REBOOT_CONFIRM_US))
    if ok:
        return True, None
    return False, (t_ref, n, streams, first)
