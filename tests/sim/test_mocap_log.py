"""The motion-capture lab's logs of the fan scenarios: flight.csv in windd's CSV schema
(mocap attitude and velocity, commanded thrust, no accelerometer) and wind_nominal.csv,
in the tlog's and truth.csv's time base."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from windd.core.frames import euler_to_quat, quat_to_dcm_batch
from windd.logs import read_log
from windd.sim.airframes import G0
from windd.sim.mocap import FLIGHT_CSV_COLUMNS, WIND_NOMINAL_COLUMNS, MocapSampler
from windd.sim.offline import run_offline
from windd.sim.scenarios import FAN_PREROLL_S, FAN_SPINUP_S
from windd.sim.vehicle import SimVehicle

PIECE_S = FAN_PREROLL_S + 6.0


@pytest.fixture(scope="module")
def flown(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fan")
    run_offline("fig8-fan-4.2", out, airframe="light", duration_s=PIECE_S)
    return out


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, encoding="ascii") as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_the_fan_flight_writes_the_mocap_logs_beside_the_tlog(flown: Path) -> None:
    for name in ("flight.tlog", "truth.csv", "flight.csv", "wind_nominal.csv"):
        assert (flown / name).stat().st_size > 0, name
    header, rows = _csv(flown / "flight.csv")
    assert header == FLIGHT_CSV_COLUMNS.split(",")
    assert not {"ax", "ay", "az"} & set(header)
    assert np.allclose(np.diff(rows[:, 0]), 0.02)  # 50 Hz
    assert rows[-1, 0] - rows[0, 0] > PIECE_S - 0.1
    wh, wind = _csv(flown / "wind_nominal.csv")
    assert wh == WIND_NOMINAL_COLUMNS.split(",")
    np.testing.assert_array_equal(wind[:, 0], rows[:, 0])


def test_windd_reads_flight_csv_with_the_thrust_column(flown: Path) -> None:
    log = read_log(flown / "flight.csv", thrust_source="thrust")
    assert log.thrust_kind == "thrust" and log.accel_derived
    assert len(log.att_t) == len(log.vel_t) == len(log.thr_t) > 0.9 * PIECE_S * 50
    # specific force derived from velocity, in the hover before the figure eight: −g along
    # body z, and the drag of the 4.2 m/s headwind (≈ 1 N on 2.6 kg) pushing the nose back
    hover = (log.imu_t > log.imu_t[0] + 6e6) & (log.imu_t < log.imu_t[0] + 9.5e6)
    ax, ay, az = np.median(log.imu_accel[hover], axis=0)
    assert az == pytest.approx(-G0, abs=0.1)
    assert -0.6 < ax < -0.15 and abs(ay) < 0.15


def test_flight_csv_and_the_tlog_share_the_autopilot_time_base(flown: Path) -> None:
    """One truth file serves both logs: the CSV's times are truth.csv's times, and the
    CSV's attitude and velocity match the tlog's at the same autopilot times."""
    _, rows = _csv(flown / "flight.csv")
    _, truth = _csv(flown / "truth.csv")
    t_us = np.round(rows[:, 0] * 1e6).astype(np.int64)
    truth_us = np.round(truth[:, 0] * 1e6).astype(np.int64)
    assert np.isin(t_us, truth_us).all()
    i = np.searchsorted(truth_us, t_us)
    lag_err = rows[:, 5:8] - truth[i, 10:13]  # mocap vs true velocity, half a sample late
    assert np.sqrt((lag_err**2).mean()) < 0.04
    tlog = read_log(flown / "flight.tlog")
    j = np.searchsorted(tlog.att_t, t_us)
    same = (j < len(tlog.att_t)) & (tlog.att_t[np.minimum(j, len(tlog.att_t) - 1)] == t_us)
    assert same.mean() > 0.95  # ATTITUDE at 50 Hz: stamped at the same autopilot times
    z_csv = quat_to_dcm_batch(rows[same, 1:5])[:, :, 2]
    z_tlog = quat_to_dcm_batch(tlog.att_q[j[same]])[:, :, 2]
    tilt_diff = np.degrees(np.arccos(np.clip((z_csv * z_tlog).sum(axis=1), -1, 1)))
    assert np.median(tilt_diff) < 2.0
    # vertical velocity during the figure eight: the tlog's EKF lags, never leads, by < 0.2 s
    vt = np.interp(t_us, tlog.vel_t, tlog.vel_n[:, 2])
    moving = t_us > t_us[0] + (FAN_PREROLL_S + 1.0) * 1e6
    a, b = rows[moving, 7] - rows[moving, 7].mean(), vt[moving] - vt[moving].mean()
    lags = np.arange(-15, 16)
    corr = [np.dot(a[max(0, -k):len(a) - max(0, k)], b[max(0, k):len(b) - max(0, -k)])
            for k in lags]
    assert 0 <= lags[int(np.argmax(corr))] * 0.02 <= 0.2


def test_thrust_n_is_the_commanded_thrust_and_wind_nominal_the_fan_set_speed(
        flown: Path) -> None:
    _, rows = _csv(flown / "flight.csv")
    _, wind = _csv(flown / "wind_nominal.csv")
    v = SimVehicle("fig8-fan-4.2", "light")
    t = rows[:, 0] - v.boot_time_us / 1e6  # scenario time
    hover = (t > FAN_SPINUP_S[1] + 2.0) & (t < FAN_PREROLL_S)
    true_weight = v.airframe.mass_kg * G0
    # the nominal (thrust-stand) curve overstates the installed rotors' thrust: the command
    # that carries the weight is larger than the weight the true thrust equals in hover
    assert rows[hover, 8].mean() > 1.01 * true_weight
    assert wind[t < FAN_SPINUP_S[0], 1].max() == 0.0
    np.testing.assert_allclose(wind[t > FAN_SPINUP_S[1], 1], 4.2)
    mid = np.abs(t - sum(FAN_SPINUP_S) / 2) < 0.011
    np.testing.assert_allclose(wind[mid, 1], 2.1, atol=0.03)  # linear spin-up ramp
    assert np.all(wind[:, 2:] == 0.0)


def test_mocap_attitude_carries_the_airframes_fixed_marker_misalignment() -> None:
    ref = None
    for flight in (0, 1):
        v = SimVehicle("fig8-fan-0", "light", flight=flight)
        s = MocapSampler(v)
        err, vel_err = [], []
        for _ in range(150):
            v.advance_to(v.time_us + 20_000)
            row = s.sample()
            if row is None:
                continue
            r_true = quat_to_dcm_batch(np.array([[v.dyn.qw, v.dyn.qx, v.dyn.qy, v.dyn.qz]]))[0]
            r_m = quat_to_dcm_batch(np.array([row[0][1:5]]))[0]
            err.append(r_true.T @ r_m)
            vel_err.append(np.array(row[0][5:8]) - [v.dyn.vn, v.dyn.ve, v.dyn.vd])
            assert row[0][8] == v.controller.thrust_cmd_n
        r_bm = np.mean(err, axis=0)
        d2r = math.pi / 180
        q = euler_to_quat(*(a * d2r for a in v.airframe.mocap_misalign_deg))
        np.testing.assert_allclose(r_bm, quat_to_dcm_batch(np.array([q]))[0], atol=2e-4)
        sd = np.std(vel_err, axis=0)
        assert np.all((sd > 0.004) & (sd < 0.02)), sd  # mocap: low-noise velocity
        if ref is not None:
            np.testing.assert_allclose(r_bm, ref, atol=2e-4)  # the same markers every flight
        ref = r_bm
    assert 0.1 <= max(abs(a) for a in v.airframe.mocap_misalign_deg) < 1.0  # tenths of a °


def test_scenarios_without_a_lab_write_no_mocap_log(tmp_path: Path) -> None:
    run_offline("indoor-hover", tmp_path, airframe="light", duration_s=1.0)
    assert not (tmp_path / "flight.csv").exists()
    assert not (tmp_path / "wind_nominal.csv").exists()
