"""A motion-capture lab's log of a flight, in windd's CSV schema (windd/logs/csv_log.py).

``flight.csv`` — ``time_s,qw,qx,qy,qz,vn,ve,vd,thrust_n`` at the recorder's rate (50 Hz),
no accelerometer (windd derives it from the velocity):

* ``q``: the marker rigid body's attitude, body→NED. The marker frame is the airframe's
  body frame turned by its fixed misalignment (``Airframe.mocap_misalign_deg``, tenths of a
  degree, the same on every flight: nobody places a marker set exactly on the thrust axis),
  plus white orientation noise (``MocapSpec.att_noise_deg`` per axis).
* ``v``: NED velocity as a mocap system derives it, the backward difference of successive
  marker positions (white position noise ``pos_noise_m``), so half a sample of lag.
* ``thrust_n``: the collective thrust the controller *commanded* (N, through the nominal
  thrust curve), as the lab's controller log has it — not what the rotors delivered.

``wind_nominal.csv`` — ``time_s,wind_n,wind_e,wind_d``: the fan array's set speed along its
axis (spin-up ramp included), the only wind truth such a lab has.

Times are the autopilot's time since boot in s (the tlog's and truth.csv's time base).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from windd.core.frames import euler_to_quat
from windd.sim.csv_recorder import CsvRecorder

FLIGHT_CSV_COLUMNS = "time_s,qw,qx,qy,qz,vn,ve,vd,thrust_n"
WIND_NOMINAL_COLUMNS = "time_s,wind_n,wind_e,wind_d"


@dataclass(frozen=True)
class MocapSpec:
    """The lab's motion-capture levels: ``rate_hz`` of the log, white orientation noise
    (deg, 1-σ per axis) and marker-position noise (m, 1-σ per axis)."""

    rate_hz: float = 50.0
    att_noise_deg: float = 0.03
    pos_noise_m: float = 0.00015


def _qmul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


class MocapSampler:
    """Rows of flight.csv and wind_nominal.csv from a SimVehicle-like ``vehicle`` (its
    ``dyn``, ``controller``, ``setup.wind``, ``airframe``, ``key``); call :meth:`sample`
    at the log's times. The first call only primes the velocity difference."""

    def __init__(self, vehicle: Any, spec: MocapSpec | None = None) -> None:
        self.v = vehicle
        self.spec = spec or MocapSpec()
        d2r = math.pi / 180
        r, p, y = (a * d2r for a in vehicle.airframe.mocap_misalign_deg)
        self.q_bm = euler_to_quat(r, p, y)  # marker frame M in body B
        self.rng = vehicle.key.rng("mocap")
        self._prev: tuple[int, np.ndarray] | None = None

    def marker_pos(self) -> np.ndarray:
        d = self.v.dyn
        return np.array([d.pn, d.pe, d.pd]) + self.rng.standard_normal(3) * self.spec.pos_noise_m

    def sample(self) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """(flight.csv row, wind_nominal.csv row) at the vehicle's present time, or None on
        the first call."""
        v, d = self.v, self.v.dyn
        t_us = int(v.time_us)
        p = self.marker_pos()
        prev, self._prev = self._prev, (t_us, p)
        if prev is None or t_us <= prev[0]:
            return None  # first sample, or the autopilot clock restarted: prime again
        vel = (p - prev[1]) / ((t_us - prev[0]) / 1e6)
        s = self.spec.att_noise_deg * math.pi / 180
        n = self.rng.standard_normal(3) * s
        q = _qmul(_qmul((d.qw, d.qx, d.qy, d.qz), self.q_bm),
                  (1.0, 0.5 * n[0], 0.5 * n[1], 0.5 * n[2]))
        k = 1.0 / math.sqrt(sum(c * c for c in q))
        q = tuple(c * k for c in q)
        if q[0] < 0:
            q = tuple(-c for c in q)
        w = v.setup.wind
        u = float(np.interp(d.t, w.knots_t, w.knots_speed))
        th = math.radians(w.towards_deg)
        t_s = t_us / 1e6
        row = (t_s, *q, *vel, float(v.controller.thrust_cmd_n))
        return row, (t_s, u * math.cos(th), u * math.sin(th), 0.0)


class MocapLog:
    """flight.csv and wind_nominal.csv in ``out_dir`` (see module doc)."""

    def __init__(self, vehicle: Any, out_dir: Path, spec: MocapSpec | None = None) -> None:
        self.sampler = MocapSampler(vehicle, spec)
        self.interval_us = max(1, round(1e6 / self.sampler.spec.rate_hz))
        self.flight = CsvRecorder(out_dir / "flight.csv", FLIGHT_CSV_COLUMNS, "%.7f")
        self.wind = CsvRecorder(out_dir / "wind_nominal.csv", WIND_NOMINAL_COLUMNS)

    def record(self) -> None:
        rows = self.sampler.sample()
        if rows is not None:
            self.flight.add(rows[0])
            self.wind.add(rows[1])

    def flush(self) -> None:
        self.flight.flush()
        self.wind.flush()

    def close(self) -> None:
        self.flight.close()
        self.wind.close()
