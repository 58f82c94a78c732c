"""Small parts of the service: endpoint URLs, the clock mapping, the drift-free ticker."""

from __future__ import annotations

import asyncio
import contextlib
import math

import numpy as np
import pytest

from windd.service.clock import AutopilotClock
from windd.service.endpoint_url import AUTOPILOT_KINDS, GCS_KINDS, parse_url
from windd.service.ticker import PhaseLock, Ticker


@pytest.mark.parametrize("url, kind", [
    ("/dev/ttyACM0", "serial"), ("/dev/ttyAMA0,921600", "serial"),
    ("serial:/dev/ttyUSB0:57600", "serial"), ("udpin:0.0.0.0:14540", "udpin"),
    ("udpout:127.0.0.1:14550", "udpout"), ("tcp:127.0.0.1:5760", "tcp")])
def test_autopilot_urls(url, kind):
    ep = parse_url(url, AUTOPILOT_KINDS)
    assert ep.kind == kind
    assert parse_url(str(ep), AUTOPILOT_KINDS) == ep  # round trip


@pytest.mark.parametrize("url", ["", "tcp:1.2.3.4", "udpout:h:99999", "tcpin:h:5",
                                 "/dev/ttyS0,fast", "udpout:h:0"])
def test_bad_autopilot_urls(url):
    with pytest.raises(ValueError):
        parse_url(url, AUTOPILOT_KINDS)


def test_gcs_urls_refuse_serial_and_tcp_client():
    assert parse_url("tcpin:0.0.0.0:5790", GCS_KINDS).kind == "tcpin"
    for url in ("/dev/ttyACM0", "tcp:127.0.0.1:5760"):
        with pytest.raises(ValueError):
            parse_url(url, GCS_KINDS)


def test_clock_takes_least_delayed_offset_and_follows_drift():
    rng = np.random.default_rng(0)
    c = AutopilotClock(window_s=5)
    true_off = 1_000_000_000
    for k in range(2000):  # 20 s of 100 Hz inputs with 0.5-8 ms delay
        ap = 4_000_000 + k * 10_000
        c.observe(ap + true_off + int(rng.uniform(500, 8000)), ap)
    assert 500 <= c.offset_us - true_off < 700
    # the autopilot clock shifts by +3 ms: within the window the mapping follows
    for k in range(2000, 2700):
        ap = 4_000_000 + k * 10_000
        c.observe(ap + true_off - 3000 + int(rng.uniform(500, 8000)), ap)
    assert -2500 <= c.offset_us - true_off < -2300
    c.reset()
    assert c.to_autopilot(123) is None


def _run_ticker_with(stall, at: int = 10, seconds: float = 0.4) -> tuple[Ticker, list[float]]:
    """A 100 Hz ticker for ``seconds`` whose tick number ``at`` calls ``stall()``."""
    calls: list[float] = []

    def on_tick(deadline: float, woke: float) -> None:
        calls.append(deadline)
        if len(calls) == at:
            stall()

    async def go() -> Ticker:
        t = Ticker(100.0, on_tick)
        task = asyncio.ensure_future(t.run())
        await asyncio.sleep(seconds)
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        return t

    return asyncio.run(go()), calls


def test_ticker_is_drift_free_and_counts_missed_ticks():
    import time

    # a stall of > 1 period: ticks are skipped, not bunched
    t, calls = _run_ticker_with(lambda: time.sleep(0.035), at=20, seconds=0.6)
    d = np.diff(calls)
    k = np.round(d / 0.01)
    assert np.allclose(d, k * 0.01, atol=1e-9)  # every deadline on the start + k·period grid
    assert t.missed >= 2 and t.overruns == 1
    assert k.max() >= 3 and (k == 1).mean() > 0.9


def test_missed_ticks_are_attributed_to_their_cause():
    """A CPU-bound callback is the loop's own ("self"), a sleeping one "blocked" — when the
    loop thread gets a CPU. On a busy machine a stall may wait for a CPU more than it runs
    ("host", correctly): the run is repeated until one had its CPU, and in every run each
    stall's cause must be the one its measured shares give."""
    import time

    from windd.service.ticker import stall_cause

    def spin() -> None:  # the loop's own work: 45 ms of CPU (however often it is preempted)
        end = time.thread_time() + 0.045
        while time.thread_time() < end:
            pass

    def attributed(stall_fn, want: str) -> bool:
        t, _ = _run_ticker_with(stall_fn)
        assert t.stalls, "no stall"
        for s in t.stalls:
            assert s.cause == stall_cause(s.cpu_share, s.wait_share), s
        # on a busy host other, shorter stalls may come before or after: the callback's own
        # 45 ms stall is the longest one
        own = max(t.stalls, key=lambda s: s.late_s)
        assert own.late_s > 0.03
        if own.wait_share >= 0.3:  # waited for a CPU: not a fair trial
            return False
        assert t.missed_by[want] >= 3, (want, t.missed_by, list(t.stalls))
        return True

    for fn, want in ((spin, "self"), (lambda: time.sleep(0.045), "blocked")):
        if not any(attributed(fn, want) for _ in range(6)):
            pytest.skip(f"the loop thread never got a CPU for the {want!r} trial: machine busy")


def test_stall_cause_rules():
    from windd.service.ticker import stall_cause

    assert stall_cause(0.9, 0.0) == "self"
    assert stall_cause(0.4, 0.3) == "self"      # ran (preempted at times): its own work
    assert stall_cause(0.1, 0.8) == "host"      # runnable, waiting for a CPU
    assert stall_cause(0.1, 0.1) == "blocked"   # asleep in a blocking call
    assert stall_cause(0.1, math.nan) == "host"  # no schedstat: "not running"


def test_phase_lock_moves_ticks_just_after_the_bursts():
    p = PhaseLock(0.02)
    for k in range(500):
        p.arrival(10.0 + k * 0.02 + 0.0073, 10.0)  # bursts 7.3 ms after each tick
    shift = p.advice()
    assert 0.0073 < shift < 0.0073 + 0.003
    for k in range(500):
        p.arrival(10.0 + k * 0.02 + 0.0073, 10.0 + shift)
    assert p.advice() == 0.0


def test_the_daemon_warns_once_when_the_offset_reaches_its_bound(tmp_path) -> None:
    from structlog.testing import capture_logs

    from tests.service.harness import MODEL, VEHICLE
    from windd.service.config import load_daemon_config
    from windd.service.daemon import Daemon

    cfg = tmp_path / "windd.yaml"
    cfg.write_text(f"vehicle: {VEHICLE}\nmodel: {MODEL}\nautopilot: {{url: 'tcp:127.0.0.1:9'}}\n")
    d = Daemon(load_daemon_config(cfg))
    filt = d.estimator._off.filter
    bound = filt.params.bound
    with capture_logs() as logs:
        d._warn_offset_at_bound()                       # nothing learnt: no warning
        filt.x[2] = bound                               # held at the bound
        d._warn_offset_at_bound()
        d._warn_offset_at_bound()                       # once, not every report
        filt.x[2] = 0.5 * bound
        d._warn_offset_at_bound()
        filt.x[3] = -bound                              # reached again: warned again
        d._warn_offset_at_bound()
    warned = [e for e in logs if e["event"] == "offset_at_bound"]
    assert len(warned) == 2 and all(e["log_level"] == "warning" for e in warned)
    assert warned[0]["bound_n"] == round(bound, 3) and "accel_repeat_m_s2" in warned[0]["hint"]
    assert d.snapshot()["offset"]["at_bound"] is True
