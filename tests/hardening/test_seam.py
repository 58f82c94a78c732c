"""The daemon's public seam: Daemon.feed (frames received at a local time) and Daemon.tick
(one tick at a loop time), on a daemon built but never started."""

from __future__ import annotations

from tests.hardening.fuzzing import TICK_US, Hover, heartbeat, make_daemon
from windd.mavlink.dialect import dialect


def _run(as_bytes: bool):
    d = make_daemon()
    parser = dialect().MAVLink(None)
    hover = Hover(5)
    t_us = 10_000_000_000
    d.feed([heartbeat()] if as_bytes else parser.parse_buffer(heartbeat()), t_us)
    next_tick = t_us + TICK_US
    for fr in hover.frames(200):
        t_us += 4_000
        while t_us >= next_tick:
            d.tick(next_tick / 1e6)
            next_tick += TICK_US
        d.feed([fr] if as_bytes else parser.parse_buffer(fr) or [], t_us)
    return d


def test_feed_takes_raw_bytes_or_parsed_messages_alike():
    a, b = _run(True), _run(False)
    assert a.identity.system_id == b.identity.system_id == 1
    assert a.decoder.stats.as_dict() == b.decoder.stats.as_dict()
    assert a.latest.estimate is not None and a.latest.estimate.valid
    assert a.latest.estimate == b.latest.estimate
    assert a.latest.stamp_us == b.latest.stamp_us
    assert a.counters == b.counters


def test_tick_without_telemetry_is_invalid_and_counted():
    d = make_daemon()
    d.tick(1.0)
    assert d.latest.estimate is not None and not d.latest.estimate.valid
    assert d.latest.stamp_us is None
    assert d.invalid_reasons["NO_CLOCK"] == 1
