"""Offline mode: a real .tlog that mavutil and MAVProxy's mavlogdump read, truth.csv, rates."""

from __future__ import annotations

import csv
import itertools
import os
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from link_kinematic import KinematicVehicle, boot_times_s, rate_hz, read_tlog

from tests import subproc
from windd.sim.offline import TRUTH_COLUMNS, run_offline

MAVLOGDUMP = Path(sys.executable).with_name("mavlogdump.py")


@pytest.fixture(scope="module")
def ardupilot_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ap")
    summary = run_offline("kinematic", out, vehicle=KinematicVehicle(duration_s=30.0))
    return out, summary, read_tlog(out / "flight.tlog")


@pytest.fixture(scope="module")
def px4_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("px4")
    run_offline("kinematic", out, flavour="px4", requests_hz={},
                vehicle=KinematicVehicle(duration_s=30.0, outdoor=False))
    return out, read_tlog(out / "flight.tlog")


def test_tlog_is_mavproxy_format(ardupilot_run):
    out, summary, msgs = ardupilot_run
    raw = (out / "flight.tlog").read_bytes()
    # 8-byte big-endian µs timestamp, then a MAVLink 2 frame starting 0xFD
    t0 = int.from_bytes(raw[:8], "big")
    assert 1.6e15 < t0 < 2.2e15
    assert raw[8] == 0xFD
    assert len(msgs) == summary.frames
    stamps = np.array([t for t, _ in msgs])
    assert np.all(np.diff(stamps) >= 0)  # receive order on a clean link
    assert stamps[-1] - stamps[0] == pytest.approx(30.0, abs=0.1)


def test_default_rates_and_requested_highres_imu(ardupilot_run):
    _, _, msgs = ardupilot_run
    expect = {"HIGHRES_IMU": 100, "ATTITUDE": 50, "LOCAL_POSITION_NED": 30,
              "ESC_TELEMETRY_1_TO_4": 50, "SERVO_OUTPUT_RAW": 10}
    for kind, hz in expect.items():
        assert rate_hz(boot_times_s(msgs, kind)) == pytest.approx(hz, rel=0.1), kind
    kinds = Counter(m.get_type() for _, m in msgs)
    assert kinds["HEARTBEAT"] == pytest.approx(30, abs=1)
    assert kinds["SYSTEM_TIME"] == pytest.approx(30, abs=1)
    assert kinds["COMMAND_LONG"] == 1 and kinds["COMMAND_ACK"] == 1
    assert "ESC_STATUS" not in kinds
    hb = next(m for _, m in msgs if m.get_type() == "HEARTBEAT")
    assert (hb.type, hb.autopilot) == (2, 3)  # quadrotor, ArduPilot


def test_px4_flavour(px4_run):
    _, msgs = px4_run
    kinds = Counter(m.get_type() for _, m in msgs)
    assert "ESC_TELEMETRY_1_TO_4" not in kinds
    assert rate_hz(boot_times_s(msgs, "ESC_STATUS")) == pytest.approx(50, rel=0.1)
    # PX4 streams HIGHRES_IMU without being asked
    assert rate_hz(boot_times_s(msgs, "HIGHRES_IMU")) == pytest.approx(100, rel=0.1)
    hb = next(m for _, m in msgs if m.get_type() == "HEARTBEAT")
    assert hb.autopilot == 12
    esc = next(m for _, m in msgs if m.get_type() == "ESC_STATUS")
    assert list(esc.rpm) == [4000, 4010, 3990, 4005]


def test_ardupilot_sends_no_highres_imu_unasked(tmp_path):
    run_offline("k", tmp_path, requests_hz={}, vehicle=KinematicVehicle(duration_s=5.0))
    kinds = Counter(m.get_type() for _, m in read_tlog(tmp_path / "flight.tlog"))
    assert kinds["HIGHRES_IMU"] == 0 and kinds["ATTITUDE"] > 0


def test_messages_carry_the_vehicle_readings(ardupilot_run):
    _, _, msgs = ardupilot_run
    veh = KinematicVehicle()
    imu = next(m for _, m in msgs if m.get_type() == "HIGHRES_IMU")
    assert imu.zacc == pytest.approx(veh.imu().accel_b[2], rel=1e-6)
    esc = next(m for _, m in msgs if m.get_type() == "ESC_TELEMETRY_1_TO_4")
    assert list(esc.rpm) == [4000, 4010, 3990, 4005]
    assert list(esc.voltage) == [2400] * 4  # cV
    servo = next(m for _, m in msgs if m.get_type() == "SERVO_OUTPUT_RAW")
    assert (servo.servo1_raw, servo.servo4_raw, servo.servo5_raw) == (1500, 1505, 0)


def test_truth_csv_in_autopilot_time_base(ardupilot_run):
    out, summary, msgs = ardupilot_run
    with open(out / "truth.csv") as fh:
        rows = list(csv.reader(fh))
    assert ",".join(rows[0]) == TRUTH_COLUMNS
    data = np.array(rows[1:], dtype=float)
    assert len(data) == summary.truth_rows
    assert rate_hz(list(data[:, 0])) == pytest.approx(50, rel=0.01)
    att = boot_times_s(msgs, "ATTITUDE")
    assert data[0, 0] <= att[0] + 0.02 and data[-1, 0] >= att[-1] - 0.02
    # ar = wind - vel, column-wise
    np.testing.assert_allclose(data[:, 4:7], data[:, 1:4] - data[:, 10:13], atol=1e-5)
    anemo = np.loadtxt(out / "anemometer.csv", delimiter=",", skiprows=1)
    assert np.median(np.diff(anemo[:, 0])) == pytest.approx(1 / 0.3, rel=0.01)


def test_no_anemometer_indoors(px4_run):
    out, _ = px4_run
    assert not (out / "anemometer.csv").exists()


def _mavlogdump(path: Path, *extra: str) -> str:
    env = dict(os.environ, MAVLINK20="1")
    p = subproc.run([sys.executable, str(MAVLOGDUMP), *extra, str(path)], timeout=240,
                    env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    return p.stdout


@pytest.mark.skipif(not MAVLOGDUMP.exists(), reason="MAVProxy/pymavlink tools not installed")
def test_mavlogdump_reads_tlog(ardupilot_run):
    out, _, msgs = ardupilot_run
    text = _mavlogdump(out / "flight.tlog", "--types", "ATTITUDE,ESC_TELEMETRY_1_TO_4")
    lines = [ln for ln in text.splitlines() if ln.strip()]
    n_att = sum(1 for _, m in msgs if m.get_type() == "ATTITUDE")
    assert sum("ATTITUDE" in ln for ln in lines) == n_att
    assert any("ESC_TELEMETRY_1_TO_4" in ln and "rpm" in ln for ln in lines)


@pytest.mark.skipif(not MAVLOGDUMP.exists(), reason="MAVProxy/pymavlink tools not installed")
def test_mavlogdump_reads_px4_tlog(px4_run):
    """mavlogdump's default dialect has no ESC_STATUS, but the rest of the log reads."""
    out, msgs = px4_run
    text = _mavlogdump(out / "flight.tlog", "--types", "ATTITUDE")
    n_att = sum(1 for _, m in msgs if m.get_type() == "ATTITUDE")
    assert sum("ATTITUDE" in ln for ln in text.splitlines()) == n_att


@pytest.fixture(scope="module")
def real_sim():
    pytest.importorskip("windd.sim.vehicle")
    return pytest.importorskip("windd.sim.scenarios")


def test_cli_offline_real_vehicle(tmp_path, real_sim):
    """``windd sim`` end to end through the CLI on the physics helper's SimVehicle."""
    from windd.cli import main

    assert main(["sim", "outdoor-hover", "--out", str(tmp_path), "--duration", "8"]) == 0
    msgs = read_tlog(tmp_path / "flight.tlog")
    for kind, hz in {"ATTITUDE": 50, "HIGHRES_IMU": 100, "LOCAL_POSITION_NED": 30}.items():
        assert rate_hz(boot_times_s(msgs, kind)) == pytest.approx(hz, rel=0.1), kind
    imu = np.array([[m.xacc, m.yacc, m.zacc] for _, m in msgs if m.get_type() == "HIGHRES_IMU"])
    assert np.median(imu[:, 2]) == pytest.approx(-9.8, abs=1.0)  # hovering: specific force up
    rpm = np.array([m.rpm for _, m in msgs if m.get_type() == "ESC_TELEMETRY_1_TO_4"])
    assert np.all(rpm[-50:] > 1000)
    truth = np.loadtxt(tmp_path / "truth.csv", delimiter=",", skiprows=1)
    att = boot_times_s(msgs, "ATTITUDE")
    assert truth[0, 0] == pytest.approx(att[0], abs=0.05)
    assert truth[-1, 0] == pytest.approx(att[-1], abs=0.05)
    assert (tmp_path / "anemometer.csv").exists()  # outdoor scenario


def test_cli_offline_px4_with_faults(tmp_path, real_sim):
    from windd.cli import main

    rc = main(["sim", "indoor-hover", "--out", str(tmp_path), "--duration", "8",
               "--flavour", "px4", "--reboot", "4", "--stop-stream", "ESC@1:2",
               "--loss", "5", "--seed", "2"])
    assert rc == 0
    msgs = read_tlog(tmp_path / "flight.tlog")
    kinds = Counter(m.get_type() for _, m in msgs)
    assert kinds["ESC_STATUS"] > 0 and kinds["ESC_TELEMETRY_1_TO_4"] == 0
    att = boot_times_s(msgs, "ATTITUDE")
    assert sum(b < a for a, b in itertools.pairwise(att)) == 1  # one reboot
    esc_t = np.array([t for t, m in msgs if m.get_type() == "ESC_STATUS"]) - msgs[0][0]
    assert not np.any((esc_t > 1.05) & (esc_t < 2.0))  # ESC stream stopped 1..2 s
    assert not (tmp_path / "anemometer.csv").exists()


def test_cli_list_and_usage_errors(capsys, real_sim):
    from windd.cli import main

    assert main(["sim", "--list"]) == 0
    listed = capsys.readouterr().out
    for name in real_sim.SCENARIOS:
        assert name in listed
    assert main(["sim", "no-such-scenario", "--out", "/tmp/x"]) == 2
    assert main(["sim", "indoor-hover"]) == 2  # no --out
    assert main(["sim", "indoor-hover", "--out", "/tmp/x", "--loss", "300"]) == 2


def test_system_time_matches_the_log_clock(ardupilot_run):
    _, _, msgs = ardupilot_run
    st = [(t, m) for t, m in msgs if m.get_type() == "SYSTEM_TIME"]
    assert len(st) > 20
    for t, m in st:
        assert m.time_unix_usec / 1e6 == pytest.approx(t, abs=1e-3)
    boot = [m.time_boot_ms for _, m in st]
    assert np.allclose(np.diff(boot), 1000, atol=3)
