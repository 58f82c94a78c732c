#!/usr/bin/env python3
"""A light MAVLink telemetry source for load and soak runs: a hovering vehicle at N × the
nominal rates, served like SITL on ``tcpin:127.0.0.1:PORT``.

The full simulator (physics at 400 Hz, sensor models) cannot itself produce 10× the nominal
rates in real time on a small machine, and its CPU would compete with the daemon being
measured; this source packs plausible hover telemetry (the same frames as
tests/hardening/fuzzing.py ``Hover``: HIGHRES_IMU, ATTITUDE, LOCAL_POSITION_NED,
ESC_TELEMETRY_1_TO_4, HEARTBEAT 1 Hz) stamped with a live autopilot clock, answers
SET_MESSAGE_INTERVAL / REQUEST_MESSAGE with COMMAND_ACK (it keeps its own rates), and reports
every second on stderr, as JSON: frames sent, the socket's unsent backlog (bytes, SIOCOUTQ —
the queue between this source and the daemon) and the largest backlog so far.

    python tools/load_source.py --factor 10 [--seconds 70]
"""

from __future__ import annotations

import argparse
import fcntl
import json
import select
import socket
import struct
import sys
import termios
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

NOMINAL_HZ = {"HIGHRES_IMU": 100.0, "ATTITUDE": 50.0, "LOCAL_POSITION_NED": 30.0,
              "ESC_TELEMETRY_1_TO_4": 50.0}
"""The realistic input rates of a flight controller's telemetry; ``--factor`` multiplies them."""
SIOCOUTQ = getattr(termios, "TIOCOUTQ", 0x5411)


def _backlog(sock: socket.socket) -> int:
    buf = fcntl.ioctl(sock.fileno(), SIOCOUTQ, struct.pack("i", 0))
    return struct.unpack("i", buf)[0]


def serve(factor: float, seconds: float, seed: int = 0) -> int:
    import numpy as np

    from windd.mavlink.dialect import dialect, encoder

    m = dialect()
    mav = encoder(1, 1)
    rng = np.random.default_rng(seed)
    srv = socket.socket()
    srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    srv.bind(("127.0.0.1", 0))
    srv.listen(1)
    print(json.dumps({"port": srv.getsockname()[1]}), file=sys.stderr, flush=True)
    conn, _ = srv.accept()
    conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    parser = m.MAVLink(None)
    parser.robust_parsing = True
    t0 = time.monotonic()
    boot_us = 5_000_000
    periods = {k: 1.0 / (hz * factor) for k, hz in NOMINAL_HZ.items()}
    periods["HEARTBEAT"] = 1.0
    due = dict.fromkeys(periods, t0)
    sent = 0
    max_backlog = 0
    last_report = t0

    def frame(kind: str, t_us: int) -> bytes:
        if kind == "HIGHRES_IMU":
            a = rng.normal(0, 0.3, 3)
            msg = m.MAVLink_highres_imu_message(t_us, a[0], a[1], -9.80665 + a[2], 0, 0, 0, 0,
                                                0, 0, 1013.0, 0, 10.0, 25.0, 0x1A3F, 0)
        elif kind == "ATTITUDE":
            r, p = rng.normal(0, 0.02, 2)
            msg = m.MAVLink_attitude_message(t_us // 1000, r, p, 0.3, 0, 0, 0)
        elif kind == "LOCAL_POSITION_NED":
            msg = m.MAVLink_local_position_ned_message(t_us // 1000, 0, 0, -10,
                                                       *rng.normal(0, 0.05, 3))
        elif kind == "ESC_TELEMETRY_1_TO_4":
            rpm = [int(2400 + x) for x in rng.normal(0, 30, 4)]  # sim-m300 hover
            msg = m.MAVLink_esc_telemetry_1_to_4_message([40] * 4, [2400] * 4, [1000] * 4,
                                                         [0] * 4, rpm, [0] * 4)
        else:
            msg = m.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3)
        buf = msg.pack(mav)
        mav.seq = (mav.seq + 1) & 0xFF
        return buf

    try:
        while True:
            now = time.monotonic()
            if now - t0 > seconds:
                break
            out = []
            for kind, per in periods.items():
                while due[kind] <= now:  # each frame stamped with its own sample time
                    out.append(frame(kind, boot_us + int((due[kind] - t0) * 1e6)))
                    due[kind] += per
            if out:
                try:
                    conn.sendall(b"".join(out))
                except OSError:
                    break
                sent += len(out)
            r, _, _ = select.select([conn], [], [], 0.001)
            if r:
                data = conn.recv(65536)
                if not data:
                    break
                for msg in parser.parse_buffer(data) or []:
                    if msg.get_type() == "COMMAND_LONG":
                        ack = m.MAVLink_command_ack_message(msg.command, 0, 0, 0,
                                                            msg.get_srcSystem(),
                                                            msg.get_srcComponent())
                        conn.sendall(ack.pack(mav))
            if now - last_report >= 1.0:
                last_report = now
                b = _backlog(conn)
                max_backlog = max(max_backlog, b)
                print(json.dumps({"t_s": round(now - t0, 2), "sent": sent, "backlog_bytes": b,
                                  "max_backlog_bytes": max_backlog}),
                      file=sys.stderr, flush=True)
    finally:
        conn.close()
        srv.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--factor", type=float, default=10.0, help="× the nominal input rates")
    ap.add_argument("--seconds", type=float, default=70.0)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    return serve(a.factor, a.seconds, a.seed)


if __name__ == "__main__":
    sys.exit(main())
