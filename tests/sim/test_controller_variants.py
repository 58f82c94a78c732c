"""Controller variants: every one tracks the 12.1 m/s fan figure eight on every airframe
within the tilt and thrust limits, and they track it measurably differently.

Each flight is the pre-roll and the first two loops (23 s of scenario time)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import signal

from windd.core.frames import quat_to_dcm_batch
from windd.sim.airframes import AIRFRAMES
from windd.sim.controller import MAX_TILT_RAD
from windd.sim.controllers import CONTROLLERS, get_controller
from windd.sim.record import fly
from windd.sim.scenarios import FAN_PREROLL_S
from windd.sim.seeding import DEFAULT_CONTROLLER
from windd.sim.vehicle import SimVehicle

SCENARIO = "fig8-fan-12.1"
PIECE_S = FAN_PREROLL_S + 4 * math.pi


def _metrics(rec) -> dict[str, float]:
    t = rec["t_s"]
    on = t > FAN_PREROLL_S + 1.5
    e = (rec["true_pos_n"] - rec["setpoint"][:, :3])[on]
    z = quat_to_dcm_batch(rec["true_q"])[:, :, 2]
    af = rec.vehicle.airframe
    f, p = signal.welch(rec["thrust_cmd_n"][on], fs=50.0, nperseg=256)
    df = f[1] - f[0]
    return {
        "rms_3d": float(np.sqrt((e**2).sum(axis=1).mean())),
        "rms_n": float(np.sqrt((e[:, 0] ** 2).mean())),
        "rms_d": float(np.sqrt((e[:, 2] ** 2).mean())),
        "tilt_max_deg": float(np.degrees(np.arccos(np.clip(z[:, 2], -1, 1))).max()),
        "omega_max": float(rec["true_rpm"].max() / af.rpm_max),
        "thrust_hf_n": float(np.sqrt(p[f > 3.0].sum() * df)),
        "ptp_n": float(np.ptp(rec["true_pos_n"][on, 0])),
        "ptp_d": float(np.ptp(rec["true_pos_n"][on, 2])),
    }


@pytest.fixture(scope="module")
def light() -> dict[str, dict[str, float]]:
    return {c: _metrics(fly(SCENARIO, "light", duration_s=PIECE_S, controller=c))
            for c in CONTROLLERS}


def test_at_least_six_variants_and_the_default_is_todays_controller() -> None:
    assert len(CONTROLLERS) >= 6
    assert {"baseline", "soft", "stiff", "no-ff", "adaptive", "high-integral"} <= set(CONTROLLERS)
    assert DEFAULT_CONTROLLER == "baseline"
    g = get_controller("baseline")
    assert (g.kp_pos, g.kp_vel, g.ki_vel) == ((1.2, 1.2, 1.5), (2.4, 2.4, 3.5), (0.9, 0.9, 1.5))
    assert g.accel_ff and g.adaptive_tau_s is None
    assert SimVehicle("indoor-hover").controller.gains is g
    for g in CONTROLLERS.values():
        assert len(g.description) > 40
    with pytest.raises(KeyError, match="known"):
        SimVehicle("indoor-hover", controller="pid-from-mars")


@pytest.mark.parametrize("airframe", sorted(AIRFRAMES))
def test_every_variant_flies_the_fast_figure_eight_within_limits(airframe: str) -> None:
    for c in CONTROLLERS:
        m = _metrics(fly(SCENARIO, airframe, rate_hz=25.0, duration_s=PIECE_S, controller=c))
        assert m["rms_3d"] < 0.5, (c, m)
        assert m["tilt_max_deg"] < math.degrees(MAX_TILT_RAD) - 1.0, (c, m)
        assert m["omega_max"] < 0.9, (c, m)  # thrust margin left for control


def test_the_variants_track_differently(light) -> None:
    m = light
    for c, x in m.items():
        if c == "no-ff":  # the feedback alone lags the path and overshoots it
            assert 1.15 < x["ptp_n"] / 2.5 < 1.6 and 1.15 < x["ptp_d"] / 1.5 < 1.6, x
            continue
        assert x["ptp_n"] == pytest.approx(2.5, rel=0.15), c  # the figure eight is flown
        assert x["ptp_d"] == pytest.approx(1.5, rel=0.15), c
    assert m["stiff"]["rms_3d"] < 0.6 * m["baseline"]["rms_3d"]
    assert m["soft"]["rms_3d"] > 1.4 * m["baseline"]["rms_3d"]
    assert m["no-ff"]["rms_d"] > 3.0 * m["baseline"]["rms_d"]  # no acceleration feed-forward
    assert m["adaptive"]["rms_d"] < 0.6 * m["baseline"]["rms_d"]  # residual force cancelled
    assert m["high-integral"]["rms_d"] < 0.9 * m["baseline"]["rms_d"]
    assert m["stiff"]["thrust_hf_n"] > 1.5 * m["soft"]["thrust_hf_n"]  # busier thrust
    for a, b in itertools.combinations(m, 2):
        rel = max(abs(m[a][k] - m[b][k]) / max(m[a][k], m[b][k]) for k in ("rms_n", "rms_d"))
        assert rel > 0.1, (a, b, m[a], m[b])


def test_the_commanded_thrust_is_the_mixers_demand_through_the_nominal_curve() -> None:
    v = SimVehicle(SCENARIO, "light", controller="adaptive")
    v.advance_to(v.time_us + 12_000_000)
    af = v.airframe
    cmd = sum(af.nominal_thrust(o) for o in v.dyn.omega_cmd)
    assert v.controller.thrust_cmd_n == pytest.approx(cmd, rel=1e-9)
    assert abs(v.controller.thrust_cmd_n - v.truth().thrust_n) > 0.05  # not the true thrust
