"""Wind field: mean schedule, Dryden turbulence frozen in the mean flow, gusts, shear.

Wind is A_w in NED, m/s, "towards" (DESIGN.md). The field at time t and position p is

    along   = U(t)·s(h) + σ_u(t)·ũ(ξ, y) + g_u(ξ)
    lateral =             σ_v(t)·ṽ(ξ, y)
    down    = W₀        + σ_w(t)·w̃(ξ, y) + g_w(ξ)

rotated from (along, lateral) into NED by the mean direction ``towards_deg``. A fan
array's mild non-uniformity multiplies U: (1 + d·a)(1 + c·(h − h_ref)²), with a the
along-wind coordinate (m, 0 at the origin), d ``decay_per_m`` (a jet slowing downstream)
and c ``core_per_m2`` (c < 0: fastest at the array's centre height). Taylor's
frozen-turbulence hypothesis: the unit-variance Dryden fields ũ, ṽ, w̃ are functions of the
along-wind coordinate ξ = X(t) − p·û, with X(t) = ∫ max(U, u_adv_min) dt the advected
distance, so a point downwind sees the same eddies later, and the temporal spectrum at a
fixed point is the Dryden spectrum at airspeed U. Lateral variation: independent lanes
of turbulence every L_lat metres across the wind; between lanes j and j+1 the field is
cos(πf/2)·lane_j + sin(πf/2)·lane_{j+1} (f the fractional position), which keeps the
variance, gives a correlation cos(πΔy/(2 L_lat)) for points Δy < L_lat apart in one cell,
and decorrelates points more than 2 L_lat apart (lanes cover ±``lateral_range_m``).
Gusts are 1 − cos ramps in ξ (coherent across lanes). Mean speed follows a
power-law shear s(h) = (h/h_ref)^α with h = −p_down.

Dryden spatial spectra (one-sided, per rad/m) with scale L and σ = 1:
Φ_u(Ω) = (2L/π) / (1 + (LΩ)²),  Φ_v(Ω) = (L/π)(1 + 3(LΩ)²) / (1 + (LΩ)²)²  (w as v).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal


@dataclass(frozen=True)
class Gust:
    """A 1 − cos gust whose leading edge passes the origin at ``t_s``; ``length_m`` along
    the wind; amplitudes (m/s) added to the along-wind and down components."""

    t_s: float
    amplitude_mps: float
    length_m: float
    vertical_mps: float = 0.0


@dataclass(frozen=True)
class WindSpec:
    """Wind of a scenario. ``knots_t``/``knots_speed``: piecewise-linear mean horizontal
    speed (s, m/s); ``towards_deg``: direction the air moves to, clockwise from north;
    ``vertical_mps``: mean down component (NED, + = sinking air); ``sigma``: absolute
    turbulence σ (u, v, w) m/s; ``intensity``: extra σ per m/s of mean speed (tunnels);
    ``lengths_m``: Dryden scales (L_u, L_v, L_w); ``decay_per_m``, ``core_per_m2``: the
    mean speed's non-uniformity (module doc; 1/m, 1/m²)."""

    knots_t: tuple[float, ...] = (0.0,)
    knots_speed: tuple[float, ...] = (0.0,)
    towards_deg: float = 0.0
    vertical_mps: float = 0.0
    sigma: tuple[float, float, float] = (0.0, 0.0, 0.0)
    intensity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    lengths_m: tuple[float, float, float] = (67.0, 67.0, 10.0)
    gusts: tuple[Gust, ...] = ()
    lateral_coherence_m: float = 12.0
    lateral_range_m: float = 80.0
    shear_alpha: float = 0.0
    ref_height_m: float = 3.0
    u_adv_min: float = 1.0
    decay_per_m: float = 0.0
    core_per_m2: float = 0.0

    @property
    def still(self) -> bool:
        return (max(self.knots_speed) == 0.0 and min(self.knots_speed) == 0.0
                and self.vertical_mps == 0.0 and max(self.sigma) == 0.0 and not self.gusts)


def dryden_psd(kind: str, omega: np.ndarray, sigma: float, length: float, speed: float
               ) -> np.ndarray:
    """One-sided temporal Dryden PSD ((m/s)² per rad/s) at a fixed point, airspeed
    ``speed`` m/s; ``kind`` 'u' or 'v'/'w'."""
    big = np.asarray(omega) * length / speed
    if kind == "u":
        return sigma**2 * (2 * length / (math.pi * speed)) / (1 + big**2)
    return sigma**2 * (length / (math.pi * speed)) * (1 + 3 * big**2) / (1 + big**2) ** 2


def dryden_series(kind: str, n: int, dxi: float, length: float,
                  rng: np.random.Generator) -> np.ndarray:
    """Unit-σ Dryden field sampled every ``dxi`` m, ``n`` samples, by filtering white noise
    through the (bilinear-discretised) shaping filter; a warm-up of 10 L is discarded."""
    lam = length
    if kind == "u":
        b, a = [math.sqrt(2 * lam / math.pi)], [lam, 1.0]
    else:
        b, a = [math.sqrt(lam / math.pi) * math.sqrt(3) * lam, math.sqrt(lam / math.pi)], \
               [lam * lam, 2 * lam, 1.0]
    bd, ad = signal.bilinear(b, a, fs=1.0 / dxi)
    warm = int(10 * lam / dxi) + 10
    noise = rng.standard_normal(n + warm) * math.sqrt(math.pi / dxi)
    return signal.lfilter(bd, ad, noise)[warm:]


class WindField:
    """The wind of one scenario over ``duration_s`` (see module doc). :meth:`at` is the
    scalar physics-rate path; :meth:`at_batch` the vectorised one (same numbers)."""

    DT_GRID = 0.05
    DXI = 0.2

    def __init__(self, spec: WindSpec, duration_s: float,
                 seed: np.random.SeedSequence | int, margin_m: float = 400.0) -> None:
        """``seed``: the flight's "wind" stream (FlightKey.sequence("wind")); an int gives a
        field of its own (tests, analysis)."""
        self.spec = spec
        if not isinstance(seed, np.random.SeedSequence):
            seed = np.random.SeedSequence([seed, 0x57111D])
        rng = np.random.default_rng(seed)
        n_t = math.ceil((duration_s + 10.0) / self.DT_GRID) + 2
        self.t_grid = np.arange(n_t) * self.DT_GRID
        u = np.interp(self.t_grid, spec.knots_t, spec.knots_speed)
        adv = np.maximum(u, spec.u_adv_min)
        x = np.concatenate([[0.0], np.cumsum(0.5 * (adv[1:] + adv[:-1]) * self.DT_GRID)])
        self.g_u, self.g_x = u, x
        self.g_s = [spec.sigma[k] + spec.intensity[k] * u for k in range(3)]
        self.xi0 = -margin_m
        n_x = math.ceil((x[-1] + 2 * margin_m) / self.DXI) + 2
        self.xi_grid = self.xi0 + np.arange(n_x) * self.DXI
        turbulent = max(spec.sigma) > 0 or max(spec.intensity) > 0
        kinds = ("u", "v", "w")
        n_lanes = max(2, 2 * math.ceil(spec.lateral_range_m / spec.lateral_coherence_m))
        self.n_lanes = n_lanes
        self.lane_c = n_lanes // 2
        if turbulent:
            self.lanes = [[dryden_series(k, n_x, self.DXI, spec.lengths_m[i], rng)
                           for i, k in enumerate(kinds)] for _ in range(n_lanes)]
        else:
            zero = np.zeros(n_x)
            self.lanes = [[zero, zero, zero] for _ in range(n_lanes)]
        gu = np.zeros(n_x)
        gw = np.zeros(n_x)
        for g in spec.gusts:
            xs = float(np.interp(g.t_s, self.t_grid, x))
            d = self.xi_grid - xs
            inside = (d >= 0) & (d <= g.length_m)
            shape = 0.5 * (1 - np.cos(2 * math.pi * d[inside] / g.length_m))
            gu[inside] += g.amplitude_mps * shape
            gw[inside] += g.vertical_mps * shape
        self.gust_u, self.gust_w = gu, gw
        th = math.radians(spec.towards_deg)
        self.cos_th, self.sin_th = math.cos(th), math.sin(th)
        self.inv_lat = 1.0 / spec.lateral_coherence_m
        # Python lists: scalar indexing of lists is several times faster than of arrays.
        self._tl = [u.tolist(), x.tolist(), *(s.tolist() for s in self.g_s)]
        self._ll = [[c.tolist() for c in lane] for lane in self.lanes]
        self._gl = [gu.tolist(), gw.tolist()]
        self._nt = n_t
        self._nx = n_x
        self.still = spec.still
        self.nonuniform = bool(spec.decay_per_m or spec.core_per_m2)
        if self.still:
            self.at = self._at_still  # type: ignore[method-assign]

    @staticmethod
    def _at_still(t: float, pn: float, pe: float, pd: float) -> tuple[float, float, float]:
        return 0.0, 0.0, 0.0

    def _lane_weights(self, lat: float) -> tuple[float, float, int, int]:
        """Weights and indices of the two lanes around cross-wind coordinate ``lat`` m."""
        gl = lat * self.inv_lat + self.lane_c
        la = math.floor(gl)
        if la < 0:
            la = 0
        elif la > self.n_lanes - 2:
            la = self.n_lanes - 2
        f = gl - la
        if f < 0.0:
            f = 0.0
        elif f > 1.0:
            f = 1.0
        phi = 0.5 * math.pi * f
        return math.cos(phi), math.sin(phi), la, la + 1

    def at(self, t: float, pn: float, pe: float, pd: float) -> tuple[float, float, float]:
        """Wind (N, E, D) m/s at time ``t`` s (scenario time) and NED position (m)."""
        fi = t * 20.0  # 1 / DT_GRID
        i = int(fi)
        if i > self._nt - 2:
            i = self._nt - 2
        f = fi - i
        ul, xl, sul, svl, swl = self._tl
        u = ul[i] + f * (ul[i + 1] - ul[i])
        x = xl[i] + f * (xl[i + 1] - xl[i])
        su = sul[i] + f * (sul[i + 1] - sul[i])
        sv = svl[i] + f * (svl[i + 1] - svl[i])
        sw = swl[i] + f * (swl[i + 1] - swl[i])
        c, s = self.cos_th, self.sin_th
        along = pn * c + pe * s
        lat = pe * c - pn * s
        fj = (x - along - self.xi0) * 5.0  # 1 / DXI
        j = int(fj)
        if j < 0:
            j = 0
        elif j > self._nx - 2:
            j = self._nx - 2
        g = fj - j
        cp, sp, la, lb = self._lane_weights(lat)
        au, av, aw = self._ll[la]
        bu, bv, bw = self._ll[lb]
        gul, gwl = self._gl
        j1 = j + 1
        tu = cp * (au[j] + g * (au[j1] - au[j])) + sp * (bu[j] + g * (bu[j1] - bu[j]))
        tv = cp * (av[j] + g * (av[j1] - av[j])) + sp * (bv[j] + g * (bv[j1] - bv[j]))
        tw = cp * (aw[j] + g * (aw[j1] - aw[j])) + sp * (bw[j] + g * (bw[j1] - bw[j]))
        spec = self.spec
        if spec.shear_alpha:
            h = -pd if pd < -0.5 else 0.5
            u *= (h / spec.ref_height_m) ** spec.shear_alpha
        if self.nonuniform:
            dh = -pd - spec.ref_height_m
            u *= (1.0 + spec.decay_per_m * along) * (1.0 + spec.core_per_m2 * dh * dh)
        w_al = u + su * tu + gul[j] + g * (gul[j1] - gul[j])
        w_lat = sv * tv
        w_d = spec.vertical_mps + sw * tw + gwl[j] + g * (gwl[j1] - gwl[j])
        return c * w_al - s * w_lat, s * w_al + c * w_lat, w_d

    def at_batch(self, t: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Vectorised :meth:`at`: times (N,) s, positions (N, 3) NED m → wind (N, 3)."""
        t = np.asarray(t, float)
        p = np.broadcast_to(np.asarray(p, float), (len(t), 3))
        if self.still:
            return np.zeros((len(t), 3))
        u = np.interp(t, self.t_grid, self.g_u)
        x = np.interp(t, self.t_grid, self.g_x)
        su, sv, sw = (np.interp(t, self.t_grid, s) for s in self.g_s)
        c, s = self.cos_th, self.sin_th
        along = p[:, 0] * c + p[:, 1] * s
        lat = p[:, 1] * c - p[:, 0] * s
        xi = np.clip(x - along, self.xi_grid[0], self.xi_grid[-1])
        gl = lat * self.inv_lat + self.lane_c
        la = np.clip(np.floor(gl).astype(int), 0, self.n_lanes - 2)
        phi = 0.5 * np.pi * np.clip(gl - la, 0.0, 1.0)
        cp, sp = np.cos(phi), np.sin(phi)
        comps = []
        for k in range(3):
            vals = np.stack([np.interp(xi, self.xi_grid, lane[k]) for lane in self.lanes])
            idx = np.arange(len(t))
            comps.append(cp * vals[la, idx] + sp * vals[la + 1, idx])
        tu, tv, tw = comps
        spec = self.spec
        if spec.shear_alpha:
            h = np.where(p[:, 2] < -0.5, -p[:, 2], 0.5)
            u = u * (h / spec.ref_height_m) ** spec.shear_alpha
        if self.nonuniform:
            dh = -p[:, 2] - spec.ref_height_m
            u = u * (1.0 + spec.decay_per_m * along) * (1.0 + spec.core_per_m2 * dh * dh)
        w_al = u + su * tu + np.interp(xi, self.xi_grid, self.gust_u)
        w_lat = sv * tv
        w_d = spec.vertical_mps + sw * tw + np.interp(xi, self.xi_grid, self.gust_w)
        return np.stack([c * w_al - s * w_lat, s * w_al + c * w_lat, w_d], axis=-1)
