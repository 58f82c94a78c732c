"""The daemon's online bias trim, live: the simulated vehicle hovers in still air, the
operator marks the hover through the control socket (``windd trim``) and through
MAV_CMD_USER_1 on the autopilot link; the trim is checked, applied between ticks, reverted."""

from __future__ import annotations

import asyncio
import json
import time

import pytest

from tests.service.harness import DaemonThread, daemon_config, sim_vehicle, wait_for
from windd.cli import main
from windd.mavlink.dialect import dialect
from windd.service.control import request


def test_trim_marked_hover_is_applied_and_reverted(tmp_path, capsys):
    sock = tmp_path / "run" / "control.sock"
    with sim_vehicle(tmp_path / "sim", "indoor-hover", seed=5, duration_s=90) as (port, _):
        cfg = daemon_config(f"tcp:127.0.0.1:{port}", [], control_socket=str(sock),
                            bias_trim={"enabled": True, "min_duration_s": 2.0,
                                       "settle_s": 0.5})
        with DaemonThread(cfg, tmp_path / "daemon.log") as dt:
            d = dt.daemon
            assert d is not None and d.trim is not None
            assert wait_for(lambda: d.latest.estimate is not None and d.latest.estimate.valid,
                            30)
            assert (sock.stat().st_mode & 0o777) == 0o600
            assert main(["trim", "finish", "--socket", str(sock)]) == 1  # nothing marked
            assert "no hover is being marked" in capsys.readouterr().out
            assert main(["trim", "start", "--socket", str(sock)]) == 0
            assert "marking a hover" in capsys.readouterr().out
            time.sleep(3.0)
            assert main(["trim", "finish", "--socket", str(sock), "--json"]) == 0, \
                capsys.readouterr()
            reply = json.loads(capsys.readouterr().out)
            assert reply["ok"] and "still-air trim applied" in reply["text"]
            assert d.trim.applied is not None and d.trim.applied["kind"] == "still-air"
            trim = d.trim.applied["trim_n"]
            assert max(abs(x) for x in trim) < 1.0  # same airframe: a small trim
            assert d.estimator.offset_state().b == pytest.approx(tuple(trim[:2]))
            assert reply["trim"]["offset_n"] == pytest.approx(trim[:2])
            valid0 = d.counters["valid"]
            assert wait_for(lambda: d.counters["valid"] > valid0 + 25, 5)  # still estimating
            assert main(["trim", "revert", "--socket", str(sock)]) == 0
            assert d.estimator.offset_state().b == (0.0, 0.0)

            # The same through MAVLink: COMMAND_LONG MAV_CMD_USER_1 to component 191.
            msg = dialect().MAVLink_command_long_message(
                d.identity.system_id, 191, cfg.bias_trim.command, 0, 1, 0, 0, 0, 0, 0, 0)
            msg._header = type("H", (), {"srcSystem": 255, "srcComponent": 190})()
            assert dt.loop is not None
            dt.loop.call_soon_threadsafe(d.feed, [msg], time.monotonic_ns() // 1000)
            assert wait_for(lambda: d.trim.marking, 5)
            assert d.counters["commands_received"] == 1
            reply = asyncio.run(request(sock, "status"))
            assert reply["ok"] and reply["trim"]["marking"] is True
        log = (tmp_path / "daemon.log").read_text()
        assert '"event": "bias_trim_applied"' in log and '"event": "bias_trim_reverted"' in log


def test_trim_is_refused_when_off(tmp_path, capsys):
    sock = tmp_path / "c.sock"
    cfg = daemon_config("tcp:127.0.0.1:9", [], control_socket=str(sock))
    with DaemonThread(cfg, tmp_path / "daemon.log"):
        assert wait_for(sock.exists, 5)
        assert main(["trim", "start", "--socket", str(sock)]) == 1
        assert "bias_trim.enabled is false" in capsys.readouterr().out
        bad = asyncio.run(_raw(sock, b"not json\n"))
        assert bad["ok"] is False and "JSON" in bad["text"]
        unknown = asyncio.run(request(sock, "reboot"))
        assert unknown["ok"] is False and "unknown command" in unknown["text"]
        long = asyncio.run(_raw(sock, b"x" * 10000 + b"\n"))
        assert long["ok"] is False
        assert asyncio.run(request(sock, "status"))["ok"]  # still serving
    assert not sock.exists()
    assert main(["trim", "status", "--socket", str(sock)]) == 69


async def _raw(path, data: bytes) -> dict:
    reader, writer = await asyncio.open_unix_connection(str(path))
    writer.write(data)
    await writer.drain()
    line = await reader.readline()
    writer.close()
    return json.loads(line)
