#!/usr/bin/env python3
"""The long fuzz run: random and mutated MAVLink frames, and frames with absurd field values
and timestamps, through the daemon's input path (parser → decoder → aligner → estimator →
WIND_COV encoding), checking its state after every tick.

Per round: 100 ticks of clean hover telemetry, 100 ticks of it mutated (bit flips, payload
bytes with a recomputed CRC, truncation, extension, wrong length byte, unknown ids, garbage,
splices, zeroed payloads) and ``--absurd`` frames of a used type with field values drawn
from NaN, ±Inf, huge, denormal, negative and absurd RPM, fields_updated = 0, and timestamps
repeated, stepped back and jumped forward. Any exception or non-finite state stops the run
(exit 1), as does a valid estimate beyond physical bounds (``valid_absurd``: |horizontal|
> 40 m/s or |vertical| > 10 m/s). Prints the counts (frames, rejections by kind, ticks,
valid ticks, valid_absurd) as a table and one JSON line.

    python tools/fuzz_inputs.py [--frames 2000000] [--seed 0]

The driver is this module's API (the tests import it): :class:`Pipeline` is a daemon built
from a config but never started (no socket is opened), fed through its public seam —
bytes through a ``MAVLink`` parser with ``robust_parsing`` as on a live link, the messages
into :meth:`Daemon.feed` (decoder, aligner, autopilot clock, reboot handling), the ticks
through :meth:`Daemon.tick` (alignment, ``WindEstimator.step``, WIND_COV encoding) on a
simulated local clock. After every tick :meth:`Pipeline.check_state` asserts that nothing
non-finite sits in the estimator's or the aligner's state, and that an estimate flagged
valid is finite. :class:`Hover` builds plausible telemetry frames (a hovering vehicle) in
bulk; :func:`mutate` corrupts frames as a bad link or a broken autopilot would (bit flips,
truncation, wrong length byte, unknown ids, spliced garbage — optionally re-CRC'd so the
mutated payload reaches the decoder); :func:`absurd_message` packs a message of a used type
with chosen field values (NaN, ±Inf, huge, denormal, negative) and timestamps.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import struct
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from windd.mavlink.dialect import dialect, encoder  # noqa: E402
from windd.schema import load  # noqa: E402
from windd.service.config import DaemonConfig  # noqa: E402
from windd.service.daemon import Daemon  # noqa: E402

VEHICLE = ROOT / "configs" / "vehicles" / "sim-m300.yaml"
MODEL = ROOT / "windd" / "data" / "sim-m300.npz"
SYSID, COMPID = 1, 1
TICK_US = 20_000

FLOAT_POOL = (0.0, -0.0, 1.0, -1.0, 9.80665, -9.80665, math.nan, -math.nan, math.inf,
              -math.inf, 3.4028234e38, -3.4028234e38, 1e30, -1e30, 1.4e-45, -1.4e-45,
              1.17549435e-38, 1e-300, 400.0, 400.1, -400.1, 150.0, 150.1, math.pi, 7.0)
"""Field values the structured fuzz draws from (float32-representable or ±Inf/NaN)."""
INT_POOL = (0, 1, -1, 65535, 65536, 2**31 - 1, -(2**31), 2**32 - 1, 100_000, 100_001, 9000)


def _mav() -> Any:
    return encoder(SYSID, COMPID)


def make_daemon() -> Daemon:
    """The daemon as ``windd run`` builds it (sim-m300 + shipped model, the autopilot link
    configured but never opened), not started."""
    cfg = load(DaemonConfig, {"vehicle": str(VEHICLE), "model": str(MODEL),
                              "autopilot": {"url": "tcp:127.0.0.1:9"},
                              "output": {"wind_cov_hz": 50}})
    return Daemon(cfg)


class Pipeline:
    """Feed bytes into a daemon on a simulated clock; check its state after every tick."""

    def __init__(self) -> None:
        self.d = make_daemon()
        self.parser = dialect().MAVLink(None)
        self.parser.robust_parsing = True
        self.local_us = 10_000_000_000
        self.next_tick_us = self.local_us + TICK_US
        self.frames_in = 0
        self.msgs: Counter[str] = Counter()
        self.ticks = 0
        self.valid = 0
        self.valid_absurd = 0
        """Valid estimates beyond physical bounds (|horizontal| > 40, |vertical| > 10 m/s)."""
        self.parse_errors = 0
        self.d.feed([heartbeat()], self.local_us)  # the vehicle is known from the start

    def feed(self, frames: list[bytes], dt_us: int = 4_000) -> None:
        """Each frame arrives ``dt_us`` after the previous; ticks run as the clock passes them.
        The default matches :class:`Hover`'s 5 frames per 20 ms of autopilot time, so the
        simulated local clock runs at the autopilot's rate (as two crystals do, to ppm)."""
        p, d = self.parser, self.d
        for fr in frames:
            self.frames_in += 1
            self.local_us += dt_us
            while self.local_us >= self.next_tick_us:
                self.tick()
            try:
                msgs = p.parse_buffer(fr) or []
            except Exception:  # as the autopilot link: counted, never escapes
                self.parse_errors += 1
                msgs = []
            for m in msgs:
                self.msgs[m.get_type()] += 1
            if msgs:
                d.feed(msgs, self.local_us)

    def tick(self) -> None:
        t = self.next_tick_us
        self.next_tick_us += TICK_US
        self.d.tick(t / 1e6)
        self.ticks += 1
        self.check_state()

    def check_state(self) -> None:
        """Nothing non-finite in the estimator's or the aligner's state; a valid estimate
        finite (and counted as absurd when beyond physical bounds)."""
        d = self.d
        bad = d.estimator.nonfinite_state() + d.aligner.nonfinite_state()
        assert not bad, bad
        est = d.latest.estimate
        if est is not None and est.valid:
            self.valid += 1
            assert all(math.isfinite(v) for v in (*est.wind_n, est.sigma_h, est.sigma_v)), est
            if math.hypot(est.wind_n[0], est.wind_n[1]) > 40.0 or abs(est.wind_n[2]) > 10.0:
                self.valid_absurd += 1

    def accounted(self) -> tuple[int, int]:
        """(messages the decoder saw, decoder accepted + rejected): they must be equal."""
        c = self.msgs
        handled_by_daemon = c["HEARTBEAT"] + c["COMMAND_ACK"]
        st = self.d.decoder.stats
        return (sum(c.values()) - handled_by_daemon - self.d.counters["rx_before_heartbeat"],
                st.total_accepted + st.total_rejected)


class Hover:
    """Plausible telemetry of a hovering M300 (what the sim's autopilot sends), in bulk."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.mav = _mav()
        self.mod = dialect()
        self.t_us = 5_000_000

    def frames(self, n_ticks: int, imu: bool = True) -> list[bytes]:
        """About 5 frames per 20 ms tick: IMU ×2, ATTITUDE, LOCAL_POSITION_NED, ESC
        (``imu=False``: no HIGHRES_IMU, as ArduPilot after a reboot until asked again)."""
        m, mav, r = self.mod, self.mav, self.rng
        out: list[bytes] = []
        for _ in range(n_ticks):
            t = self.t_us
            for k in range(2 if imu else 0):
                a = r.normal(0, 0.3, 3)
                out.append(m.MAVLink_highres_imu_message(
                    t + k * 10_000, a[0], a[1], -9.80665 + a[2], 0, 0, 0, 0, 0, 0, 1013.0,
                    0, 10.0, 25.0, 0x1A3F, 0).pack(mav))
            out.append(m.MAVLink_attitude_message(
                t // 1000, *r.normal(0, 0.02, 2), 0.3, 0, 0, 0).pack(mav))
            out.append(m.MAVLink_local_position_ned_message(
                t // 1000, 0, 0, -10, *r.normal(0, 0.05, 3)).pack(mav))
            rpm = [int(2400 + x) for x in r.normal(0, 30, 4)]  # sim-m300 hover
            out.append(m.MAVLink_esc_telemetry_1_to_4_message(
                [40] * 4, [2400] * 4, [1000] * 4, [0] * 4, rpm, [0] * 4).pack(mav))
            self.t_us += TICK_US
        return out


def heartbeat() -> bytes:
    m = dialect()
    return m.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3).pack(_mav())


def recrc(frame: bytearray) -> bytes:
    """Recompute a MAVLink 2 frame's CRC for its (possibly mutated) header and payload, so the
    parser accepts it and the decoder sees the mutated fields. Non-v2 frames unchanged."""
    from pymavlink.generator.mavcrc import x25crc

    if len(frame) < 12 or frame[0] != 0xFD:
        return bytes(frame)
    n = frame[1]
    body = frame[1:10 + n]
    if len(body) < 9 + n:
        return bytes(frame)
    msgid = frame[7] | frame[8] << 8 | frame[9] << 16
    info = dialect().mavlink_map.get(msgid)
    crc = x25crc(bytes(body))
    if info is not None:
        crc.accumulate(struct.pack("B", info.crc_extra))
    out = bytearray(frame[:10 + n])
    out += struct.pack("<H", crc.crc)
    return bytes(out)


MUTATIONS = ("flip", "payload_recrc", "truncate", "extend", "length", "msgid", "garbage",
             "splice", "zero_payload")


def mutate(frames: list[bytes], rng: np.random.Generator) -> tuple[list[bytes], Counter[str]]:
    """One mutation per frame (chosen at random from :data:`MUTATIONS`); counts per kind."""
    used: Counter[str] = Counter()
    out: list[bytes] = []
    kinds = rng.integers(0, len(MUTATIONS), len(frames))
    for fr, k in zip(frames, kinds, strict=True):
        kind = MUTATIONS[int(k)]
        used[kind] += 1
        b = bytearray(fr)
        if kind == "flip":
            for _ in range(int(rng.integers(1, 4))):
                b[int(rng.integers(0, len(b)))] ^= 1 << int(rng.integers(0, 8))
        elif kind == "payload_recrc" and len(b) > 12:
            n = b[1]
            for _ in range(int(rng.integers(1, 5))):
                i = 10 + int(rng.integers(0, max(1, n)))
                b[i] = int(rng.integers(0, 256))
            b = bytearray(recrc(b))
        elif kind == "truncate":
            b = b[: int(rng.integers(0, len(b)))]
        elif kind == "extend":
            b += bytes(rng.integers(0, 256, int(rng.integers(1, 40)), dtype=np.uint8))
        elif kind == "length" and len(b) > 12:
            b[1] = int(rng.integers(0, 256))
            b = bytearray(recrc(b))
        elif kind == "msgid" and len(b) > 12:
            mid = int(rng.integers(0, 1 << 24))
            b[7], b[8], b[9] = mid & 0xFF, (mid >> 8) & 0xFF, mid >> 16
            b = bytearray(recrc(b))
        elif kind == "garbage":
            b = bytearray(rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8))
            if rng.random() < 0.5:
                b[0] = 0xFD
        elif kind == "splice":
            cut = int(rng.integers(1, len(b)))
            b = b[:cut] + bytearray(frames[int(rng.integers(0, len(frames)))])[cut // 2:]
        elif kind == "zero_payload" and len(b) > 12:
            n = b[1]
            b[10:10 + n] = bytes(n)
            b = bytearray(recrc(b))
        out.append(bytes(b))
    return out, used


def _f32(x: float) -> float:
    """``x`` as struct 'f' can pack it (finite values beyond float32 become ±Inf)."""
    if math.isfinite(x) and abs(x) > 3.4028234e38:
        return math.copysign(math.inf, x)
    return x


def _u(x: int, bits: int) -> int:
    return x % (1 << bits)


def absurd_message(kind: str, t: int, f: list[float], i: list[int]) -> bytes:
    """Pack one message of ``kind`` with time ``t`` (µs) and field values from ``f``/``i``
    (cycled). Integer fields are wrapped into their wire range (the wire can carry no more);
    float fields carry whatever float32 can."""
    m, mav = dialect(), _mav()
    fv = [_f32(x) for x in f] or [0.0]

    def F(k: int) -> float:
        return fv[k % len(fv)]

    iv = i or [0]

    def I(k: int, bits: int) -> int:  # noqa: E743
        return _u(iv[k % len(iv)], bits)

    ms = _u(t // 1000, 32)
    if kind == "ATTITUDE":
        msg = m.MAVLink_attitude_message(ms, F(0), F(1), F(2), F(3), F(4), F(5))
    elif kind == "ATTITUDE_QUATERNION":
        msg = m.MAVLink_attitude_quaternion_message(ms, F(0), F(1), F(2), F(3), 0, 0, 0)
    elif kind == "HIGHRES_IMU":
        msg = m.MAVLink_highres_imu_message(_u(t, 64), F(0), F(1), F(2), 0, 0, 0, 0, 0, 0,
                                            0, 0, 0, 0, I(0, 16), 0)
    elif kind == "LOCAL_POSITION_NED":
        msg = m.MAVLink_local_position_ned_message(ms, F(0), F(1), F(2), F(3), F(4), F(5))
    elif kind == "ESC_TELEMETRY_1_TO_4":
        msg = m.MAVLink_esc_telemetry_1_to_4_message(
            [0] * 4, [0] * 4, [0] * 4, [0] * 4, [I(k, 16) for k in range(4)], [0] * 4)
    elif kind == "ESC_STATUS":
        rpm = [I(k, 32) - (1 << 31) if I(k, 32) >= 1 << 31 else I(k, 32) for k in range(4)]
        msg = m.MAVLink_esc_status_message(I(4, 8), _u(t, 64), rpm, [F(0)] * 4, [F(1)] * 4)
    elif kind == "SERVO_OUTPUT_RAW":
        msg = m.MAVLink_servo_output_raw_message(_u(t, 32), I(0, 8),
                                                 *[I(k, 16) for k in range(16)])
    elif kind == "SYSTEM_TIME":
        msg = m.MAVLink_system_time_message(_u(t, 64), ms)
    elif kind == "GLOBAL_POSITION_INT":
        msg = m.MAVLink_global_position_int_message(ms, 0, 0, I(0, 32) - (1 << 31), 0, 0, 0,
                                                    0, 0)
    elif kind == "HEARTBEAT":
        msg = m.MAVLink_heartbeat_message(I(0, 8), I(1, 8), 0, 0, 4, 3)
    elif kind == "COMMAND_ACK":
        msg = m.MAVLink_command_ack_message(511, I(0, 8), 0, 0, 0, 0)
    else:
        raise ValueError(kind)
    return msg.pack(mav)


ABSURD_KINDS = ("ATTITUDE", "ATTITUDE_QUATERNION", "HIGHRES_IMU", "LOCAL_POSITION_NED",
                "ESC_TELEMETRY_1_TO_4", "ESC_STATUS", "SERVO_OUTPUT_RAW", "SYSTEM_TIME",
                "GLOBAL_POSITION_INT", "HEARTBEAT", "COMMAND_ACK")

TIME_STEPS_US = (0, 1, 10_000, -1, -10_000, -999_999, -1_000_001, -10**9, 10**9, 10**12,
                 2**32 * 1000, 2**63, 2**64 - 1, -2**40)
"""Timestamp moves the structured fuzz applies (µs): repeats, small and large steps back
(reboot threshold ±1), huge jumps forward, wrap-around values."""


def run_bulk(n_frames: int, seed: int = 0, pipeline: Pipeline | None = None) -> dict[str, Any]:
    """Plausible hover telemetry with every other batch mutated, ``n_frames`` in all."""
    rng = np.random.default_rng(seed)
    pl = pipeline or Pipeline()
    hover = Hover(seed)
    used: Counter[str] = Counter()
    pl.feed([heartbeat()])
    while pl.frames_in < n_frames:
        clean = hover.frames(100)
        pl.feed(clean)
        bad, u = mutate(hover.frames(100), rng)
        used.update(u)
        pl.feed(bad)
    return {"frames": pl.frames_in, "mutations": dict(used)}


def summary(pl: Pipeline) -> dict[str, Any]:
    """What the pipeline saw, for reports: frames, messages, rejections by kind, ticks."""
    d = pl.d
    seen, counted = pl.accounted()
    return {
        "frames": pl.frames_in,
        "messages_parsed": sum(pl.msgs.values()),
        "bad_data": pl.msgs["BAD_DATA"],
        "decoder_seen": seen,
        "decoder_counted": counted,
        "decoder_accepted": d.decoder.stats.total_accepted,
        "decoder_rejected": dict(d.decoder.stats.rejected),
        "aligner_dropped": dict(d.aligner.dropped),
        "parse_errors": pl.parse_errors,
        "reboots": d.decoder.stats.reboots,
        "ticks": pl.ticks,
        "valid_ticks": pl.valid,
        "valid_absurd": pl.valid_absurd,
        "invalid_reasons": dict(d.invalid_reasons),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=2_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--absurd", type=int, default=50, help="absurd-value frames per round")
    a = ap.parse_args(argv)

    from windd.service.logsetup import setup_logging

    setup_logging("error", "json", stream=io.StringIO())
    rng = np.random.default_rng(a.seed)
    pl = Pipeline()
    hover = Hover(a.seed)
    mutations: dict[str, int] = {}
    absurd = 0
    t0 = time.perf_counter()
    pl.feed([heartbeat()])
    try:
        while pl.frames_in < a.frames:
            pl.feed(hover.frames(100))
            bad, used = mutate(hover.frames(100), rng)
            for k, v in used.items():
                mutations[k] = mutations.get(k, 0) + v
            pl.feed(bad)
            for _ in range(a.absurd):
                kind = ABSURD_KINDS[int(rng.integers(len(ABSURD_KINDS)))]
                fl = [FLOAT_POOL[int(i)] if rng.random() < 0.7 else float(np.float32(x))
                      for i, x in zip(rng.integers(0, len(FLOAT_POOL), 6),
                                      rng.normal(0, 1e3, 6), strict=True)]
                ints = [INT_POOL[int(i)] for i in rng.integers(0, len(INT_POOL), 5)]
                dt = TIME_STEPS_US[int(rng.integers(len(TIME_STEPS_US)))]
                pl.feed([absurd_message(kind, hover.t_us + dt, fl, ints)], dt_us=0)
                pl.feed(hover.frames(int(rng.integers(0, 3))))
                absurd += 1
    except Exception as exc:  # the finding: report and fail
        print(f"FAILED after {pl.frames_in} frames: {type(exc).__name__}: {exc}",
              file=sys.stderr)
        raise
    s = summary(pl)
    s.update(mutations=mutations, absurd_frames=absurd,
             wall_s=round(time.perf_counter() - t0, 1))
    assert s["decoder_seen"] == s["decoder_counted"]
    for k, v in s.items():
        print(f"{k:<18} {v}")
    print(json.dumps(s))
    return 0 if s["valid_absurd"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
