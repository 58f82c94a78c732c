"""The body-frame map: its inputs, its calibration targets and its lag-matched wind triangle.

Drag is a body-frame phenomenon: rotor drag (H-force, induced drag) depends on the airflow
in the rotor plane, body drag on the flow's direction to the airframe. A map from the
horizontal force in the heading frame C to the horizontal airflow in C holds only at the
tilt it was calibrated at: at 12 m/s a multirotor leans ~15° into the wind, and a vertical
velocity of ±1.5 m/s (a vertical figure eight) changes the in-plane airflow by ±0.4 m/s
at the same horizontal airflow. The body-frame map reads the force in the body's x-y plane
(m a_x, m a_y — the thrust model never enters it) and gives the airflow in that plane.

The vertical model reads one of two axes (:data:`~windd.core.modes.VerticalAxis`):

* ``ned`` (the paper's): the NED vertical force f_z → the NED vertical airflow A_r,z;
* ``body``: the force along the body's z axis, f_bz = m a_z + u_f, → the airflow along it,
  r_z · A_r. A rotor's thrust answers the airflow along its axis, A_z cos(tilt) +
  A_h · z_b,h: in a banked turn in wind the airflow across the tilted disc changes the
  thrust, which the ``ned`` model reads as a vertical wind (+0.5–0.6 m/s per m/s of that
  cross-flow in a simulated circle); along the body axis it is the airflow the model was
  calibrated on.

The observer low-passes every channel with its axis's α = δt k / m (first order, the
observer of :mod:`windd.core.observer`), so the map sees F(f_b) and calibrates against
F(Rᵀ A_r). Lag matching in this frame: with r_x, r_y, r_z the rows of Rᵀ,

    F(r_i · A_r) = F(r_i) · w − F(r_i · v)   for a constant wind w,

so the wind follows exactly — whatever the vehicle's rotation — from the 3 × 3 system

    [F r_x; F r_y; e₃ or F r_z] w = (a_x + F(r_x · v), a_y + F(r_y · v), a_z + F v_z or F(r_z · v))

with (a_x, a_y) the map's body-plane airflow and a_z the vertical model's airflow. Its
determinant is ≈ cos(tilt) (``ned``) or ≈ 1 (``body``); beyond :data:`MAX_TILT_DEG` of tilt
(the body plane's 2 × 2 determinant) the tick is not estimated.

Raw channels per tick (``CHANNELS``, 20 columns): f_bx, f_by (N); f_nz, the NED vertical
external force (R (m a_b + u_f e₃))_z (N); r_x (3), r_y (3); v_bx, v_by = (Rᵀ v)_x,y (m/s);
v_z (m/s, NED); n = −a_z / g₀, the load factor (1 in level hover); v_n, v_e (m/s, NED: the
filtered velocity that turns the wind back into the relative airflow); f_bz = m a_z + u_f
(N); r_z (3); v_bz = (Rᵀ v)_z (m/s).
"""

from __future__ import annotations

import math

import numpy as np

from windd.core.observer import G0

CHANNELS = ("f_bx", "f_by", "f_nz", "rxx", "rxy", "rxz", "ryx", "ryy", "ryz", "v_bx", "v_by",
            "v_z", "load", "v_n", "v_e", "f_bz", "rzx", "rzy", "rzz", "v_bz")
_AXIS = (0, 1, 2, 0, 0, 0, 1, 1, 1, 0, 1, 2, 2, 0, 1, 2, 2, 2, 2, 2)
"""Observer axis (x, y, z gain) of each channel."""
F_BZ = 15
"""Index of f_bz, the force along the body's z axis: the ``body`` vertical model's input."""
MAX_TILT_DEG = 60.0
"""Largest tilt (deg) at which the body-frame triangle is solved (its determinant ≈ cos)."""
_DET_MIN = math.cos(math.radians(MAX_TILT_DEG))


def channel_alphas(alpha: tuple[float, float, float]) -> tuple[float, ...]:
    """Per-channel α from the observer's per-axis α (x, y, z)."""
    return tuple(alpha[k] for k in _AXIS)


def raw_channels1(dcm: tuple, accel_b: tuple, thrust_n: float, vel_n: tuple, mass_kg: float
                  ) -> tuple[float, ...]:
    """The 20 raw channels (module doc) of one tick; ``dcm`` rows of R (B→I)."""
    bx, by, bz = mass_kg * accel_b[0], mass_kg * accel_b[1], mass_kg * accel_b[2] + thrust_n
    r0, r1, r2 = dcm
    vn, ve, vd = vel_n
    return (bx, by, r2[0] * bx + r2[1] * by + r2[2] * bz,
            r0[0], r1[0], r2[0], r0[1], r1[1], r2[1],
            r0[0] * vn + r1[0] * ve + r2[0] * vd, r0[1] * vn + r1[1] * ve + r2[1] * vd,
            vd, -accel_b[2] / G0, vn, ve,
            bz, r0[2], r1[2], r2[2], r0[2] * vn + r1[2] * ve + r2[2] * vd)


def raw_channels(dcm: np.ndarray, accel_b: np.ndarray, thrust_n: np.ndarray,
                 vel_n: np.ndarray, mass_kg: float) -> np.ndarray:
    """Vectorised :func:`raw_channels1`: (N, 3, 3), (N, 3), (N,), (N, 3) → (N, 20)."""
    body = mass_kg * np.asarray(accel_b, float)
    body[:, 2] += thrust_n
    out = np.empty((len(dcm), len(CHANNELS)))
    out[:, 0:2] = body[:, :2]
    out[:, 2] = np.einsum("nj,nj->n", dcm[:, 2, :], body)
    out[:, 3:6] = dcm[:, :, 0]
    out[:, 6:9] = dcm[:, :, 1]
    v = np.asarray(vel_n, float)
    out[:, 9] = np.einsum("nj,nj->n", dcm[:, :, 0], v)
    out[:, 10] = np.einsum("nj,nj->n", dcm[:, :, 1], v)
    out[:, 11] = v[:, 2]
    out[:, 12] = -np.asarray(accel_b, float)[:, 2] / G0
    out[:, 13:15] = v[:, :2]
    out[:, 15] = body[:, 2]
    out[:, 16:19] = dcm[:, :, 2]
    out[:, 19] = np.einsum("nj,nj->n", dcm[:, :, 2], v)
    return out


def airflow_channels(dcm: np.ndarray, ar_n: np.ndarray, body_z: bool = False) -> np.ndarray:
    """Raw calibration targets (N, 3): (r_x · A_r, r_y · A_r, A_r,z), or r_z · A_r last with
    ``body_z``, for true relative air velocities ``ar_n`` (N, 3) NED m/s; low-passed like
    the channels they match."""
    ar = np.asarray(ar_n, float)
    z = np.einsum("nj,nj->n", dcm[:, :, 2], ar) if body_z else ar[:, 2]
    return np.column_stack([np.einsum("nj,nj->n", dcm[:, :, 0], ar),
                            np.einsum("nj,nj->n", dcm[:, :, 1], ar), z])


def solve_wind1(ch: tuple[float, ...] | list[float], a_x: float, a_y: float, a_z: float,
                lag_matched: bool = True, body_z: bool = False
                ) -> tuple[float, float, float] | None:
    """The wind (NED, m/s) from filtered channels ``ch`` and the maps' airflow (``a_z``
    along the body's z axis with ``body_z``, else NED); with ``lag_matched`` False the
    relative air velocity A_r (NED) instead, from the unfiltered rows of the same tick
    (``ch`` then raw). None beyond :data:`MAX_TILT_DEG`."""
    p0, p1, p2, q0, q1, q2 = ch[3], ch[4], ch[5], ch[6], ch[7], ch[8]
    det = p0 * q1 - p1 * q0
    if not abs(det) >= _DET_MIN:
        return None
    if body_z:
        if lag_matched:
            bx, by, bz = a_x + ch[9], a_y + ch[10], a_z + ch[19]
        else:
            bx, by, bz = a_x, a_y, a_z
        z0, z1, z2 = ch[16], ch[17], ch[18]
        # Cramer: the inverse of the rows (P; Q; Z) is (Q×Z, Z×P, P×Q) / P·(Q×Z)
        c0, c1, c2 = q1 * z2 - q2 * z1, q2 * z0 - q0 * z2, q0 * z1 - q1 * z0
        d0, d1, d2 = z1 * p2 - z2 * p1, z2 * p0 - z0 * p2, z0 * p1 - z1 * p0
        e0, e1, e2 = p1 * q2 - p2 * q1, p2 * q0 - p0 * q2, det
        det3 = p0 * c0 + p1 * c1 + p2 * c2
        if not abs(det3) >= _DET_MIN:
            return None
        return ((bx * c0 + by * d0 + bz * e0) / det3, (bx * c1 + by * d1 + bz * e1) / det3,
                (bx * c2 + by * d2 + bz * e2) / det3)
    if lag_matched:
        bx, by, bz = a_x + ch[9], a_y + ch[10], a_z + ch[11]
    else:
        bx, by, bz = a_x, a_y, a_z
    bx -= p2 * bz
    by -= q2 * bz
    return ((q1 * bx - p1 * by) / det, (p0 * by - q0 * bx) / det, bz)


def solve_wind(ch: np.ndarray, a: np.ndarray, lag_matched: bool = True, body_z: bool = False
               ) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`solve_wind1`: channels (N, 20), airflow (N, 3) → (N, 3) and (N,)
    bool (solved: within :data:`MAX_TILT_DEG`; NaN rows elsewhere)."""
    p, q = ch[:, 3:6], ch[:, 6:9]
    det = p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]
    ok = np.abs(det) >= _DET_MIN
    if body_z:
        z = ch[:, 16:19]
        b = np.asarray(a, float) + (ch[:, [9, 10, 19]] if lag_matched else 0.0)
        c, d, e = np.cross(q, z), np.cross(z, p), np.cross(p, q)
        det3 = np.einsum("nj,nj->n", p, c)
        ok &= np.abs(det3) >= _DET_MIN
        with np.errstate(all="ignore"):
            out = (b[:, 0:1] * c + b[:, 1:2] * d + b[:, 2:3] * e) / det3[:, None]
        out[~ok] = np.nan
        return out, ok
    b = np.asarray(a, float) + (ch[:, 9:12] if lag_matched else 0.0)
    bx = b[:, 0] - p[:, 2] * b[:, 2]
    by = b[:, 1] - q[:, 2] * b[:, 2]
    with np.errstate(all="ignore"):
        out = np.column_stack([(q[:, 1] * bx - p[:, 1] * by) / det,
                               (p[:, 0] * by - q[:, 0] * bx) / det, b[:, 2]])
    out[~ok] = np.nan
    return out, ok
