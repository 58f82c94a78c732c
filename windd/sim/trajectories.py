"""Scripted trajectories: setpoints (position, velocity and acceleration feed-forward,
yaw, yaw rate) as functions of scenario time, built from chained segments.

A setpoint is the tuple ``(pn, pe, pd, vn, ve, vd, an, ae, ad, yaw, yaw_rate)`` in NED
(m, m/s, m/s², rad, rad/s). Segments: hold (with a yaw), straight moves with a trapezoidal
speed profile (also constant-speed climbs and descents), circles and figure-eights (phase
rate ramped in and out), each with yaw fixed or along the path ("tangent"), and a vertical
figure eight with the heading held.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

Setpoint = tuple[float, float, float, float, float, float, float, float, float, float, float]


def _ramp_phase(tau: float, dur: float, rate: float, ramp: float) -> tuple[float, float, float]:
    """Phase θ, θ̇, θ̈ for a rate that ramps linearly 0 → ``rate`` → 0 over ``ramp`` s."""
    ramp = min(ramp, dur / 2)
    if tau <= 0:
        return 0.0, 0.0, 0.0
    if tau < ramp:
        return rate * tau * tau / (2 * ramp), rate * tau / ramp, rate / ramp
    full = rate * ramp / 2 + rate * (dur - 2 * ramp) + rate * ramp / 2
    if tau < dur - ramp:
        return rate * ramp / 2 + rate * (tau - ramp), rate, 0.0
    if tau < dur:
        r = dur - tau
        return full - rate * r * r / (2 * ramp), rate * r / ramp, -rate / ramp
    return full, 0.0, 0.0


@dataclass(frozen=True)
class Hold:
    """Hold position ``p`` and yaw for ``duration`` s."""

    duration: float
    p: tuple[float, float, float]
    yaw: float

    def setpoint(self, tau: float) -> Setpoint:
        return (*self.p, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self.yaw, 0.0)


@dataclass(frozen=True)
class Move:
    """Straight line p0 → p1, trapezoidal speed (``vmax`` m/s, ``amax`` m/s²), at rest at
    both ends; holds p1 for the rest of ``duration``. Yaw fixed."""

    duration: float
    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    vmax: float
    amax: float
    yaw: float

    def setpoint(self, tau: float) -> Setpoint:
        d = [b - a for a, b in zip(self.p0, self.p1, strict=True)]
        dist = math.sqrt(sum(x * x for x in d))
        if dist < 1e-9:
            return (*self.p1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, self.yaw, 0.0)
        u = [x / dist for x in d]
        v, a = self.vmax, self.amax
        ta = v / a
        if v * ta > dist:  # triangle profile
            ta = math.sqrt(dist / a)
            v = a * ta
        tc = (dist - v * ta) / v
        if tau < ta:
            s, sv, sa = 0.5 * a * tau * tau, a * tau, a
        elif tau < ta + tc:
            s, sv, sa = 0.5 * a * ta * ta + v * (tau - ta), v, 0.0
        elif tau < 2 * ta + tc:
            r = 2 * ta + tc - tau
            s, sv, sa = dist - 0.5 * a * r * r, a * r, -a
        else:
            s, sv, sa = dist, 0.0, 0.0
        return (self.p0[0] + u[0] * s, self.p0[1] + u[1] * s, self.p0[2] + u[2] * s,
                u[0] * sv, u[1] * sv, u[2] * sv, u[0] * sa, u[1] * sa, u[2] * sa,
                self.yaw, 0.0)

    @staticmethod
    def needed(dist: float, vmax: float, amax: float) -> float:
        """Time (s) the trapezoidal profile needs for ``dist`` m."""
        ta = vmax / amax
        if vmax * ta > dist:
            return 2 * math.sqrt(dist / amax)
        return 2 * ta + (dist - vmax * ta) / vmax


def _yaw_of_path(vn: float, ve: float, an: float, ae: float, yaw: float
                 ) -> tuple[float, float]:
    sp2 = vn * vn + ve * ve
    if sp2 < 0.04:
        return yaw, 0.0
    return math.atan2(ve, vn), (vn * ae - ve * an) / sp2


@dataclass(frozen=True)
class Circle:
    """Circle of ``radius`` m about ``center`` at ``speed`` m/s (+ = clockwise seen from
    above), starting at phase ``phase0`` rad; ``yaw`` fixed or ``tangent``."""

    duration: float
    center: tuple[float, float, float]
    radius: float
    speed: float
    phase0: float
    yaw: float
    tangent: bool
    ramp: float = 4.0

    def setpoint(self, tau: float) -> Setpoint:
        th, thd, thdd = _ramp_phase(tau, self.duration, self.speed / self.radius, self.ramp)
        th += self.phase0
        c, s, r = math.cos(th), math.sin(th), self.radius
        vn, ve = -r * s * thd, r * c * thd
        an = -r * s * thdd - r * c * thd * thd
        ae = r * c * thdd - r * s * thd * thd
        yaw, yr = _yaw_of_path(vn, ve, an, ae, self.yaw) if self.tangent else (self.yaw, 0.0)
        return (self.center[0] + r * c, self.center[1] + r * s, self.center[2],
                vn, ve, 0.0, an, ae, 0.0, yaw, yr)


@dataclass(frozen=True)
class Figure8:
    """Lemniscate of Gerono about ``center``: n = A sin θ, e = (B/2) sin 2θ, one loop per
    ``period`` s (phase rate ramped); ``yaw`` fixed or ``tangent``."""

    duration: float
    center: tuple[float, float, float]
    a: float
    b: float
    period: float
    yaw: float
    tangent: bool
    ramp: float = 4.0

    def setpoint(self, tau: float) -> Setpoint:
        th, thd, thdd = _ramp_phase(tau, self.duration, 2 * math.pi / self.period, self.ramp)
        s1, c1 = math.sin(th), math.cos(th)
        s2, c2 = math.sin(2 * th), math.cos(2 * th)
        a, b = self.a, self.b
        vn, ve = a * c1 * thd, b * c2 * thd
        an = a * (-s1 * thd * thd + c1 * thdd)
        ae = b * (-2 * s2 * thd * thd + c2 * thdd)
        yaw, yr = _yaw_of_path(vn, ve, an, ae, self.yaw) if self.tangent else (self.yaw, 0.0)
        return (self.center[0] + a * s1, self.center[1] + 0.5 * b * s2, self.center[2],
                vn, ve, 0.0, an, ae, 0.0, yaw, yr)


@dataclass(frozen=True)
class VerticalFigure8:
    """Figure eight in the vertical plane through ``center`` along the horizontal axis
    ``axis_deg`` (clockwise from north): along = A sin θ, up = B sin 2θ (m), θ̇ =
    ``omega`` rad/s after a linear ramp-in of ``ramp`` s (and the same ramp-out at the
    end); heading fixed at ``yaw``. With omega = 1 rad/s, θ is the time in seconds as in
    the protocol x = 1.25 sin t, z = 0.75 sin 2t (period 2π s)."""

    duration: float
    center: tuple[float, float, float]
    a: float
    b: float
    omega: float
    axis_deg: float
    yaw: float
    ramp: float = 1.0

    def setpoint(self, tau: float) -> Setpoint:
        th, thd, thdd = _ramp_phase(tau, self.duration, self.omega, self.ramp)
        s1, c1 = math.sin(th), math.cos(th)
        s2, c2 = math.sin(2 * th), math.cos(2 * th)
        a, b = self.a, self.b
        x, vx = a * s1, a * c1 * thd
        ax = a * (-s1 * thd * thd + c1 * thdd)
        up, vup = b * s2, 2 * b * c2 * thd
        aup = b * (-4 * s2 * thd * thd + 2 * c2 * thdd)
        cn, ce = math.cos(math.radians(self.axis_deg)), math.sin(math.radians(self.axis_deg))
        pn, pe, pd = self.center
        return (pn + cn * x, pe + ce * x, pd - up, cn * vx, ce * vx, -vup, cn * ax, ce * ax,
                -aup, self.yaw, 0.0)


@dataclass(frozen=True)
class YawTurn:
    """Hold position ``p`` and turn the heading from ``yaw0`` by ``turn`` rad (+ = clockwise
    seen from above) over ``duration`` s, the yaw rate ramped in and out over ``ramp`` s —
    the 360° turn an operator flies for an offset trim."""

    duration: float
    p: tuple[float, float, float]
    yaw0: float
    turn: float
    ramp: float = 3.0

    def setpoint(self, tau: float) -> Setpoint:
        ramp = min(self.ramp, self.duration / 2)
        rate = self.turn / max(self.duration - ramp, 1e-9)
        th, thd, _ = _ramp_phase(tau, self.duration, rate, ramp)
        yaw = (self.yaw0 + th + math.pi) % (2 * math.pi) - math.pi
        return (*self.p, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, yaw, thd)


Segment = Hold | Move | Circle | Figure8 | VerticalFigure8 | YawTurn


class Trajectory:
    """Segments played back to back; :meth:`setpoint` for scenario time ``t`` s (after the
    last segment: its final setpoint, at rest)."""

    def __init__(self, segments: list[Segment]) -> None:
        if not segments:
            raise ValueError("a trajectory needs at least one segment")
        self.segments = segments
        self.starts: list[float] = []
        t = 0.0
        for s in segments:
            self.starts.append(t)
            t += s.duration
        self.duration = t
        self._i = 0

    def setpoint(self, t: float) -> Setpoint:
        i = self._i
        if t < self.starts[i]:
            i = 0
        n = len(self.segments)
        while i + 1 < n and t >= self.starts[i + 1]:
            i += 1
        self._i = i
        seg = self.segments[i]
        tau = min(t - self.starts[i], seg.duration)
        sp = seg.setpoint(tau)
        if t - self.starts[i] > seg.duration:  # past the end: at rest
            return (sp[0], sp[1], sp[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, sp[9], 0.0)
        return sp

    def kinds(self) -> list[str]:
        return [type(s).__name__ for s in self.segments]


class Builder:
    """Chains segments from a start position (NED m) and yaw (rad)."""

    def __init__(self, p0: tuple[float, float, float], yaw0: float = 0.0) -> None:
        self.p = p0
        self.yaw = yaw0
        self.segments: list[Segment] = []

    def hold(self, duration: float, yaw: float | None = None) -> Builder:
        if yaw is not None:
            self.yaw = yaw
        self.segments.append(Hold(duration, self.p, self.yaw))
        return self

    def turn(self, duration: float, degrees: float = 360.0) -> Builder:
        """:class:`YawTurn` in place by ``degrees`` over ``duration`` s."""
        t = YawTurn(duration, self.p, self.yaw, math.radians(degrees))
        self.segments.append(t)
        self.yaw = t.setpoint(duration)[9]
        return self

    def move_to(self, p1: tuple[float, float, float], vmax: float, amax: float,
                settle: float = 0.0, yaw: float | None = None) -> Builder:
        if yaw is not None:
            self.yaw = yaw
        dist = math.dist(self.p, p1)
        dur = Move.needed(dist, vmax, amax) + settle
        self.segments.append(Move(dur, self.p, p1, vmax, amax, self.yaw))
        self.p = p1
        return self

    def constant_speed(self, direction: tuple[float, float, float], speed: float,
                       t_const: float, amax: float, settle: float = 0.0) -> Builder:
        """Straight leg holding ``speed`` m/s for ``t_const`` s along unit ``direction``."""
        dist = speed * t_const + speed * speed / amax
        p1 = tuple(a + d * dist for a, d in zip(self.p, direction, strict=True))
        return self.move_to(p1, speed, amax, settle)  # type: ignore[arg-type]

    def circle(self, duration: float, radius: float, speed: float, tangent: bool = True
               ) -> Builder:
        """Circle starting at the current point; the centre lies ``radius`` to the south."""
        center = (self.p[0] - radius, self.p[1], self.p[2])
        c = Circle(duration, center, radius, speed, 0.0, self.yaw, tangent)
        self.segments.append(c)
        end = c.setpoint(duration)
        self.p = end[:3]
        self.yaw = end[9]
        return self

    def figure8(self, duration: float, a: float, b: float, period: float,
                tangent: bool = True) -> Builder:
        f = Figure8(duration, self.p, a, b, period, self.yaw, tangent)
        self.segments.append(f)
        end = f.setpoint(duration)
        self.p = end[:3]
        self.yaw = end[9]
        return self

    def vertical_figure8(self, duration: float, a: float, b: float, omega: float,
                         axis_deg: float, ramp: float = 1.0) -> Builder:
        """:class:`VerticalFigure8` about the current point, heading held."""
        f = VerticalFigure8(duration, self.p, a, b, omega, axis_deg, self.yaw, ramp)
        self.segments.append(f)
        self.p = f.setpoint(duration)[:3]
        return self

    def build(self) -> Trajectory:
        return Trajectory(self.segments)
