"""Coverage report: what the calibration points lack, in words the operator can act on."""

import numpy as np

from windd.calib.coverage import ZERO_AIRSPEED_GAP, coverage_of


def _ring(speed: float, n: int = 12) -> np.ndarray:
    a = np.radians(np.arange(n) * 360.0 / n)
    return np.c_[speed * np.cos(a), speed * np.sin(a), np.zeros(n)]


def test_no_point_at_zero_airspeed_is_reported_with_what_to_fly() -> None:
    windy = coverage_of(np.vstack([_ring(v) for v in (1.0, 2.0, 3.0)]))  # a steady wind
    assert 0 in windy.missing_levels and ZERO_AIRSPEED_GAP in windy.gaps()
    still = coverage_of(np.vstack([np.zeros((4, 3)), *(_ring(v) for v in (1.0, 2.0, 3.0))]))
    assert still.missing_levels == () and ZERO_AIRSPEED_GAP not in still.gaps()


def test_the_climb_levels_come_from_the_ned_vertical_airflow_when_given() -> None:
    """Along the body axis a tunnel point's z target holds the tilt's share of the
    horizontal airflow (0.9 m/s at 8 m/s): the climb levels are the NED airflow's."""
    ar = _ring(8.0)
    ar[:, 2] = 0.9
    assert coverage_of(ar).vertical_levels == (1,)
    ned = coverage_of(ar, air_z_ned=np.zeros(len(ar)))
    assert ned.vertical_levels == (0,) and ned.vz_range_m_s == (0.0, 0.0)
