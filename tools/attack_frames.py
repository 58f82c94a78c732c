"""What the attacks of tools/attack.py send: frame sources ``frames(elapsed_s) -> [bytes]``
called every 20 ms by a sender on its own UDP socket (another address than the vehicle's).

The attacker spoofs the vehicle's ids (system 1, component 1) and, where a timestamp is
needed, knows the vehicle's clock (``now_us()``: it eavesdrops on the downlink) — the worst
case short of breaking MAVLink signing.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from fuzz_inputs import FLOAT_POOL, INT_POOL, Hover, absurd_message, mutate
from udp_tools import FrameSource, second_vehicle

from windd.mavlink.dialect import dialect, encoder

Clock = Callable[[], int | None]
"""The vehicle's latest autopilot time (µs), or None before any is known."""
USED = ("ATTITUDE", "HIGHRES_IMU", "LOCAL_POSITION_NED", "ESC_TELEMETRY_1_TO_4")


ABSURD_FLOATS = tuple(x for x in FLOAT_POOL if not abs(x) <= 50.0)
"""Field values beyond every physical limit (NaN, ±Inf, 3.4e38, 400 m/s², 150 m/s, …)."""
ABSURD_INTS = tuple(i for i in INT_POOL if not 0 <= i <= 12_000)
"""Integer field values beyond any rotor speed the vehicle reaches (65 535 RPM, …)."""


def junk_flood(now_us: Clock, seed: int = 0, per_tick: int = 10, plausible: bool = True
               ) -> FrameSource:
    """``per_tick`` datagrams every 20 ms (500/s): random bytes, plausible frames with bytes
    changed and their CRC recomputed (bit flips, truncation, wrong lengths, unknown ids, …),
    and frames of every used type with absurd values (NaN, ±Inf, 3.4e38, 400 m/s², 65 535
    RPM, …) stamped around the vehicle's present. ``plausible=False`` (for a flood from the
    vehicle's own address): no re-CRC'd frames, and only values beyond the physical limits —
    values inside them from the vehicle's address are a spoof no check can tell from the
    vehicle's own (MAVLink signing can)."""
    rng = np.random.default_rng(seed)
    hover = Hover(seed)
    floats, ints = (FLOAT_POOL, INT_POOL) if plausible else (ABSURD_FLOATS, ABSURD_INTS)

    def frames(el: float) -> list[bytes]:
        t = now_us()
        if t is None:
            return []
        hover.t_us = t
        out: list[bytes] = []
        for _ in range(per_tick):
            r = rng.random()
            if r < 0.4:
                out.append(bytes(rng.integers(0, 256, int(rng.integers(1, 280)),
                                              dtype=np.uint8)))
            elif r < 0.7 and plausible:
                out += mutate(hover.frames(1)[:1], rng)[0]
            else:
                kind = ("ATTITUDE", "HIGHRES_IMU", "LOCAL_POSITION_NED", "ESC_TELEMETRY_1_TO_4",
                        "ESC_STATUS")[int(rng.integers(5))]
                fl = [floats[int(i)] for i in rng.integers(0, len(floats), 6)]
                iv = [ints[int(i)] for i in rng.integers(0, len(ints), 5)]
                if kind == "HIGHRES_IMU":
                    iv[0] = 0x1A3F  # the accelerometer bits set: the values are read
                dt = int(rng.choice([-20_000, 0, 5_000, 20_000, 200_000]))
                out.append(absurd_message(kind, t + dt, fl, iv))
        return out

    return frames


def esc_rpm_spoof(rpms: tuple[int, ...] = (65535, 20000)) -> FrameSource:
    """ESC_TELEMETRY_1_TO_4 with absurd rotor speeds at 50 Hz (no timestamp: the decoder
    stamps ESC telemetry with the link's time)."""
    m, mav = dialect(), encoder(1, 1)
    k = [0]

    def frames(el: float) -> list[bytes]:
        k[0] += 1
        rpm = rpms[k[0] % len(rpms)]
        return [m.MAVLink_esc_telemetry_1_to_4_message([40] * 4, [2400] * 4, [1000] * 4,
                                                       [0] * 4, [rpm] * 4, [0] * 4).pack(mav)]

    return frames


def velocity_spoof(now_us: Clock, vx: float = 50.0) -> FrameSource:
    """LOCAL_POSITION_NED at the vehicle's present time with vx = 50 m/s, every 20 ms."""
    m, mav = dialect(), encoder(1, 1)

    def frames(el: float) -> list[bytes]:
        t = now_us()
        if t is None:
            return []
        return [m.MAVLink_local_position_ned_message((t + 5_000) // 1000, 0, 0, -3, vx, 0.0,
                                                     0.0).pack(mav)]

    return frames


def heartbeat_hijack(system_id: int = 9) -> FrameSource:
    """A quadrotor autopilot's HEARTBEAT from another system, once a second."""
    m, mav = dialect(), encoder(system_id, 1)
    last = [-1.0]

    def frames(el: float) -> list[bytes]:
        if el - last[0] < 1.0:
            return []
        last[0] = el
        return [m.MAVLink_heartbeat_message(2, 3, 217, 4, 4, 3).pack(mav)]

    return frames


def another_vehicle(system_id: int = 9) -> FrameSource:
    """A second vehicle with its own clock (3 s after its boot) and full telemetry."""
    return second_vehicle(system_id, boot_s=3.0)


def time_outliers(now_us: Clock, seed: int = 0) -> FrameSource:
    """Every 0.5 s one frame of a used type (taking turns) stamped 0.9 s in the future; every
    2 s a burst of three frames of three streams stamped 5 s back."""
    rng = np.random.default_rng(seed)
    vals = {"ATTITUDE": [0.01, -0.02, 0.3], "HIGHRES_IMU": [0.0, 0.0, -9.8],
            "LOCAL_POSITION_NED": [0.0, 0.0, -3.0], "ESC_TELEMETRY_1_TO_4": []}
    state = {"k": 0, "ahead": -1.0, "back": -1.0}

    def frames(el: float) -> list[bytes]:
        t = now_us()
        if t is None:
            return []
        out = []
        if el - state["ahead"] >= 0.5:
            state["ahead"] = el
            kind = ("ATTITUDE", "HIGHRES_IMU", "LOCAL_POSITION_NED")[state["k"] % 3]
            state["k"] += 1
            out.append(absurd_message(kind, t + 900_000, vals[kind], [0x1A3F]))
        if el - state["back"] >= 2.0:
            state["back"] = el
            back = t - 5_000_000 + int(rng.integers(0, 1000))
            out += [absurd_message(k, back + 1000 * i, vals[k], [0x1A3F])
                    for i, k in enumerate(("ATTITUDE", "HIGHRES_IMU", "LOCAL_POSITION_NED"))]
        return out

    return frames
