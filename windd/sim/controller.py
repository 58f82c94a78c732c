"""Cascaded multirotor controller, as an autopilot runs it: position → velocity (PI) →
thrust vector → attitude (geometric, on SO(3)) → body rate (PI) → mixer → rotor speeds.

The controller knows only what an autopilot knows: the vehicle-file mass and the nominal
thrust curve (to invert thrust into rotor speed). Unmodelled aerodynamics, per-rotor
thrust errors and the barrel's pitching moment are absorbed by the integrators. It flies
on the true state (the simulated autopilot's estimator error only affects what it
*reports*). The outer loop runs every ``outer_div`` inner steps (inner = physics rate).

Gains and feed-forward terms come from a :class:`~windd.sim.controllers.ControllerGains`
variant. The adaptive variant adds an online estimate of the residual force in NED,

    f̂ ← f̂ + (dt/τ) (m a − (−u_cmd z_B) − m g₀ e₃ − f̂),

with a the vehicle's acceleration (its velocity differenced at the outer rate), m the
file mass and u_cmd the collective thrust the controller commanded through the nominal
curve; −f̂/m is added to the acceleration command (bounded by ADAPTIVE_FORCE_LIMIT_G).
``thrust_cmd_n`` is the collective thrust the controller commanded at the last step
(Σ of the per-rotor commands after the mixer's limits, N, through the nominal curve): what
a controller log records, not what the rotors deliver.
"""

from __future__ import annotations

import math

import numpy as np

from windd.sim.airframes import G0, Airframe
from windd.sim.controllers import ADAPTIVE_FORCE_LIMIT_G, CONTROLLERS, ControllerGains
from windd.sim.dynamics import QuadDynamics
from windd.sim.seeding import DEFAULT_CONTROLLER
from windd.sim.trajectories import Trajectory

MAX_TILT_RAD = math.radians(35.0)
MAX_YAW_RATE = math.radians(45.0)
MAX_YAW_ACC = math.radians(50.0)
YAW_TORQUE_SHARE = 0.35
"""Largest share of the collective thrust that yaw may take from any rotor."""


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class Controller:
    """Tracks ``traj`` on ``dyn`` (writes ``dyn.omega_cmd``); call :meth:`update` once
    per physics step before the step."""

    def __init__(self, af: Airframe, dyn: QuadDynamics, traj: Trajectory,
                 mass_known_kg: float, outer_div: int,
                 gains: ControllerGains | None = None) -> None:
        self.af, self.dyn, self.traj = af, dyn, traj
        self.gains = gains or CONTROLLERS[DEFAULT_CONTROLLER]
        g = self.gains
        self.m = mass_known_kg
        self.outer_div = max(1, outer_div)
        self.dt_in = dyn.dt
        self.dt_out = dyn.dt * self.outer_div
        self.kp_pos = g.kp_pos
        self.kp_vel = g.kp_vel
        self.ki_vel = g.ki_vel
        self.k_att = g.k_att
        self.k_rate = g.k_rate
        self.ki_rate = g.ki_rate
        self.ir_lim = (3.0, 3.0, 0.5)
        self.kq = af.yaw_moment_m
        self.j = af.inertia
        n = af.n_rotors
        alloc = np.array([[1.0] * n,
                          [-y for _, y in af.rotor_xy],
                          [x for x, _ in af.rotor_xy],
                          [s * af.yaw_moment_m for s in af.spin]])
        self.mix = np.linalg.pinv(alloc).tolist()
        self.n = n
        self.t_hover = self.m * G0 / n
        self.t_max = af.nominal_thrust(1.0)
        self.t_min = 0.05 * self.t_hover
        self.iv = [0.0, 0.0, 0.0]
        self.ir = [0.0, 0.0, 0.0]
        self.k = 0
        sp = traj.setpoint(0.0)
        self.yaw_cmd = sp[9]
        self.tvec = (0.0, 0.0, self.m * G0)
        self.rd = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        self.yawrate_ff = 0.0
        self.setpoint = sp
        self.thrust_cmd_n = self.m * G0
        self.f_res = [0.0, 0.0, 0.0]  # adaptive residual-force estimate, NED N
        self._v_prev = (dyn.vn, dyn.ve, dyn.vd)

    def _adapt(self) -> tuple[float, float, float]:
        """Update the residual-force estimate (adaptive variant); its acceleration
        feed-forward −f̂/m (NED m/s²)."""
        d = self.dyn
        dt = self.dt_out
        vp = self._v_prev
        self._v_prev = (d.vn, d.ve, d.vd)
        tau = self.gains.adaptive_tau_s
        if tau is None:
            return 0.0, 0.0, 0.0
        m, u = self.m, self.thrust_cmd_n
        r = d.r
        meas = (m * (d.vn - vp[0]) / dt + u * r[2],
                m * (d.ve - vp[1]) / dt + u * r[5],
                m * (d.vd - vp[2]) / dt + u * r[8] - m * G0)
        k = min(dt / tau, 1.0)
        f = self.f_res
        for i in range(3):
            f[i] += k * (meas[i] - f[i])
        nrm = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
        lim = ADAPTIVE_FORCE_LIMIT_G * m * G0
        s = lim / nrm if nrm > lim else 1.0
        return -f[0] * s / m, -f[1] * s / m, -f[2] * s / m

    def _outer(self, t: float) -> None:
        d = self.dyn
        sp = self.traj.setpoint(t)
        self.setpoint = sp
        pn, pe, pdn, vfn, vfe, vfd, afn, afe, afd, yaw_sp, yawrate = sp
        if not self.gains.accel_ff:
            afn = afe = afd = 0.0
        adn, ade, add = self._adapt()
        afn, afe, afd = afn + adn, afe + ade, afd + add
        kp, kv, ki = self.kp_pos, self.kp_vel, self.ki_vel
        cn = kp[0] * (pn - d.pn)
        ce = kp[1] * (pe - d.pe)
        ch = math.hypot(cn, ce)
        if ch > 3.0:
            cn, ce = cn * 3.0 / ch, ce * 3.0 / ch
        cd = min(max(kp[2] * (pdn - d.pd), -2.0), 2.0)
        en = vfn + cn - d.vn
        ee = vfe + ce - d.ve
        ed = vfd + cd - d.vd
        dt = self.dt_out
        iv = self.iv
        iv[0] = min(max(iv[0] + ki[0] * en * dt, -5.0), 5.0)
        iv[1] = min(max(iv[1] + ki[1] * ee * dt, -5.0), 5.0)
        iv[2] = min(max(iv[2] + ki[2] * ed * dt, -5.0), 5.0)
        an = afn + kv[0] * en + iv[0]
        ae = afe + kv[1] * ee + iv[1]
        ad = afd + kv[2] * ed + iv[2]
        m = self.m
        tz = m * max(G0 - ad, 0.3 * G0)
        tn, te = -m * an, -m * ae
        th = math.hypot(tn, te)
        lim = tz * math.tan(MAX_TILT_RAD)
        if th > lim:
            tn, te = tn * lim / th, te * lim / th
        self.tvec = (tn, te, tz)
        nrm = math.sqrt(tn * tn + te * te + tz * tz)
        zn, ze, zd = tn / nrm, te / nrm, tz / nrm
        # yaw setpoint slewed with rate and acceleration limits (trajectory feed-forward
        # plus a braking-distance law on the remaining error)
        dy = _wrap(yaw_sp - self.yaw_cmd)
        want = yawrate + math.copysign(min(math.sqrt(2 * MAX_YAW_ACC * abs(dy)),
                                           3.0 * abs(dy)), dy)
        want = min(max(want, -MAX_YAW_RATE), MAX_YAW_RATE)
        dv = MAX_YAW_ACC * dt
        self.yawrate_ff += min(max(want - self.yawrate_ff, -dv), dv)
        self.yaw_cmd = _wrap(self.yaw_cmd + self.yawrate_ff * dt)
        xc, yc = math.cos(self.yaw_cmd), math.sin(self.yaw_cmd)
        # y_d = z_d × x_c, x_d = y_d × z_d
        yn, ye, yd = ze * 0.0 - zd * yc, zd * xc - zn * 0.0, zn * yc - ze * xc
        k = 1.0 / math.sqrt(yn * yn + ye * ye + yd * yd)
        yn, ye, yd = yn * k, ye * k, yd * k
        xn, xe, xd = ye * zd - yd * ze, yd * zn - yn * zd, yn * ze - ye * zn
        self.rd = (xn, yn, zn, xe, ye, ze, xd, yd, zd)

    def update(self, t: float) -> None:
        """Run the loops due at scenario time ``t`` s and set the rotor-speed commands."""
        if self.k % self.outer_div == 0:
            self._outer(t)
        self.k += 1
        d = self.dyn
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = d.r
        d00, d01, d02, d10, d11, d12, d20, d21, d22 = self.rd
        # M = R_dᵀ R ; e_R = ½ (M − Mᵀ)^∨
        m01 = d00 * r01 + d10 * r11 + d20 * r21
        m10 = d01 * r00 + d11 * r10 + d21 * r20
        m02 = d00 * r02 + d10 * r12 + d20 * r22
        m20 = d02 * r00 + d12 * r10 + d22 * r20
        m12 = d01 * r02 + d11 * r12 + d21 * r22
        m21 = d02 * r01 + d12 * r11 + d22 * r21
        ex, ey, ez = 0.5 * (m21 - m12), 0.5 * (m02 - m20), 0.5 * (m10 - m01)
        ka, kr, kri = self.k_att, self.k_rate, self.ki_rate
        # the yaw feed-forward is about NED z; in body that is R's third row
        yff = self.yawrate_ff
        sx = -ka[0] * ex + yff * r20 - d.wx
        sy = -ka[1] * ey + yff * r21 - d.wy
        sz = -ka[2] * ez + yff * r22 - d.wz
        ir = self.ir
        dt = self.dt_in
        il = self.ir_lim
        for k, e in ((0, sx), (1, sy), (2, sz)):
            x = ir[k] + kri[k] * e * dt
            lim = il[k]
            ir[k] = lim if x > lim else (-lim if x < -lim else x)
        jx, jy, jz = self.j
        tx = jx * (kr[0] * sx + ir[0])
        ty = jy * (kr[1] * sy + ir[1])
        tz = jz * (kr[2] * sz + ir[2])
        tn, te, td = self.tvec
        u = tn * r02 + te * r12 + td * r22
        if u < self.t_min * self.n:
            u = self.t_min * self.n
        tz_lim = YAW_TORQUE_SHARE * u * self.kq
        if tz > tz_lim:
            tz = tz_lim
        elif tz < -tz_lim:
            tz = -tz_lim
        cmd = d.omega_cmd
        c0, c1, c2 = self.af.thrust_nominal
        tmin, tmax = self.t_min, self.t_max
        total = 0.0
        for i, row in enumerate(self.mix):
            ti = row[0] * u + row[1] * tx + row[2] * ty + row[3] * tz
            if ti < tmin:
                ti = tmin
            elif ti > tmax:
                ti = tmax
            total += ti
            cmd[i] = (-c1 + math.sqrt(c1 * c1 - 4 * c2 * (c0 - ti))) / (2 * c2)
        self.thrust_cmd_n = total
