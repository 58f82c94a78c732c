"""Damaged and odd logs: replay and calibrate use what is readable and say what was skipped;
a replay that is mostly invalid says how much and why; an unwrapped yaw is wrapped.

Logs come from the simulator (``.tlog``, offline) and from tests/evaluation/synth (CSV)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.evaluation import synth
from tests.service.harness import MODEL, VEHICLE
from windd.cli import main
from windd.mavlink.dialect import connect, encoder
from windd.sim.faults import FaultConfig
from windd.sim.offline import run_offline


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("sim")
    run_offline("tunnel-validation", out, seed=5, duration_s=40.0)
    return out


def _replay(log: Path, truth: Path | str, out: Path) -> int:
    return main(["replay", "--vehicle", str(VEHICLE), "--model", str(MODEL), "--log", str(log),
                 "--truth", str(truth), "--out", str(out), "--no-plots"])


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


def test_truncated_tlog_is_replayed_for_what_was_read(flight, tmp_path, capsys):
    data = (flight / "flight.tlog").read_bytes()
    cut = tmp_path / "cut.tlog"
    cut.write_bytes(data[: int(len(data) * 0.6) + 5])  # ends inside a record
    assert _replay(flight / "flight.tlog", flight / "truth.csv", tmp_path / "full") == 0
    capsys.readouterr()
    assert _replay(cut, flight / "truth.csv", tmp_path / "cut") == 0
    err = capsys.readouterr().err
    assert "warning" in err and "truncated" in err and "skipped" in err, err
    full, part = _rows(tmp_path / "full" / "estimates.csv"), _rows(tmp_path / "cut" /
                                                                     "estimates.csv")
    assert 0.5 * len(full) < len(part) < 0.7 * len(full)
    assert sum(r["valid"] == "1" for r in part) > 0.4 * len(full)
    metrics = json.loads((tmp_path / "cut" / "metrics.json").read_text())
    assert metrics["skipped"] and "truncated" in metrics["skipped"][-1]
    assert any("damaged" in w for w in metrics["warnings"])


def test_csv_with_some_nan_rows_is_replayed_without_them(tmp_path, capsys):
    b, wind = synth.tunnel_sweep(speeds=(0, 3, 6), yaw_step_deg=90.0, seed=1)
    log = synth.write_log(tmp_path / "f.csv", b)
    truth = synth.write_truth(tmp_path / "truth.csv", b.time_us, wind)
    lines = log.read_text().splitlines()
    bad = list(range(200, len(lines), 97))
    for i in bad:
        cells = lines[i].split(",")
        cells[3] = "nan"
        lines[i] = ",".join(cells)
    log.write_text("\n".join(lines) + "\n")
    model = tmp_path / "m.npz"
    assert main(["calibrate", "--vehicle", str(synth.VEHICLE), "--log", str(log), "--truth",
                 str(truth), "--out", str(model), "--no-noise-pass"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and f"{len(bad)} issues skipped" in err, err
    assert model.exists()
    assert main(["replay", "--vehicle", str(synth.VEHICLE), "--model", str(model), "--log",
                 str(log), "--truth", str(truth), "--out", str(tmp_path / "o"),
                 "--no-plots"]) == 0
    err = capsys.readouterr().err
    assert "line 201" in err and "non-finite" in err, err
    rows = _rows(tmp_path / "o" / "estimates.csv")
    assert sum(r["valid"] == "1" for r in rows) > 0.8 * len(rows)


def _rewrite_yaw(src: Path, dst: Path, turns: float) -> int:
    """Copy a .tlog with every ATTITUDE's yaw moved by ``turns`` full turns (unwrapped, as
    some autopilots report it); returns the number of ATTITUDE frames changed."""
    conn = connect(str(src))
    mav = encoder(1, 1)
    n = 0
    with dst.open("wb") as out:
        while (m := conn.recv_match()) is not None:
            if m.get_type() == "BAD_DATA":
                continue
            if m.get_type() == "ATTITUDE":
                m.yaw = m.yaw + turns * 2 * math.pi
                mav.srcSystem, mav.srcComponent = m.get_srcSystem(), m.get_srcComponent()
                buf = m.pack(mav)
                n += 1
            else:
                buf = m.get_msgbuf()
            out.write(int(m._timestamp * 1e6).to_bytes(8, "big") + bytes(buf))
    conn.close()
    return n


def test_an_unwrapped_yaw_is_wrapped_not_refused(flight, tmp_path, capsys):
    """Yaw is periodic: ATTITUDE yaw reported as yaw + 2 turns gives the same estimates."""
    moved = tmp_path / "unwrapped.tlog"
    assert _rewrite_yaw(flight / "flight.tlog", moved, 2.0) > 1000
    assert _replay(flight / "flight.tlog", flight / "truth.csv", tmp_path / "a") == 0
    assert _replay(moved, flight / "truth.csv", tmp_path / "b") == 0
    a, b = _rows(tmp_path / "a" / "estimates.csv"), _rows(tmp_path / "b" / "estimates.csv")
    assert len(a) == len(b)
    va = np.array([[float(r["wind_n"]), float(r["wind_e"])] for r in a])
    vb = np.array([[float(r["wind_n"]), float(r["wind_e"])] for r in b])
    assert sum(r["valid"] == "1" for r in b) == sum(r["valid"] == "1" for r in a) > len(a) / 2
    np.testing.assert_allclose(vb, va, atol=1e-3, equal_nan=True)


def test_a_mostly_invalid_replay_says_how_much_and_why(tmp_path, capsys):
    out = tmp_path / "sim"
    run_offline("tunnel-validation", out, seed=6, duration_s=40.0,
                faults=FaultConfig(stop_stream="ESC", stop_at_s=8.0))
    assert _replay(out / "flight.tlog", out / "truth.csv", tmp_path / "o") == 0
    err = capsys.readouterr().err
    line = next((x for x in err.splitlines() if "ticks invalid" in x), "")
    assert "warning" in line and "thrust stale" in line, err
    share = int(line.split("warning: ")[1].split("%")[0])
    assert 70 <= share <= 90, line
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert any("ticks invalid" in w for w in metrics["warnings"])
    assert 0.7 <= metrics["invalid"]["invalid_share"] <= 0.9
    assert metrics["invalid"]["by_reason"]["STALE_THRUST"] > 0.6
