"""A failure inside the daemon is never a zombie: any task's (or the input path's) exception
stops the daemon, logged with its traceback, and it exits 70 (EX_SOFTWARE) so systemd
restarts it."""

from __future__ import annotations

import asyncio
import json
import time

import pytest

from tests.service.harness import DaemonThread, GcsListener, daemon_config, sim_vehicle, wait_for
from windd.service.daemon import serve

START_S = 225.0


def _failed(log) -> list[dict]:
    out = []
    for line in log.read_text().splitlines():
        try:
            e = json.loads(line)
        except ValueError:
            continue
        if e.get("event") == "task_failed":
            out.append(e)
    return out


@pytest.mark.timeout(480)
@pytest.mark.parametrize("where", ["tick", "input"])
def test_a_crash_stops_the_daemon_with_exit_70(tmp_path, where):
    gcs = GcsListener()
    log = tmp_path / "daemon.log"
    try:
        with sim_vehicle(tmp_path / "sim", seed=51, start_s=START_S, duration_s=60.0) as (
                port, _):
            cfg = daemon_config(f"tcp:127.0.0.1:{port}", [f"udpout:127.0.0.1:{gcs.port}"],
                                output={"wind_cov_hz": 25})
            with DaemonThread(cfg, log_path=log) as d:
                assert wait_for(lambda: sum(w.valid for w in gcs.wind) > 10, 60)
                target = d.daemon.estimator if where == "tick" else d.daemon.decoder
                name = "step" if where == "tick" else "decode"
                real = getattr(target, name)
                calls = [0]

                def broken(arg):
                    calls[0] += 1
                    if calls[0] > 3:
                        raise ZeroDivisionError("injected fault")
                    return real(arg)

                setattr(target, name, broken)
                assert wait_for(lambda: not d.thread.is_alive(), 60), "a zombie"
                n_hb = len(gcs.heartbeats)
                time.sleep(1.5)
                assert len(gcs.heartbeats) == n_hb  # heartbeats stopped with it
    finally:
        gcs.close()
    assert d.result == 70
    (ev,) = _failed(log)
    assert ev["task"] == ("ticker" if where == "tick" else "autopilot_input")
    assert "ZeroDivisionError: injected fault" in ev["traceback"]
    assert "broken" in ev["traceback"]


@pytest.mark.timeout(480)
def test_serve_returns_70_when_a_task_fails(tmp_path):
    """What ``windd run`` returns (``asyncio.run(serve(cfg))``)."""
    cfg = daemon_config("tcp:127.0.0.1:9", [])

    def sabotage(daemon):
        async def boom():
            await asyncio.sleep(0.2)
            raise RuntimeError("heartbeat task bug")

        daemon.output.heartbeats = lambda stop: boom()

    assert asyncio.run(serve(cfg, on_started=sabotage)) == 70
