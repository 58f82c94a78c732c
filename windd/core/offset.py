"""In-flight estimation of the body-fixed force offset, jointly with the wind.

The observer's force carries an offset b that changes from flight to flight (accelerometer
turn-on offset, the attitude estimate's level error: 0.1–0.3 N on every airframe). Near
hover the wind error is b divided by the drag slope (≈ 0.2–0.25 N per m/s): up to 1 m/s,
and no calibration learns the next flight's offset. It is observable in flight: b is fixed
in the body, the wind in NED (or slowly varying), so as the heading turns, the airflow the
wind causes turns against the body while b does not.

A Kalman filter on x = (w_N, w_E, c_x, c_y, g_x, g_y) — horizontal wind (m/s, NED) and the
offset b = c + g of the body-plane force (N, map frame) — reads, every ``update_every_s``,
the map's airflow at the offset-corrected force, z = A(f̂ − b̂) (map frame, m/s).
Linearised about b̂ with the map's Jacobian J = ∂A/∂f (m/s per N),
z + J b̂ − (r · w_D − v_b) = r_h · w_h + J b + noise, where r are the rows that turn NED
into the map frame (the observer-filtered body axes, or the heading rotation) and v_b the
filtered velocity in that frame: the lag-matched triangle of :mod:`windd.core.body_frame`,
linear in the state. The wind is a random walk (``wind_walk_m_s``, m/s per √s: turbulence
and gusts). The offset has two parts: c, the flight's constant (turn-on offset, the
attitude estimate's level error at take-off; prior: zero with the vehicle's repeatability
``prior_sd_n``, drifting by ``offset_walk_n``), and g, the attitude estimate's slow wander
within the flight (first-order Markov: SD ``wander_sd_n``, time constant
``wander_tau_s``) — hardly observable, but it belongs in σ. The level error and its wander
are there only where the attitude enters the horizontal force (:meth:`OffsetParams.for_force`):
the body frame's force is the accelerometer's m a_x, m a_y, which no attitude error moves.

The offset is updated only while the heading has turned enough to separate it from the
wind: the heading spread 1 − |E[e^{iψ}]| over an exponential window of ``heading_window_s``
(0: one heading; 1: all around) must reach ``min_heading_spread``; until then the gain on b
is zero (its covariance stays honest). The readings taken meanwhile are kept (at most one
heading window's worth), and when the spread reaches the threshold a second copy of the
filter starts from the state before them and reads them again with the offset free,
:data:`REREAD_PER_UPDATE` per update (never a burst in one tick), then takes over once it
has caught up: the start of a turn teaches the offset as much as its end (a 360° yaw
opens the gate only after about 240°).
b moves at most ``bound_n`` per axis from where the filter started (zero, or the last
trim's offset; the wander g at most ``bound_n`` from zero); by default
:data:`BOUND_PRIOR_SDS` SDs of the prior, at least :data:`MIN_BOUND_N`: a runaway guard that
grows with the airframe's mass, never a clip of an offset its own prior finds plausible.
A still-air trim or an outdoor yaw-rotation trim
(:func:`solve_rotation`) sets b directly.

Pure numerics: the state advances only through :meth:`OffsetFilter.update`, called by the
estimator at fixed ticks, so the batch and streaming paths agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

REREAD_PER_UPDATE = 8
"""Held readings the second copy of the filter reads again per update (module doc): at
≈ 0.1 ms a Kalman step, about 1 ms of a tick, and a full heading window caught up in
≈ 9 s of updates."""

BOUND_PRIOR_SDS = 5.0
"""The default bound on the offset, in SDs of its prior (per axis): an offset beyond it
has probability below 1e-6 if the vehicle file states the IMU right."""
MIN_BOUND_N = 0.6
"""The default bound's floor (N): the bound that held on the simulator's 1.5–6.5 kg
airframes, which stays for a light airframe or a tight prior."""
AT_BOUND_HINT = ("the airframe's force offset is larger than its vehicle file's uncertainty "
                 "allows: state a larger accel_repeat_m_s2, or recalibrate")
"""What to do about an offset held at its bound (replay's line, the daemon's warning)."""


def bound_from_prior(sd_n: float, floor_n: float) -> float:
    """A default bound (N): :data:`BOUND_PRIOR_SDS` SDs ``sd_n`` of a prior, at least
    ``floor_n`` (the offset filter's and the trim's)."""
    return max(floor_n, BOUND_PRIOR_SDS * sd_n)


@dataclass(frozen=True)
class OffsetParams:
    """The offset filter's settings (units in the names)."""

    enabled: bool = False
    update_every_s: float = 0.5
    wind_walk_m_s: float = 0.15
    """Wind random walk, m/s per √s (≈ √(2σ²/T) for turbulence of SD σ and time scale T)."""
    offset_walk_n: float = 0.001
    """Offset random walk, N per √s (temperature drift)."""
    prior_sd_n: tuple[float, float] = (0.12, 0.12)
    """SD of the flight's constant offset before anything is learnt (N, body x and y): the
    accelerometer's turn-on offset, which every horizontal force carries."""
    level_sd_n: tuple[float, float] = (0.0, 0.0)
    """SD of the attitude estimate's level error as a force, m g sin ε (N, x and y): in the
    prior only where the attitude enters the horizontal force (:meth:`for_force`)."""
    wander_sd_n: tuple[float, float] = (0.1, 0.1)
    """SD of the level error's wander within a flight (N, x and y); likewise."""
    attitude_in_force: bool | None = None
    """Whether the estimated attitude enters the horizontal force the map reads; None: from
    the map frame and the horizontal input (:func:`attitude_enters_force`). True for
    acceleration derived from velocity, a = Rᵀ(dv/dt − g e₃), where ε turns g into it."""
    wander_tau_s: float = 30.0
    """Time constant of that wander (s)."""
    prior_sd_z_n: float = 0.3
    """SD of the vertical force offset (N): thrust-curve drift, accelerometer z offset;
    not learnt in flight (a climb rate and a vertical wind look alike), set by a trim."""
    bound_n: float | None = None
    """Farthest the offset moves per axis from where it started (N, module doc); None:
    :attr:`bound`'s default from the prior."""
    heading_window_s: float = 60.0
    min_heading_spread: float = 0.5
    meas_floor_m_s: float = 0.5
    """Noise of one reading per axis (m/s), added in quadrature to the map's residual σ: the
    fast turbulence and the estimate's lag error that the wind's random walk does not follow
    (a few tenths of m/s in light outdoor air), correlated over seconds while the filter
    reads every ``update_every_s``. Smaller values let heading-correlated gusts into the
    offset (measured: outdoor hover and circle, tools/offset_noise_sweep.py)."""

    def __post_init__(self) -> None:
        for name in ("update_every_s", "wind_walk_m_s", "bound_n", "heading_window_s",
                     "meas_floor_m_s", "wander_tau_s"):
            if name == "bound_n" and self.bound_n is None:
                continue
            if not getattr(self, name) > 0:
                raise ValueError(f"offset parameter {name} must be > 0, got "
                                 f"{getattr(self, name)!r}")
        if (self.offset_walk_n < 0 or min(self.prior_sd_n) < 0 or min(self.wander_sd_n) < 0
                or min(self.level_sd_n) < 0):
            raise ValueError("offset_walk_n, prior_sd_n, level_sd_n and wander_sd_n must be "
                             ">= 0")
        if not 0.0 <= self.min_heading_spread <= 1.0:
            raise ValueError(f"min_heading_spread must be in [0, 1], got "
                             f"{self.min_heading_spread!r}")

    @property
    def bound(self) -> float:
        """The bound per axis (N, module doc): ``bound_n``, or :data:`BOUND_PRIOR_SDS`
        prior SDs of the constant offset with its level error (the larger axis), at least
        :data:`MIN_BOUND_N` (4 mg on a 25 kg airframe: ±5 N, where 0.6 N would clip the
        offset of more than half its flights). Of these params: the filter's are
        :meth:`for_force`'s, whose prior holds the level error only where it enters."""
        if self.bound_n is not None:
            return self.bound_n
        sd = max(math.hypot(self.prior_sd_n[k], self.level_sd_n[k]) for k in range(2))
        return bound_from_prior(sd, MIN_BOUND_N)

    def for_force(self, attitude_in_force: bool) -> OffsetParams:
        """These settings for a horizontal force that does or does not contain the attitude
        estimate (:func:`attitude_enters_force`): with it the level error joins the
        constant offset's prior and its wander stays; without it both leave (an error ε
        only turns the small drag force by ε, second order). ``attitude_in_force`` set in
        the params wins."""
        enters = attitude_in_force if self.attitude_in_force is None else self.attitude_in_force
        if enters:
            prior = (math.hypot(self.prior_sd_n[0], self.level_sd_n[0]),
                     math.hypot(self.prior_sd_n[1], self.level_sd_n[1]))
            return replace(self, prior_sd_n=prior, level_sd_n=(0.0, 0.0),
                           attitude_in_force=True)
        return replace(self, level_sd_n=(0.0, 0.0), wander_sd_n=(0.0, 0.0),
                       attitude_in_force=False)


def attitude_enters_force(frame: str, horizontal_input: str) -> bool:
    """Whether the estimated attitude enters the horizontal force a map reads, with an
    accelerometer: the heading frame's ``full`` input R (m a + u e₃) turns the thrust
    vector u e₃ by the estimate, so a level error ε adds m g sin ε (0.2° on 6.5 kg:
    0.22 N); the body frame's (m a_x, m a_y) and the ``thrust-free`` input do not."""
    return frame == "heading" and horizontal_input == "full"


@dataclass(frozen=True)
class OffsetState:
    """The offset estimate b (N, map frame x and y), its covariance (2 × 2, N²), whether the
    heading spread lets it learn now, how many updates have moved it, the bound (N per
    axis, :attr:`OffsetParams.bound`) and whether a part of b (its flight constant or its
    wander) sits at the bound, away from where the filter started: the filter wanted more,
    its covariance does not know it was held, and the airframe's offset is beyond what its
    prior allows."""

    b: tuple[float, float]
    cov: tuple[tuple[float, float], tuple[float, float]]
    learning: bool
    updates: int
    bound_n: float
    at_bound: bool

    def report(self) -> dict[str, object]:
        """As the daemon's status and ``windd replay``'s offset.json give it: ``b_n`` (N,
        map frame x, y), ``sd_n`` its 1-σ per axis (N), ``learning``, ``updates``,
        ``bound_n`` and ``at_bound``."""
        return {"b_n": [round(x, 4) for x in self.b],
                "sd_n": [round(math.sqrt(max(self.cov[i][i], 0.0)), 4) for i in (0, 1)],
                "learning": self.learning, "updates": self.updates,
                "bound_n": round(self.bound_n, 4), "at_bound": self.at_bound}


_Reading = tuple[np.ndarray, np.ndarray, np.ndarray, float, float]
"""One measurement as :meth:`OffsetFilter.update` takes it: rows, y, J, σ, elapsed."""


class OffsetFilter:
    """The joint wind / offset Kalman filter (module doc). ``dt_s``: the tick."""

    __slots__ = ("_c", "_held", "_reread", "_s", "_shadow", "_snap", "_w", "b0", "learning",
                 "n_learnt", "p", "params", "x")

    def __init__(self, params: OffsetParams):
        self.params = params
        self.reset()

    def reset(self, b: tuple[float, float] = (0.0, 0.0),
              sd_n: tuple[float, float] | None = None) -> None:
        """Forget the wind and the wander; set the constant offset to ``b`` with SD ``sd_n``
        (default the prior)."""
        sd = self.params.prior_sd_n if sd_n is None else sd_n
        g = self.params.wander_sd_n
        self.x = np.array([math.nan, math.nan, b[0], b[1], 0.0, 0.0])
        self.b0 = np.array([b[0], b[1], 0.0, 0.0])   # where c and g start: the bound's centre
        self.p = np.diag([0.0, 0.0, sd[0] ** 2, sd[1] ** 2, g[0] ** 2, g[1] ** 2])
        self._c = self._s = self._w = 0.0
        self.learning = False
        self.n_learnt = 0
        self._forget_held()

    def _forget_held(self) -> None:
        self._held: list[tuple[_Reading, bool]] = []
        self._snap: tuple[np.ndarray, np.ndarray] | None = None
        self._shadow: tuple[np.ndarray, np.ndarray, int] | None = None
        self._reread = 0

    def heading(self, yaw: float, dt_s: float) -> None:
        """Advance the heading-spread window by one tick at ``yaw`` (rad)."""
        a = -math.expm1(-dt_s / self.params.heading_window_s)
        self._c += a * (math.cos(yaw) - self._c)
        self._s += a * (math.sin(yaw) - self._s)
        self._w += a * (1.0 - self._w)

    def set_heading_window(self, c: float, s: float, w: float) -> None:
        """The heading window's state (weighted sums of cos ψ, sin ψ and of 1), as
        :meth:`heading` leaves it (the batch path computes the window for every tick)."""
        self._c, self._s, self._w = float(c), float(s), float(w)

    @property
    def spread(self) -> float:
        """Heading spread 1 − |E[e^{iψ}]| of the window (0 … 1; 0 before any heading).
        The exponential window is normalised by its weight, so a window that has seen one
        heading only reads 0 however short it is."""
        if self._w <= 0.0:
            return 0.0
        return 1.0 - math.hypot(self._c, self._s) / self._w

    @property
    def b(self) -> tuple[float, float]:
        """The offset b = c + g (N)."""
        return float(self.x[2] + self.x[4]), float(self.x[3] + self.x[5])

    @property
    def cov_b(self) -> np.ndarray:
        """Covariance (2 × 2, N²) of b = c + g."""
        p = self.p
        return p[2:4, 2:4] + p[4:6, 4:6] + p[2:4, 4:6] + p[4:6, 2:4]

    def keep_offset(self, other: OffsetFilter) -> None:
        """Take ``other``'s offset state (c, g and their covariance), forget the wind."""
        self.x[2:] = other.x[2:]
        self.b0 = other.b0.copy()
        self.p[:] = 0.0
        self.p[2:, 2:] = other.p[2:, 2:]
        self.n_learnt = other.n_learnt
        self._forget_held()

    def state(self) -> OffsetState:
        c = self.cov_b
        bound = self.params.bound
        return OffsetState(self.b, ((float(c[0, 0]), float(c[0, 1])),
                                    (float(c[1, 0]), float(c[1, 1]))),
                           self.learning, self.n_learnt, bound,
                           bool(np.abs(self.x[2:6] - self.b0).max() >= bound * (1.0 - 1e-12)))

    def update(self, rows: np.ndarray, y: np.ndarray, jac: np.ndarray, meas_sd_m_s: float,
               elapsed_s: float) -> None:
        """One measurement y (2,) = rows · w + J b + noise (m/s; the map frame's airflow at
        the corrected force plus J b̂, minus the part the state does not hold): ``rows``
        (2, 2) the horizontal NED → map-frame rows, ``jac`` (2, 2) the map's Jacobian,
        ``meas_sd_m_s`` its residual σ per axis, ``elapsed_s`` since the last update.
        Below the heading spread the reading is held; from the first reading at it a second
        copy of the filter reads the held ones again with the offset free and takes over
        once it has caught up (module doc)."""
        reading = (np.array(rows, float), np.array(y, float), np.array(jac, float),
                   float(meas_sd_m_s), float(elapsed_s))
        self.learning = learn = self.spread >= self.params.min_heading_spread
        if self._shadow is None and self._snap is not None and learn:
            self._shadow = (self._snap[0].copy(), self._snap[1].copy(), 0)
            self._reread = len(self._held)
            self._held = [(r, True) for r, _ in self._held]
        if self._shadow is not None:
            self._held.append((reading, learn))
        elif not learn:
            if self._snap is None:
                self._snap = (self.x.copy(), self.p.copy())
            self._held.append((reading, False))
            if len(self._held) > max(1, round(self.params.heading_window_s
                                              / self.params.update_every_s)):
                self._snap = self._step(*self._snap, *self._held.pop(0))
        self.x, self.p = self._step(self.x, self.p, reading, learn)
        if learn:
            self.n_learnt += 1
        if self._shadow is not None:
            x, pm, k = self._shadow
            for held in self._held[k:k + REREAD_PER_UPDATE]:
                x, pm = self._step(x, pm, *held)
            k = min(k + REREAD_PER_UPDATE, len(self._held))
            if k < len(self._held):
                self._shadow = (x, pm, k)
            else:                                         # caught up: it takes over
                self.x, self.p = x, pm
                self.n_learnt += self._reread
                self._forget_held()

    def _step(self, x: np.ndarray, pm: np.ndarray, reading: _Reading, learn: bool
              ) -> tuple[np.ndarray, np.ndarray]:
        """The Kalman step of one held or new reading from state ``x`` (6,) and covariance
        ``pm`` (6, 6); ``learn`` False keeps the offset's gain at zero."""
        rows, y, jac, meas_sd_m_s, elapsed_s = reading
        p = self.params
        x, pm = x.copy(), pm.copy()
        b = x[2:4] + x[4:6]
        if not np.isfinite(x[0]):                         # first: the wind from this reading
            x[:2] = np.linalg.solve(rows, y - jac @ b)
            pm[:2, :2] = np.eye(2) * 4.0 ** 2
            pm[:2, 2:] = pm[2:, :2] = 0.0
        dt = max(elapsed_s, 0.0)
        phi = math.exp(-dt / p.wander_tau_s)
        f = np.eye(6)
        f[4, 4] = f[5, 5] = phi
        g = p.wander_sd_n
        q = np.diag([p.wind_walk_m_s ** 2 * dt, p.wind_walk_m_s ** 2 * dt,
                     p.offset_walk_n ** 2 * dt, p.offset_walk_n ** 2 * dt,
                     g[0] ** 2 * (1 - phi * phi), g[1] ** 2 * (1 - phi * phi)])
        x = f @ x
        pm = f @ pm @ f.T + q
        h = np.hstack([rows, jac, jac])                   # (2, 6)
        r = np.eye(2) * (meas_sd_m_s ** 2 + p.meas_floor_m_s ** 2)
        s = h @ pm @ h.T + r
        k = pm @ h.T @ np.linalg.inv(s)                   # (6, 2)
        if not learn:
            k[2:] = 0.0                                   # the offset is not observable now
        x = x + k @ (y - h @ x)
        ikh = np.eye(6) - k @ h
        pm = ikh @ pm @ ikh.T + k @ r @ k.T               # Joseph form: any gain stays valid
        bound = p.bound
        np.clip(x[2:6], self.b0 - bound, self.b0 + bound, out=x[2:6])
        return x, pm


def bias_sigma(jac: np.ndarray, cov_b: np.ndarray) -> float:
    """σ (m/s, per horizontal axis) of the airflow from an offset of covariance ``cov_b``
    (2 × 2, N²) through the map's Jacobian ``jac`` (2 × 2): √(tr(J P Jᵀ) / 2)."""
    return math.sqrt(max(float(np.trace(jac @ cov_b @ jac.T)) / 2.0, 0.0))


@dataclass(frozen=True)
class RotationTrim:
    """An offset found from a yaw rotation: ``b`` (N, map frame x, y), its covariance (N²),
    the wind meanwhile (m/s, NED) and the heading range covered (deg)."""

    b: tuple[float, float]
    cov: np.ndarray
    wind: tuple[float, float]
    heading_range_deg: float
    rms_m_s: float


def heading_range_deg(yaw: np.ndarray) -> float:
    """Total heading turned (deg) over a sequence of yaws (rad), unwrapped."""
    y = np.unwrap(np.asarray(yaw, float))
    return float(np.degrees(np.abs(y[-1] - y[0]))) if len(y) > 1 else 0.0


def solve_rotation(rows: np.ndarray, y: np.ndarray, jac: np.ndarray, yaw: np.ndarray,
                   meas_sd_m_s: float) -> RotationTrim:
    """Least squares of a constant horizontal wind and offset over a window of the filter's
    measurements y = rows · w + J b (:meth:`OffsetFilter.update`): ``rows`` (M, 2, 2),
    ``y`` (M, 2), ``jac`` (M, 2, 2), ``yaw`` (M,) rad — the filter's model with no random
    walk (a trim: a hover while the vehicle turns, in a steady wind). ``meas_sd_m_s`` is
    the floor of the residual that scales the covariance."""
    m = len(y)
    a = np.zeros((2 * m, 4))
    a[0::2, :2], a[1::2, :2] = rows[:, 0], rows[:, 1]
    a[0::2, 2:], a[1::2, 2:] = jac[:, 0], jac[:, 1]
    yy = np.asarray(y, float).reshape(-1)
    sol, *_ = np.linalg.lstsq(a, yy, rcond=None)
    resid = yy - a @ sol
    rms = float(np.sqrt(np.mean(resid**2))) if len(resid) else math.nan
    # Neighbouring samples share turbulence: scale the covariance by the residual, not by
    # the nominal noise alone.
    sd = max(rms, meas_sd_m_s)
    cov = np.linalg.pinv(a.T @ a) * sd**2
    return RotationTrim((float(sol[2]), float(sol[3])), cov[2:, 2:],
                        (float(sol[0]), float(sol[1])), heading_range_deg(yaw), rms)
