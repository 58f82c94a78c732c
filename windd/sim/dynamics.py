"""6-DoF rigid-body multirotor with first-order motor lag, integrated at a fixed step.

State (NED / FRD, SI): position ``p``, ground velocity ``v``, attitude quaternion ``q``
(w, x, y, z) body→NED, body rates ``w`` (rad/s), normalised rotor speeds ``omega``
(Ω = RPM / rpm_max). Translational dynamics m p̈ = R (F_thrust + F_aero) + m g₀ e₃ with the
thrust (0, 0, −ΣT) in body; rotational J ẇ = M − w × J w. Semi-implicit Euler (velocity
first, then position; rates first, then attitude) with quaternion renormalisation.

Descending through its own wake (axial inflow from below at 0.4–1.6 × the hover induced
velocity v_h) a rotor's thrust fluctuates (vortex-ring onset): the collective thrust is
multiplied by 1 + σ_vrs·g(v)·n(t), g a bump centred at v = v_h, n(t) unit band-limited
(~2 Hz) noise precomputed from the flight's "dynamics" random stream (so it does not
depend on sensor reads).

Everything per step is plain Python floats: at 400 Hz a 2-hour scenario is 2.9 M steps.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from windd.sim.aero import AeroModel
from windd.sim.airframes import G0, Airframe
from windd.sim.wind_field import WindField


class QuadDynamics:
    """Rigid body + rotors + aerodynamics + wind; :meth:`step` advances by ``dt`` s."""

    VRS_SIGMA = 0.02
    VRS_GRID_HZ = 50.0

    def __init__(self, af: Airframe, wind: WindField, dt: float,
                 p0: tuple[float, float, float], yaw0: float,
                 seed: np.random.SeedSequence | None = None, duration_s: float = 0.0) -> None:
        """``seed``: the flight's "dynamics" stream (FlightKey.sequence); None = a fixed
        stream, for a body flown on its own."""
        self.af = af
        rng = np.random.default_rng(seed if seed is not None
                                    else np.random.SeedSequence([0, 0x7B5]))
        n = int((duration_s + 30.0) * self.VRS_GRID_HZ) + 2
        a = math.exp(-2 * math.pi * 2.0 / self.VRS_GRID_HZ)
        noise = signal.lfilter([math.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal(n))
        self._vrs = (noise * self.VRS_SIGMA).tolist()
        self._n_vrs = n
        self.aero = AeroModel(af)
        self.wind = wind
        self.dt = dt
        self.m = af.mass_kg
        self.jx, self.jy, self.jz = af.inertia
        self.n = af.n_rotors
        self.rx = [xy[0] for xy in af.rotor_xy]
        self.ry = [xy[1] for xy in af.rotor_xy]
        self.spin_kq = [s * af.yaw_moment_m for s in af.spin]
        c0, c1, c2 = af.thrust_nominal
        self.tc0 = [af.thrust_scale[i] * c0 for i in range(self.n)]
        self.tc1 = [af.thrust_scale[i] * c1 for i in range(self.n)]
        self.tc2 = [af.thrust_scale[i] * c2 * (1 + af.thrust_quad_skew[i])
                    for i in range(self.n)]
        self.motor_a = 1.0 - math.exp(-dt / af.motor_tau_s)
        self.pn, self.pe, self.pd = p0
        self.vn = self.ve = self.vd = 0.0
        self.qw, self.qx, self.qy, self.qz = math.cos(yaw0 / 2), 0.0, 0.0, math.sin(yaw0 / 2)
        self.wx = self.wy = self.wz = 0.0
        # trim: each rotor at the speed that carries its share of the weight
        t_hover = self.m * G0 / self.n
        self.omega = [self._true_omega(i, t_hover) for i in range(self.n)]
        self.omega_cmd = list(self.omega)
        self.t = 0.0
        self.k = 0
        self._update_dcm()
        # outputs of the last step (body FRD unless noted)
        self.f_aero_b = (0.0, 0.0, 0.0)
        self.thrust_i = [t_hover] * self.n
        self.thrust_sum = t_hover * self.n
        self.spec_force_b = (0.0, 0.0, -G0)
        self.acc_n = (0.0, 0.0, 0.0)
        self.wind_n = (0.0, 0.0, 0.0)

    def _true_omega(self, i: int, thrust: float) -> float:
        a, b, c = self.tc2[i], self.tc1[i], self.tc0[i] - thrust
        return (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)

    def _update_dcm(self) -> None:
        w, x, y, z = self.qw, self.qx, self.qy, self.qz
        self.r = (
            1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y),
        )

    def step(self) -> None:
        """Advance one physics step with the current ``omega_cmd``."""
        dt = self.dt
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = self.r
        pn, pe, pd = self.pn, self.pe, self.pd
        vn, ve, vd = self.vn, self.ve, self.vd
        wx, wy, wz = self.wx, self.wy, self.wz
        wn_, we_, wd_ = self.wind.at(self.t, pn, pe, pd)
        self.wind_n = (wn_, we_, wd_)
        an, ae, ad = wn_ - vn, we_ - ve, wd_ - vd
        # relative air velocity in body: Rᵀ a
        bx = r00 * an + r10 * ae + r20 * ad
        by = r01 * an + r11 * ae + r21 * ad
        bz = r02 * an + r12 * ae + r22 * ad
        aero = self.aero
        edge = aero.edgewise_factor(bx, by)
        vh = aero.v_h
        if bz < -0.4 * vh:  # descending into the wake: vortex-ring unsteadiness
            x = (bz + vh) / (0.35 * vh)
            i = int(self.t * self.VRS_GRID_HZ)
            if i < self._n_vrs:
                edge *= 1.0 + math.exp(-x * x) * self._vrs[i]
        # motors and thrust
        ma = self.motor_a
        om = self.omega
        cmd = self.omega_cmd
        rx, ry = self.rx, self.ry
        tc0, tc1, tc2 = self.tc0, self.tc1, self.tc2
        thr = self.thrust_i
        tsum = mx = my = mz = 0.0
        skq = self.spin_kq
        kax = aero.k_ax / aero.v_h
        for i in range(self.n):
            o = om[i] + (cmd[i] - om[i]) * ma
            om[i] = o
            # axial inflow at the rotor: body-z air velocity minus (w × r)_z
            vax = bz - (wx * ry[i] - wy * rx[i])
            fax = 1.0 - kax * vax  # aero.axial_factor, inlined
            if fax < 0.5:
                fax = 0.5
            elif fax > 1.4:
                fax = 1.4
            ti = (tc0[i] + o * (tc1[i] + o * tc2[i])) * edge * fax
            thr[i] = ti
            tsum += ti
            mx -= ry[i] * ti
            my += rx[i] * ti
            mz += skq[i] * ti
        fx, fy, fz, amx, amy, amz = aero.forces(bx, by, bz, tsum)
        self.f_aero_b = (fx, fy, fz)
        self.thrust_sum = tsum
        m = self.m
        sx, sy, sz = fx / m, fy / m, (fz - tsum) / m
        self.spec_force_b = (sx, sy, sz)
        accn = r00 * sx + r01 * sy + r02 * sz
        acce = r10 * sx + r11 * sy + r12 * sz
        accd = r20 * sx + r21 * sy + r22 * sz + G0
        self.acc_n = (accn, acce, accd)
        vn += accn * dt
        ve += acce * dt
        vd += accd * dt
        self.vn, self.ve, self.vd = vn, ve, vd
        self.pn, self.pe, self.pd = pn + vn * dt, pe + ve * dt, pd + vd * dt
        jx, jy, jz = self.jx, self.jy, self.jz
        mx += amx
        my += amy
        mz += amz
        wx += (mx - (jz - jy) * wy * wz) / jx * dt
        wy += (my - (jx - jz) * wz * wx) / jy * dt
        wz += (mz - (jy - jx) * wx * wy) / jz * dt
        self.wx, self.wy, self.wz = wx, wy, wz
        qw, qx, qy, qz = self.qw, self.qx, self.qy, self.qz
        h = 0.5 * dt
        nw = qw + h * (-qx * wx - qy * wy - qz * wz)
        nx = qx + h * (qw * wx + qy * wz - qz * wy)
        ny = qy + h * (qw * wy - qx * wz + qz * wx)
        nz = qz + h * (qw * wz + qx * wy - qy * wx)
        k = 1.0 / math.sqrt(nw * nw + nx * nx + ny * ny + nz * nz)
        self.qw, self.qx, self.qy, self.qz = nw * k, nx * k, ny * k, nz * k
        self._update_dcm()
        self.k += 1
        self.t = self.k * dt
