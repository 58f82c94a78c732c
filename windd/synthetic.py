"""Noise-free synthetic flights from the rigid-body equation itself (tests, benchmarks).

Given the wind, the vehicle's velocity history and yaw, this inverts
m p̈ = −u_f z_B + m g0 e3 + f_e for the attitude and thrust that fly it, with a known
airframe drag law f_e = D(A_r), and reports the telemetry an autopilot would: attitude
quaternion, IMU specific force, NED velocity and per-rotor RPM on the paper's thrust curve.
It is deliberately *not* the simulator (windd.sim): no noise, no lag, no unmodelled physics.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from windd.core.estimator import EstimatorParams
from windd.core.observer import G0
from windd.core.telemetry import SampleBatch
from windd.core.thrust import RpmThrust
from windd.core.wind_model import CalibrationTable

MASS = 6.5
THRUST = RpmThrust((0.01315, 11.34, 207.0), 1.0 / 1.047e-4)
DT = 0.02


def drag(ar_n: np.ndarray, yaw: np.ndarray | None = None, side: float = 0.0) -> np.ndarray:
    """External aero force (N, NED) for relative air velocity (N, 3): quadratic + linear
    along A_r horizontally, with a fore/aft asymmetry in the heading frame; linear in z.
    ``side`` adds a side force ∝ sin 4β (β = flow angle to the nose), which turns the force
    away from A_r as arms do — the direction bias the vector form learns."""
    ar_n = np.atleast_2d(ar_n)
    h = ar_n[:, :2]
    sp = np.linalg.norm(h, axis=1, keepdims=True)
    f_h = (0.12 * sp + 0.35) * h
    if yaw is not None:
        c, s = np.cos(yaw), np.sin(yaw)
        along = c * h[:, 0] + s * h[:, 1]  # airflow along the nose
        k = 1.0 + 0.15 * np.tanh(along)     # more drag with air from the front
        f_h = f_h * k[:, None]
        if side:
            beta = np.arctan2(-s * h[:, 0] + c * h[:, 1], along)
            perp = np.c_[-f_h[:, 1], f_h[:, 0]]
            f_h = f_h + side * np.sin(4 * beta)[:, None] * perp
    return np.c_[f_h, 1.8 * ar_n[:, 2]]


def rpm_for_thrust(per_rotor_n: np.ndarray) -> np.ndarray:
    """Invert the quadratic thrust curve: RPM giving ``per_rotor_n`` (N)."""
    c0, c1, c2 = THRUST.coefficients_n
    omega = (-c1 + np.sqrt(c1 * c1 - 4 * c2 * (c0 - per_rotor_n))) / (2 * c2)
    return omega * THRUST.rpm_max


BODY_DRAG_ITERATIONS = 12
"""Fixed-point steps of a ``body_drag`` flight's attitude (the drag turns with the attitude
it tilts; each step shrinks the attitude's change ~20-fold)."""


def _axes(t_vec: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Body axes (N, 3, 3; columns x_B, y_B, z_B in NED) with z_B along ``t_vec`` (N, 3)
    and x_B from the yaw (N,) rad, projected orthogonal to z_B."""
    z_b = t_vec / np.linalg.norm(t_vec, axis=1)[:, None]
    heading = np.c_[np.cos(yaw), np.sin(yaw), np.zeros(len(yaw))]
    y_b = np.cross(z_b, heading)
    y_b /= np.linalg.norm(y_b, axis=1, keepdims=True)
    return np.stack([np.cross(y_b, z_b), y_b, z_b], axis=2)


def body_frame_drag(ar_n: np.ndarray, dcm: np.ndarray) -> np.ndarray:
    """External aero force (N, 3; NED) of an airframe whose drag is a body-frame law: in the
    rotor plane (0.12 |A_xy| + 0.35) A_xy of the in-plane airflow, along z_B 1.8 N per m/s
    of the airflow along it (a rotor's thrust answering its axial inflow); ``dcm`` (N, 3, 3)
    the body axes as columns."""
    a_b = np.einsum("nji,nj->ni", dcm, ar_n)
    sp = np.linalg.norm(a_b[:, :2], axis=1, keepdims=True)
    f_b = np.c_[(0.12 * sp + 0.35) * a_b[:, :2], 1.8 * a_b[:, 2]]
    return np.einsum("nij,nj->ni", dcm, f_b)


def flight(vel_n: np.ndarray, yaw: np.ndarray, wind_n: np.ndarray, t0_us: int = 10_000_000,
           body_drag: bool = False) -> tuple[SampleBatch, np.ndarray]:
    """Samples at 50 Hz of a vehicle flying ``vel_n`` (N, 3) with ``yaw`` (N,) in ``wind_n``
    (N, 3) or (3,); returns the batch and the true external force (N, 3). The drag law is
    :func:`drag` (NED), or with ``body_drag`` :func:`body_frame_drag`."""
    n = len(vel_n)
    wind = np.broadcast_to(wind_n, (n, 3))
    ar = wind - vel_n
    acc = np.gradient(vel_n, DT, axis=0) if n > 2 else np.zeros((n, 3))
    lift = MASS * G0 * np.array([0, 0, 1.0]) - MASS * acc
    f_e = drag(ar, yaw)
    t_vec = lift + f_e    # u_f z_B
    if body_drag:
        for _ in range(BODY_DRAG_ITERATIONS):
            f_e = body_frame_drag(ar, _axes(t_vec, yaw))
            t_vec = lift + f_e
    u_f = np.linalg.norm(t_vec, axis=1)
    dcm = _axes(t_vec, yaw)  # columns = body axes in NED
    quat_xyzw = Rotation.from_matrix(dcm).as_quat()
    q = np.c_[quat_xyzw[:, 3], quat_xyzw[:, :3]]
    accel_b = np.einsum("nji,nj->ni", dcm, acc - G0 * np.array([0, 0, 1.0]))
    rpm = np.repeat(rpm_for_thrust(u_f / 4)[:, None], 4, axis=1)
    t = t0_us + np.arange(n, dtype=np.int64) * int(DT * 1e6)
    return SampleBatch(t, q, accel_b, vel_n.astype(float), rpm, np.zeros(n, np.int64)), f_e


def params(**kw: object) -> EstimatorParams:
    """Estimator parameters matching the synthetic airframe."""
    base = dict(mass_kg=MASS, gains_kg_s=(13.0, 13.0, 13.0), thrust=THRUST, dt_s=DT)
    base.update(kw)
    return EstimatorParams(**base)  # type: ignore[arg-type]


def tunnel_table(speeds: tuple[float, ...] = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10),
                 yaw_step_deg: float = 15.0, vz: tuple[float, ...] = (-4, -2, 2, 4),
                 noise: float = 0.0, seed: int = 0, side: float = 0.0) -> CalibrationTable:
    """Steady-state calibration points: hover at every yaw in horizontal tunnel winds, and
    climbs/descents in still air, as observer forces in C and targets A_r in C."""
    rng = np.random.default_rng(seed)
    f, a = [], []
    for sp in speeds:
        for yaw_deg in np.arange(0, 360, yaw_step_deg):
            yaw = np.radians(yaw_deg)
            ar_n = np.array([[sp, 0.0, 0.0]])          # tunnel blows towards north
            fn = drag(ar_n, np.array([yaw]), side)[0]
            c, s = np.cos(yaw), np.sin(yaw)
            f.append([c * fn[0] + s * fn[1], -s * fn[0] + c * fn[1], fn[2]])
            a.append([c * sp, -s * sp, 0.0])
    for w in vz:
        ar = np.array([[0.0, 0.0, -w]])                # climbing at w: air comes down
        fn = drag(ar, np.array([0.0]))[0]
        for _ in range(6):
            f.append(list(fn))
            a.append(list(ar[0]))
    f_arr = np.array(f) + rng.normal(scale=noise, size=(len(f), 3))
    return CalibrationTable(f_arr, np.array(a))
