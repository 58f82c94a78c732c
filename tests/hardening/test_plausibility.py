"""Physically absurd but CRC-valid telemetry never makes a valid wind, and a wind beyond
physical bounds is never valid.

Each frame goes through the daemon's own input path (tests/hardening/fuzzing.py: parser,
decoder with the vehicle's limits, aligner, estimator) between frames of a plausible hover.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from tests.hardening.fuzzing import Hover, Pipeline, _mav, heartbeat
from tests.service.harness import VEHICLE
from windd import synthetic
from windd.config import load_vehicle
from windd.core.estimator import EstimateFlag, WindEstimator
from windd.core.model_fit import fit_wind_model
from windd.mavlink.decode import MavlinkDecoder
from windd.mavlink.dialect import dialect

H_MAX, V_MAX = 40.0, 10.0


def _fly(inject, ticks: int = 300, pipeline: Pipeline | None = None) -> Pipeline:
    """Warm up on clean hover, then ``ticks`` ticks each with one injected frame
    (``inject(t_us)`` packs it, ``t_us`` a plausible autopilot time)."""
    pl = pipeline or Pipeline()
    hover = Hover(3)
    pl.feed([heartbeat()])
    pl.feed(hover.frames(200))
    assert pl.d.latest.estimate.valid
    pl.worst = 0.0  # type: ignore[attr-defined]
    for _ in range(ticks):
        frames = hover.frames(1)
        frames.insert(2, inject(hover.t_us - 15_000))
        pl.feed(frames)
        e = pl.d.latest.estimate
        if e.valid:
            h, v = math.hypot(e.wind_n[0], e.wind_n[1]), abs(e.wind_n[2])
            assert h <= H_MAX and v <= V_MAX, e
            pl.worst = max(pl.worst, h, v)  # type: ignore[attr-defined]
    return pl


def _rejected(pl: Pipeline, mtype: str) -> int:
    return pl.d.decoder.stats.rejected_by_type[(mtype, "out_of_range")]


@pytest.mark.parametrize("zacc", [-399.0, -60.0, 45.0])
def test_absurd_accelerations_are_refused(zacc):
    m, mav = dialect(), _mav()
    pl = _fly(lambda t: m.MAVLink_highres_imu_message(
        t + 5_000, 0.0, 0.0, zacc, 0, 0, 0, 0, 0, 0, 1013.0, 0, 10.0, 25.0, 0x1A3F, 0).pack(mav))
    assert _rejected(pl, "HIGHRES_IMU") == 300
    assert pl.worst < 3.0  # the hover's own estimate, untouched


def test_sideways_specific_force_beyond_the_limit_is_refused():
    """A multirotor's thrust is along body z: 3 g along body x is no flight."""
    m, mav = dialect(), _mav()
    pl = _fly(lambda t: m.MAVLink_highres_imu_message(
        t + 5_000, 30.0, 0.0, -9.8, 0, 0, 0, 0, 0, 0, 1013.0, 0, 10.0, 25.0, 0x1A3F, 0).pack(mav))
    assert _rejected(pl, "HIGHRES_IMU") == 300


@pytest.mark.parametrize("rpm", [65535, 20000, 12500])
def test_rotor_speed_beyond_the_vehicles_rpm_max_is_refused(rpm):
    """sim-m300: rpm_max 9551, accepted up to 1.25 × that (11 939 rev/min)."""
    m, mav = dialect(), _mav()
    pl = _fly(lambda t: m.MAVLink_esc_telemetry_1_to_4_message(
        [40] * 4, [2400] * 4, [1000] * 4, [0] * 4, [rpm] * 4, [0] * 4).pack(mav))
    assert _rejected(pl, "ESC_TELEMETRY_1_TO_4") == 300
    assert pl.worst < 3.0


def test_spoofed_50_m_s_velocity_is_refused():
    m, mav = dialect(), _mav()
    pl = _fly(lambda t: m.MAVLink_local_position_ned_message(
        (t + 5_000) // 1000, 0, 0, -10, 50.0, 0.0, 0.0).pack(mav))
    assert _rejected(pl, "LOCAL_POSITION_NED") == 300
    assert pl.worst < 3.0


def _vehicle_with(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "v.yaml"
    p.write_text(VEHICLE.read_text() + text)
    return p


def test_limits_are_the_vehicles_own(tmp_path):
    """limits.speed_max_m_s raised: a 50 m/s velocity is accepted; rpm_margin and the PWM
    curve's range set the rotor bounds."""
    v = load_vehicle(_vehicle_with(tmp_path, "limits: {speed_max_m_s: 60, rpm_margin: 2}\n"))
    lim = v.input_limits()
    assert lim.speed_max_m_s == 60 and lim.rpm_max == pytest.approx(2 * 9551.1)
    assert lim.pwm_min_us == pytest.approx(1100 - 0.25 * 850)
    assert lim.pwm_max_us == pytest.approx(1950 + 0.25 * 850)


def test_pwm_outside_the_curves_range_is_refused():
    """sim-m300's PWM curve spans 1100..1950 µs: accepted within 25 % of the span beyond
    either end (887.5..2162.5 µs), and 0 (output off)."""
    m, mav = dialect(), _mav()
    dec = MavlinkDecoder(thrust_source="pwm", rotors=4,
                         limits=load_vehicle(VEHICLE).input_limits())
    parser = m.MAVLink(None)
    for k, (pwm, ok) in enumerate(((2300, False), (700, False), (1500, True), (0, True),
                                   (2150, True))):
        frame = m.MAVLink_servo_output_raw_message(100_000 * (k + 1), 0, pwm, 1500, 1500,
                                                   1500, *[0] * 12).pack(mav)
        (msg,) = parser.parse_buffer(frame)
        assert (dec.decode(msg) is not None) == ok, pwm


# ---------------------------------------------------------------- the output guard (core)
@pytest.fixture(scope="module")
def model():
    return fit_wind_model(synthetic.tunnel_table(yaw_step_deg=10.0), "synthetic")


def test_a_wind_beyond_physical_bounds_is_never_valid_in_step_and_batch(model):
    """The guard in WindEstimator: |horizontal| > wind_h_max_m_s or |vertical| >
    wind_v_max_m_s is IMPLAUSIBLE (not valid), the same tick by tick and in the batch."""
    n = 1500
    wind = np.array([-6.0, 0.0, 0.0])
    batch, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), wind)
    base = synthetic.params()
    ok = WindEstimator(base, model).run_batch(batch)
    assert ok.valid[-500:].all()
    tight = dataclasses.replace(base, wind_h_max_m_s=5.0)
    est = WindEstimator(tight, model)
    out = est.run_batch(batch)
    implausible = (out.flags & int(EstimateFlag.IMPLAUSIBLE)) != 0
    assert implausible[-500:].all() and not out.valid[-500:].any()
    assert np.isnan(out.wind_n[-500:]).all()
    steps = [est.step(batch.row(i)) for i in range(n)]
    assert [int(s.flags) for s in steps] == [int(f) for f in out.flags]
    assert [s.valid for s in steps] == list(out.valid)
    w = np.array([s.wind_n for s in steps])
    assert np.nanmax(np.abs(w - out.wind_n)) < 1e-9 if np.isfinite(w).any() else True
    up, _ = synthetic.flight(np.zeros((n, 3)), np.zeros(n), np.array([-3.0, 0.0, -2.0]))
    vz = WindEstimator(base, model).run_batch(up).wind_n[-500:, 2]
    assert np.all(np.abs(vz) > 1.0)
    vert = dataclasses.replace(base, wind_v_max_m_s=1.0)
    assert not WindEstimator(vert, model).run_batch(up).valid[-500:].any()


def test_the_vehicle_file_sets_the_output_bounds(tmp_path):
    v = load_vehicle(_vehicle_with(tmp_path, "limits: {wind_h_max_m_s: 25, wind_v_max_m_s: 4}\n"))
    p = v.estimator_params()
    assert (p.wind_h_max_m_s, p.wind_v_max_m_s) == (25.0, 4.0)
    assert load_vehicle(VEHICLE).estimator_params().wind_h_max_m_s == H_MAX
