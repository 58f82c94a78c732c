"""Load and soak, short variants of tools/bench_load.py (60 s at 10× the nominal input
rates) and tools/soak.py (30 min): the daemon keeps its tick deadline, its queue stays
bounded and its memory does not grow.

Bounds here are looser than the tools' targets where the shared 2-core test machine makes
single figures noisy (other jobs run at the same time); the tools report the real figures
(docs/reliability.md)."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable

import pytest

from tests import subproc
from tests.service.harness import ROOT
from tests.timing import bound, slowdown

LOAD_FACTOR = max(1.0, 10.0 / slowdown())
"""10× the nominal input rates on the reference machine; on a slower or busier one the same
share of its CPU (the daemon's own deadline is what is tested, not the machine's speed)."""


def _tool(*args: str, timeout: float) -> dict:
    p = subproc.run([sys.executable, *args], timeout=timeout, cwd=ROOT)
    assert p.stdout.strip(), p.stderr[-2000:]
    return json.loads(p.stdout.strip().splitlines()[-1])


def _no_missed_tick_of_its_own(r: dict) -> None:
    """No tick missed through the daemon's own work or a blocking call on its loop. Ticks
    missed while the loop thread waited for a CPU (the shared test machine's other jobs) are
    the host's: reported, not bounded here (the tools measure them on a quiet machine)."""
    by = r["missed_ticks_by_cause"]
    assert by["self"] == 0 and by["blocked"] == 0, r["stalls"]
    assert r["missed_ticks"] == sum(by.values())


def _once_more_if_late(run: Callable[[], dict], timing: Callable[[dict], None]) -> dict:
    """``run`` the tool and check its figures; the timing ones (``timing``: tick jitter,
    overruns) get one more run when the first misses them. The shared 2-core test machine's
    hypervisor steals the CPU in bursts that no slowdown factor measured beforehand sees
    (p99 jitter 2–14 ms over three back-to-back runs of the same code); a daemon that is
    really late is late both times."""
    r = run()
    try:
        timing(r)
    except AssertionError as first:
        print("\nfirst run late, once more:", first)
        r = run()
        timing(r)
    return r


@pytest.mark.timeout(600)
def test_load_10x_nominal_short():
    def run() -> dict:
        r = _tool("tools/bench_load.py", "--seconds", "5", "--factor", f"{LOAD_FACTOR:.2f}",
                  timeout=280)
        print("\nLOAD", json.dumps(r))
        assert r["input_msgs_per_s"] >= 200 * LOAD_FACTOR  # accepted by the decoder
        assert r["input_hz"]["HIGHRES_IMU"] > 90 * LOAD_FACTOR
        assert r["queue_max_bytes"] < 64 * 1024  # the daemon keeps up: no backlog builds
        assert r["valid_ticks"] > 0.5 * r["ticks"]
        assert r["gcs_datagrams"] >= 0.9 * r["wind_cov_sent"]
        return r

    def timing(r: dict) -> None:
        assert r["overruns"] == 0
        _no_missed_tick_of_its_own(r)
        assert r["jitter_p99_ms"] < bound(5.0)

    _once_more_if_late(run, timing)


@pytest.mark.timeout(600)
def test_soak_short():
    """20 s at nominal rates. A leak of 2 MB per 30 min cannot be seen in 20 s; this catches
    per-message or per-tick leaks (≥ ~100 bytes per message would grow RSS by ≥ 0.5 MB)."""
    def run() -> dict:
        r = _tool("tools/soak.py", "--minutes", "0.34", "--sample", "2",
                  "--max-growth-mb", "0.5", timeout=280)
        print("\nSOAK", json.dumps(r))
        assert r["rss_growth_mb"] <= 0.5
        assert r["rss_samples"] >= 8
        return r

    def timing(r: dict) -> None:
        assert r["overruns"] == 0
        _no_missed_tick_of_its_own(r)

    _once_more_if_late(run, timing)
