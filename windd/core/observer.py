"""Stage I: the discrete disturbance observer (DOB) for the external force.

Rigid-body translation m p̈ = −u_f z_B + m g0 e3 + f_e gives the measured external force

    f_e,meas = m p̈ + u_f z_B − m g0 e3 = R (m a_imu + u_f e3)     (NED, N)

with a_imu the accelerometer's specific force in FRD. (The paper writes "− g" with
g = −m g0 e3, i.e. + m g0 e3 — a sign flip of gravity; the form above is the one that gives
f_e = 0 in an unforced hover, pinned by tests.)

The observer is the force part of the paper's DOB, discretised by forward Euler at the
fixed tick δt with gain K = diag(k_x, k_y, k_z) in kg/s:

    f̂(k+1) = (I − δt K/m) f̂(k) + (δt K/m) f_e,meas(k)

a first-order low-pass per axis with time constant τ = m/k. (The paper's δt/(2m) factor
would halve the gain that the continuous-time law L = K M⁻¹ prescribes; here ``gain_kg_s``
means exactly the continuous K, so τ = m/k.) The state after a step is
f̂(k+1) — the estimate having absorbed measurement k — and a reset initialises it to the
first measurement so that no artificial transient appears.
"""

from __future__ import annotations

import math

import numpy as np

from windd.core.frames import Mat3, Vec3

G0 = 9.80665
"""Standard gravity, m/s²."""


def measured_force(dcm: Mat3, accel_b: Vec3, thrust_n: float, mass_kg: float,
                   thrust_free_horizontal: bool = False) -> Vec3:
    """External force f_e,meas (NED, N) = R (m a_imu + u_f e3) for one sample.

    With ``thrust_free_horizontal`` the horizontal components are R (m a_x, m a_y, 0): the
    body-z part, the only one the thrust model enters, is left out of them (see
    :func:`measured_force_batch`); the vertical component is unchanged.
    """
    bx = mass_kg * accel_b[0]
    by = mass_kg * accel_b[1]
    bz = mass_kg * accel_b[2] + thrust_n
    r0, r1, r2 = dcm
    if thrust_free_horizontal:
        return (
            r0[0] * bx + r0[1] * by,
            r1[0] * bx + r1[1] * by,
            r2[0] * bx + r2[1] * by + r2[2] * bz,
        )
    return (
        r0[0] * bx + r0[1] * by + r0[2] * bz,
        r1[0] * bx + r1[1] * by + r1[2] * bz,
        r2[0] * bx + r2[1] * by + r2[2] * bz,
    )


def measured_force_batch(
    dcm: np.ndarray, accel_b: np.ndarray, thrust_n: np.ndarray, mass_kg: float,
    thrust_free_horizontal: bool = False,
) -> np.ndarray:
    """Vectorised :func:`measured_force`: DCMs (N,3,3), accel (N,3), thrust (N,) → (N,3).

    Why thrust-free horizontal components: in the body frame the accelerometer measures the
    aerodynamic force along x_B and y_B directly (m a_x, m a_y); only the z_B component needs
    the thrust model, whose error δu (propeller inflow, air density, a few % of the weight)
    tilts into the horizontal as δu·sin θ when the vehicle leans to accelerate. In level
    hover both forms agree; in dynamic flight the thrust-free one keeps δu out of the
    horizontal force (PX4's and ArduPilot's drag fusion use x_B/y_B specific force for the
    same reason).
    """
    body = mass_kg * np.asarray(accel_b, float)
    body[:, 2] += thrust_n
    out = np.einsum("nij,nj->ni", dcm, body)
    if thrust_free_horizontal:
        out[:, :2] -= dcm[:, :2, 2] * body[:, 2:3]
    return out


def observer_alpha(mass_kg: float, gains_kg_s: tuple[float, float, float], dt_s: float) -> Vec3:
    """Per-axis discrete gain α = δt k / m; must lie in (0, 1] for a stable, non-ringing filter."""
    a = tuple(dt_s * k / mass_kg for k in gains_kg_s)
    if not all(0.0 < x <= 1.0 for x in a):
        raise ValueError(f"observer gain δt·k/m = {a} must be in (0, 1]")
    return a  # type: ignore[return-value]


class ForceObserver:
    """Streaming DOB: one :meth:`step` per tick. State ``f_hat`` (NED, N) or None after reset.

    ``warm_start``: after a reset the gain of step k (k = 0, 1, …) is max(α, 1/(k+1)) — the
    running mean of the measurements until it would weigh them less than the observer does
    (about m/k seconds), then the observer. The first estimate is then not one noisy
    measurement that the observer forgets only with its time constant (a bias-corrected
    exponential filter); from about m/k seconds on the two are the same filter."""

    __slots__ = ("alpha", "f_hat", "n", "warm_start")

    def __init__(self, mass_kg: float, gains_kg_s: tuple[float, float, float], dt_s: float,
                 warm_start: bool = False):
        self.alpha = observer_alpha(mass_kg, gains_kg_s, dt_s)
        self.f_hat: Vec3 | None = None
        self.n = 0
        self.warm_start = warm_start

    def reset(self) -> None:
        """Forget the state; the next step starts from its measurement."""
        self.f_hat = None
        self.n = 0

    def step(self, f_meas: Vec3) -> Vec3:
        """Absorb one measurement (NED, N); returns the new estimate f̂(k+1)."""
        f = self.f_hat
        self.n += 1
        if f is None:
            self.f_hat = (float(f_meas[0]), float(f_meas[1]), float(f_meas[2]))
            return self.f_hat
        ax, ay, az = self.alpha
        if self.warm_start:
            w = 1.0 / self.n
            ax, ay, az = (w if w > ax else ax), (w if w > ay else ay), (w if w > az else az)
        self.f_hat = (
            f[0] + ax * (f_meas[0] - f[0]),
            f[1] + ay * (f_meas[1] - f[1]),
            f[2] + az * (f_meas[2] - f[2]),
        )
        return self.f_hat


class ChannelFilter:
    """The observer's first-order low-pass on any number of channels, one α each:
    y ← y + g (x − y) with g = α, or with ``warm_start`` g = max(α, 1/(k+1)) at step k
    after a reset (the running mean first, as :class:`ForceObserver`); the streaming form of
    :func:`first_order_batch`."""

    __slots__ = ("alpha", "n", "warm_start", "y")

    def __init__(self, alpha: tuple[float, ...], warm_start: bool = False):
        self.alpha = tuple(float(a) for a in alpha)
        self.warm_start = warm_start
        self.y: list[float] | None = None
        self.n = 0

    def reset(self) -> None:
        """Forget the state; the next step starts from its input."""
        self.y = None
        self.n = 0

    def step(self, x: tuple[float, ...] | list[float]) -> list[float]:
        """Absorb one input (as many values as channels); returns the new state."""
        y = self.y
        self.n += 1
        if y is None:
            self.y = [float(v) for v in x]
            return self.y
        if self.warm_start:
            w = 1.0 / self.n
            self.y = [yi + (w if w > a else a) * (xi - yi)
                      for yi, a, xi in zip(y, self.alpha, x, strict=True)]
        else:
            self.y = [yi + a * (xi - yi) for yi, a, xi in zip(y, self.alpha, x, strict=True)]
        return self.y


def first_order_batch(x: np.ndarray, alpha: tuple[float, ...], warm_start: bool = False
                      ) -> np.ndarray:
    """y(k) = y(k−1) + α (x(k) − y(k−1)), y(0) = x(0), per column of ``x`` (N, C);
    ``warm_start``: with gain max(α, 1/(k+1)) at step k (see :class:`ForceObserver`)."""
    # Imported here, not at the top: scipy.signal (with scipy.stats) costs the daemon, which
    # never runs batches, ~26 MB of RSS and ~0.5 s of start-up (docs/reliability.md).
    from scipy.signal import lfilter

    x = np.asarray(x, float)
    out = np.empty_like(x)
    if len(x) == 0:
        return out
    for j, a in enumerate(alpha):
        k0 = 1
        if warm_start:  # steps with 1/(k+1) > α: the running mean
            k0 = min(len(x), max(1, math.ceil(1.0 / a - 1.0)))
            out[:k0, j] = np.cumsum(x[:k0, j]) / np.arange(1, k0 + 1)
        else:
            out[0, j] = x[0, j]
        if k0 < len(x):
            zi = np.array([(1.0 - a) * out[k0 - 1, j]])
            out[k0:, j], _ = lfilter([a], [1.0, -(1.0 - a)], x[k0:, j], zi=zi)
    return out


def observe_batch(
    f_meas: np.ndarray, mass_kg: float, gains_kg_s: tuple[float, float, float], dt_s: float
) -> np.ndarray:
    """The observer over a contiguous run of measurements (N, 3) → estimates (N, 3)."""
    return first_order_batch(f_meas, observer_alpha(mass_kg, gains_kg_s, dt_s))
