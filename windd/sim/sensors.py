"""Sensors as an autopilot reports them (levels in :class:`~windd.sim.airframes.SensorSpec`).

* IMU (HIGHRES_IMU): true specific force at the CoG, body FRD, through the autopilot's
  accelerometer low-pass (updated every physics step), plus white noise, vibration noise
  ∝ (mean rotor speed / hover speed)², a constant bias and a bias random walk; gyro with
  noise and bias.
* ATTITUDE: the true attitude rotated by a slowly varying estimator error (tilt about the
  NED north/east axes, heading about down): R_est = R_err R_true; the tilt part includes
  the share of the accelerometer's horizontal offset an EKF takes as tilt (SensorSpec).
* LOCAL_POSITION_NED: position and velocity through first-order lags (the EKF's), a slow
  Gauss-Markov error and white noise.
* ESC telemetry: RPM sampled at the ESC's own update rate, with noise, quantised to the
  ESC's resolution (eRPM/100 steps over the pole pairs), held between updates; battery
  voltage and per-ESC current from a simple power model.

Slow error processes are precomputed on a 10 Hz grid from the flight's "sensors" random
stream (:class:`~windd.sim.seeding.FlightKey`), so they do not depend on how often readings
are taken; white noise is drawn per reading. The IMU unit's fixed offset
(``accel_bias_unit``) is the airframe's and the same on every flight; everything else is
drawn per flight.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from windd.core.frames import euler_to_quat
from windd.sim.airframes import G0, RHO_AIR, Airframe
from windd.sim.dynamics import QuadDynamics


@dataclass(frozen=True)
class ImuReading:
    """``accel_b`` (3,) FRD specific force m/s²; ``gyro_b`` (3,) rad/s; °C; µs."""

    time_us: int
    accel_b: np.ndarray
    gyro_b: np.ndarray
    temperature_c: float


@dataclass(frozen=True)
class AttitudeReading:
    """Estimated attitude: Euler roll, pitch, yaw (rad, ZYX), body ``rates`` (3,) rad/s,
    ``q`` (w, x, y, z) body→NED."""

    time_us: int
    roll: float
    pitch: float
    yaw: float
    rates: np.ndarray
    q: tuple[float, float, float, float]


@dataclass(frozen=True)
class PositionReading:
    """Estimated ``pos_n`` (3,) NED m and ``vel_n`` (3,) NED m/s."""

    time_us: int
    pos_n: np.ndarray
    vel_n: np.ndarray


@dataclass(frozen=True)
class EscReading:
    """Per-ESC arrays (n_rotors,): ``rpm`` (integer-valued), ``voltage_v``, ``current_a``,
    ``temperature_c``. ``time_us``: when the ESC last updated; ``count``: update counter."""

    time_us: int
    rpm: np.ndarray
    voltage_v: np.ndarray
    current_a: np.ndarray
    temperature_c: np.ndarray
    count: int


class _Normals:
    """Standard normal draws served from pre-drawn blocks (per-call numpy overhead is
    ~1 µs; the sensors draw a few numbers hundreds of times per simulated second)."""

    def __init__(self, rng: np.random.Generator, block: int = 8192) -> None:
        self.rng, self.block = rng, block
        self.buf: list[float] = []
        self.i = 0

    def take(self, n: int) -> list[float]:
        if self.i + n > len(self.buf):
            self.buf = self.rng.standard_normal(self.block).tolist()
            self.i = 0
        i = self.i
        self.i = i + n
        return self.buf[i:i + n]


def _yaw_of_quat(qw: float, qx: float, qy: float, qz: float) -> float:
    """Z-Y-X yaw (rad) of a body→NED quaternion."""
    return math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))


def _gauss_markov(n: int, dt: float, sigma: float, tau: float,
                  rng: np.random.Generator) -> np.ndarray:
    a = math.exp(-dt / tau)
    x0 = rng.standard_normal() * sigma
    e = rng.standard_normal(n) * sigma * math.sqrt(1 - a * a)
    y, _ = signal.lfilter([1.0], [1.0, -a], e, zi=[a * x0])
    return y


class SensorSuite:
    """The autopilot's view of ``dyn``. :meth:`update` once per physics step; readings
    on demand at scenario time ``t`` s."""

    GRID_DT = 0.1

    def __init__(self, af: Airframe, dyn: QuadDynamics, duration_s: float,
                 seed: np.random.SeedSequence) -> None:
        """``seed``: the flight's "sensors" stream (FlightKey.sequence("sensors"))."""
        self.af, self.spec, self.dyn = af, af.sensors, dyn
        sp = self.spec
        # children as ``seed.spawn(5)`` would give, without mutating the caller's sequence
        slow, self.rng_imu, self.rng_att, self.rng_pos, self.rng_esc = (
            np.random.default_rng(np.random.SeedSequence(seed.entropy,
                                                         spawn_key=(*seed.spawn_key, i)))
            for i in range(5))
        n = math.ceil((duration_s + 30.0) / self.GRID_DT) + 2
        self.n_grid = n
        d2r = math.pi / 180
        tilt = [slow.standard_normal() * sp.tilt_err_const_deg * d2r
                + _gauss_markov(n, self.GRID_DT, sp.tilt_err_gm_deg[k] * d2r,
                                sp.tilt_err_tau_s, slow) for k in range(2)]
        yaw = (slow.standard_normal() * sp.yaw_err_const_deg * d2r
               + _gauss_markov(n, self.GRID_DT, sp.yaw_err_gm_deg * d2r, sp.yaw_err_tau_s,
                               slow))
        bias = [sp.accel_bias_unit[k] + slow.standard_normal() * sp.accel_bias
                + _gauss_markov(n, self.GRID_DT, sp.accel_bias_gm, sp.accel_bias_tau_s, slow)
                for k in range(3)]
        vel = [_gauss_markov(n, self.GRID_DT, sp.vel_gm, sp.vel_gm_tau_s, slow)
               for _ in range(3)]
        pos = [_gauss_markov(n, self.GRID_DT, sp.pos_gm * (0.4 if k == 2 else 1.0),
                             sp.pos_gm_tau_s, slow) for k in range(3)]
        self.gyro_bias = (slow.standard_normal(3) * sp.gyro_bias).tolist()
        self.slow = np.stack([*tilt, yaw, *bias, *vel, *pos], axis=1)  # (n, 12)
        self._slow_l = self.slow.tolist()
        self.n_imu = _Normals(self.rng_imu)
        self.n_att = _Normals(self.rng_att)
        self.n_pos = _Normals(self.rng_pos)
        self.n_esc = _Normals(self.rng_esc, 2048)
        self._accel_white = sp.accel_white
        self._accel_vib = sp.accel_vib
        dt = dyn.dt
        self.a_acc = 1.0 - math.exp(-2 * math.pi * sp.accel_lpf_hz * dt)
        self.a_vel = 1.0 - math.exp(-dt / sp.vel_lag_s)
        self.a_pos = 1.0 - math.exp(-dt / sp.pos_lag_s)
        self.acc_f = list(dyn.spec_force_b)
        self.vel_f = [dyn.vn, dyn.ve, dyn.vd]
        self.pos_f = [dyn.pn, dyn.pe, dyn.pd]
        self.omega_hover = af.nominal_omega(af.mass_kg * G0 / af.n_rotors)
        self._esc_k = -1
        self._esc: EscReading | None = None
        self._esc_count = 0
        self._used_ah = 0.0
        self._last_esc_t = 0.0
        self.capacity_ah = 11.87 if af.battery_cells >= 12 else 5.0
        self._tilt_b: list[float] | None = None  # tilt taken from the accel offset (rad)
        self._tilt_b_t = 0.0

    def update(self) -> None:
        """Per-physics-step filter states (accelerometer LPF, estimator lags)."""
        d = self.dyn
        a = self.a_acc
        af_ = self.acc_f
        sx, sy, sz = d.spec_force_b
        af_[0] += (sx - af_[0]) * a
        af_[1] += (sy - af_[1]) * a
        af_[2] += (sz - af_[2]) * a
        a = self.a_vel
        vf = self.vel_f
        vf[0] += (d.vn - vf[0]) * a
        vf[1] += (d.ve - vf[1]) * a
        vf[2] += (d.vd - vf[2]) * a
        a = self.a_pos
        pf = self.pos_f
        pf[0] += (d.pn - pf[0]) * a
        pf[1] += (d.pe - pf[1]) * a
        pf[2] += (d.pd - pf[2]) * a

    def slow_at(self, t: float, lo: int = 0, hi: int = 12) -> list[float]:
        """Slow error states ``lo:hi`` at ``t`` s of (tilt_n, tilt_e, yaw, bias x/y/z,
        vel n/e/d, pos n/e/d) — rad, m/s², m/s, m — linearly interpolated."""
        x = t / self.GRID_DT
        i = min(max(int(x), 0), self.n_grid - 2)
        f = x - i
        a, b = self._slow_l[i], self._slow_l[i + 1]
        return [a[k] + f * (b[k] - a[k]) for k in range(lo, hi)]

    def imu(self, time_us: int, t: float) -> ImuReading:
        sp, d = self.spec, self.dyn
        b = self.slow_at(t, 3, 6)
        om = sum(d.omega) / len(d.omega) / self.omega_hover
        vib = om * om
        wh, vb = self._accel_white, self._accel_vib
        n = self.n_imu.take(6)
        af_ = self.acc_f
        acc = np.array([af_[k] + b[k] + n[k] * math.hypot(wh[k], vb[k] * vib)
                        for k in range(3)])
        gs = sp.gyro_white * (0.5 + 0.5 * vib)
        gb = self.gyro_bias
        gyro = np.array([d.wx + gb[0] + n[3] * gs, d.wy + gb[1] + n[4] * gs,
                         d.wz + gb[2] + n[5] * gs])
        temp = sp.imu_temp_c + 0.5 * math.sin(t / 300.0)
        return ImuReading(time_us, acc, gyro, temp)

    def _tilt_from_bias(self, t: float) -> list[float]:
        """The estimator's tilt error (about north, east; rad) from the accelerometer's
        horizontal offset: θ × (0, 0, g) = κ b_NED, i.e. θ_N = −κ b_E/g, θ_E = κ b_N/g
        (a forward offset reads as nose-up), followed with τ ``tilt_from_accel_tau_s``."""
        sp, d = self.spec, self.dyn
        bx, by = self.slow_at(t, 3, 5)
        yaw = _yaw_of_quat(d.qw, d.qx, d.qy, d.qz)
        c, s = math.cos(yaw), math.sin(yaw)
        k = sp.tilt_from_accel_bias / G0
        target = [-k * (s * bx + c * by), k * (c * bx - s * by)]
        if self._tilt_b is None:  # aligned at power-on
            self._tilt_b = target
        else:
            a = 1.0 - math.exp(-max(t - self._tilt_b_t, 0.0) / sp.tilt_from_accel_tau_s)
            self._tilt_b = [x + a * (y - x) for x, y in zip(self._tilt_b, target, strict=True)]
        self._tilt_b_t = t
        return self._tilt_b

    def attitude(self, time_us: int, t: float) -> AttitudeReading:
        d = self.dyn
        s = self.slow_at(t, 0, 3)
        if self.spec.tilt_from_accel_bias:
            tb = self._tilt_from_bias(t)
            s = [s[0] + tb[0], s[1] + tb[1], s[2]]
        ew, ex, ey, ez = euler_to_quat(s[0], s[1], s[2])
        tw, tx, ty, tz = d.qw, d.qx, d.qy, d.qz
        # q_est = q_err ⊗ q_true (error applied in NED)
        qw = ew * tw - ex * tx - ey * ty - ez * tz
        qx = ew * tx + ex * tw + ey * tz - ez * ty
        qy = ew * ty - ex * tz + ey * tw + ez * tx
        qz = ew * tz + ex * ty - ey * tx + ez * tw
        if qw < 0:
            qw, qx, qy, qz = -qw, -qx, -qy, -qz
        roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (qw * qy - qz * qx))))
        yaw = _yaw_of_quat(qw, qx, qy, qz)
        n = self.n_att.take(3)
        gs = self.spec.gyro_white * 0.3
        gb = self.gyro_bias
        rates = np.array([d.wx + gb[0] + n[0] * gs, d.wy + gb[1] + n[1] * gs,
                          d.wz + gb[2] + n[2] * gs])
        return AttitudeReading(time_us, roll, pitch, yaw, rates, (qw, qx, qy, qz))

    def local_position(self, time_us: int, t: float) -> PositionReading:
        sp = self.spec
        s = self.slow_at(t, 6, 12)
        r = self.n_pos.take(6)
        pw, vw = sp.pos_white, sp.vel_white
        pf, vf = self.pos_f, self.vel_f
        pos = np.array([pf[k] + s[3 + k] + r[k] * pw[k] for k in range(3)])
        vel = np.array([vf[k] + s[k] + r[3 + k] * vw[k] for k in range(3)])
        return PositionReading(time_us, pos, vel)

    def esc(self, time_us: int, t: float) -> EscReading:
        """ESC telemetry as of the ESC's latest update (held between updates)."""
        sp, af, d = self.spec, self.af, self.dyn
        k = int(t * sp.esc_rate_hz)
        if k != self._esc_k or self._esc is None:
            self._esc_k = k
            self._esc_count += 1
            n = af.n_rotors
            q, rmax = sp.rpm_quantum, af.rpm_max
            z = self.n_esc.take(2 * n)
            rpm = np.array([float(round(round((o * rmax + z[i] * sp.rpm_white) / q) * q))
                            for i, o in enumerate(d.omega)])
            k_p = 1.0 / (math.sqrt(2 * RHO_AIR * af.disk_area_m2) * 0.62)
            power = [max(t, 0.0) ** 1.5 * k_p for t in d.thrust_i]
            dt = max(t - self._last_esc_t, 0.0)
            self._last_esc_t = t
            cells = af.battery_cells
            v_oc = cells * (4.15 - 0.45 * min(self._used_ah / self.capacity_ah, 1.0))
            i_tot = sum(power) / v_oc
            volt = v_oc - 0.004 * cells * i_tot
            self._used_ah += i_tot * dt / 3600.0
            cur = [p / volt for p in power]
            heat = 3.0 * min(t / 600.0, 1.0)
            t_upd = time_us - round((t - k / sp.esc_rate_hz) * 1e6)
            self._esc = EscReading(
                t_upd, rpm, np.array([volt + 0.05 * z[n + i] for i in range(n)]),
                np.array(cur), np.array([30.0 + 0.15 * c + heat for c in cur]),
                self._esc_count)
        return self._esc
