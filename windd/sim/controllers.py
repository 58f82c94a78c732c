"""Controller variants: the same cascaded structure (controller.py) with other tunings and
feed-forward terms, so flights of one trajectory track it differently — as flights of
different autopilots, tunes and adaptive controllers do (O'Connell et al. 2022 flew their
figure eights with a PID, an incremental-nonlinear and several adaptive controllers).

A variant is chosen per flight (``SimVehicle(controller=...)``, ``windd sim --controller``)
and enters the flight's random key. Every variant knows only what an autopilot knows: the
vehicle file's mass and nominal thrust curve, and the vehicle's (true) state.

Gains (per NED axis north, east, down unless noted): ``kp_pos`` 1/s (position error →
velocity command), ``kp_vel`` 1/s and ``ki_vel`` 1/s² (velocity PI → acceleration
command), ``k_att`` 1/s (attitude error → body-rate command, roll/pitch/yaw), ``k_rate`` 1/s
and ``ki_rate`` 1/s² (rate PI → angular acceleration, scaled by the inertia).
``accel_ff``: the trajectory's acceleration is fed forward. ``adaptive_tau_s``: time
constant of the residual-force estimate fed forward (None: off; see Controller).
"""

from __future__ import annotations

from dataclasses import dataclass

from windd.sim.seeding import DEFAULT_CONTROLLER

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ControllerGains:
    """One tuning of the cascaded controller (see module doc for units)."""

    name: str
    description: str
    kp_pos: Vec3 = (1.2, 1.2, 1.5)
    kp_vel: Vec3 = (2.4, 2.4, 3.5)
    ki_vel: Vec3 = (0.9, 0.9, 1.5)
    k_att: Vec3 = (7.0, 7.0, 2.5)
    k_rate: Vec3 = (20.0, 20.0, 4.0)
    ki_rate: Vec3 = (12.0, 12.0, 1.0)
    accel_ff: bool = True
    adaptive_tau_s: float | None = None


ADAPTIVE_FORCE_LIMIT_G = 0.5
"""Largest residual force the adaptive term feeds forward, in units of m·g₀."""

CONTROLLERS: dict[str, ControllerGains] = {g.name: g for g in (
    ControllerGains(
        DEFAULT_CONTROLLER,
        "cascaded PI (position P, velocity PI, attitude P, rate PI) with velocity and "
        "acceleration feed-forward; the integrators absorb drag and thrust errors"),
    ControllerGains(
        "soft",
        "a smooth tune (about 2/3 of the position and velocity gains and of the integral, "
        "softer attitude): lags the path, smooth thrust",
        kp_pos=(0.8, 0.8, 1.0), kp_vel=(1.6, 1.6, 2.2), ki_vel=(0.6, 0.6, 0.9),
        k_att=(5.0, 5.0, 2.0)),
    ControllerGains(
        "stiff",
        "an aggressive tune (about 1.7x the position and velocity gains, faster attitude "
        "and rate loops): small tracking error, busy thrust",
        kp_pos=(2.0, 2.0, 2.5), kp_vel=(4.0, 4.0, 5.5), ki_vel=(1.6, 1.6, 2.5),
        k_att=(10.0, 10.0, 3.0), k_rate=(24.0, 24.0, 5.0)),
    ControllerGains(
        "no-ff",
        "baseline gains without the trajectory's acceleration feed-forward: the feedback "
        "alone produces the manoeuvre's force, so the vehicle lags the path and its "
        "closed loop overshoots it (about +30 % amplitude at 1-2 rad/s)",
        accel_ff=False),
    ControllerGains(
        "adaptive",
        "baseline plus an online estimate of the residual force, low-passed "
        "(m a - thrust-model force - weight, tau 0.3 s) and fed forward, as the adaptive "
        "controllers of O'Connell et al. 2022: drag and thrust errors are cancelled "
        "before the integrators see them",
        adaptive_tau_s=0.3),
    ControllerGains(
        "high-integral",
        "baseline with about 3x the velocity integral gain: disturbances are rejected "
        "by the integrators quickly, with overshoot in manoeuvres",
        ki_vel=(2.8, 2.8, 4.0)),
)}
"""The controller variants by name; ``baseline`` is every flight's default."""


def get_controller(name: str) -> ControllerGains:
    """The variant called ``name`` (KeyError naming the known ones)."""
    if name not in CONTROLLERS:
        raise KeyError(f"unknown controller {name!r}; known: {', '.join(CONTROLLERS)}")
    return CONTROLLERS[name]
