#!/usr/bin/env python3
"""Attacks on a live windd: the simulated vehicle (``windd sim ... --link``) and the real
daemon (``windd run``) over real UDP sockets, an attacker on its own socket sending to the
daemon's autopilot port.

The vehicle hovers in the simulated wind tunnel at 2 m/s, turning 10° every 20 s (the
``tunnel-sweep`` from 1480 s: calm air, where the calibrated σ holds — no error beyond 3 σ
without an attack — so an error beyond 5 σ is the attack's doing).

Session 1: a quiet baseline, then one attack after another, each for ``--seconds`` and
followed by ``--quiet`` s of peace:

* ``junk_flood`` — from another address, 500 datagrams/s: random bytes, plausible frames
  with bytes changed and the CRC recomputed, frames of every used type with absurd values
  at the vehicle's present time (the attacker eavesdrops on its clock);
* ``junk_flood_as_vehicle`` — the same from the vehicle's own address (a spoofed source
  address, or a router forwarding junk), with values beyond the physical limits only;
* ``esc_rpm_spoof`` — ESC_TELEMETRY with 65 535 / 20 000 RPM (rpm_max 9551), as the vehicle;
* ``velocity_spoof`` — LOCAL_POSITION_NED with vx = 50 m/s at the vehicle's present time, as
  the vehicle;
* ``heartbeat_hijack`` — an autopilot HEARTBEAT from system 9 on another address;
* ``second_vehicle`` — system 9 with its own clock and full telemetry, on the vehicle's
  address (as a router merging two vehicles);
* ``time_outliers`` — as the vehicle: a frame stamped 0.9 s ahead every 0.5 s, three frames
  stamped 5 s back every 2 s.

Frames inside every limit, at the right time, from the vehicle's own address are a spoof no
check can tell from the vehicle's telemetry: that is what MAVLink signing is for
(``autopilot.signing``), and it is not attacked here.

Session 2: ``uplink_outage_at_connect`` — a relay drops everything windd sends to the
vehicle for its first 9 s (ArduPilot sends HIGHRES_IMU only when asked).

Session 3 (``--router``): the valid share through MAVProxy as a router between the vehicle
and windd, against the direct link, at the same rates.

Figures, per attack: ``valid_absurd`` — valid estimates during the attack (and 3 s after)
with |horizontal| > 40 m/s, |vertical| > 10 m/s, or an error against the simulator's truth
of more than 5 σ on an axis; ``recovery_s`` — from the end of the attack to the first valid
estimate; plus, over the run, ``wrong_identity`` (WIND_COV under another system id than the
vehicle's) and ``rss_growth_mb`` (the daemon's, from before the first attack to after the
last). Prints a table, then one JSON line.

    python tools/attack.py [--seconds 10] [--quiet 8] [--seed 0] [--router] [--keep DIR]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from attack_frames import (  # noqa: E402
    another_vehicle,
    esc_rpm_spoof,
    heartbeat_hijack,
    junk_flood,
    time_outliers,
    velocity_spoof,
)
from bench_common import kill_group, rss_mb  # noqa: E402
from udp_tools import GcsListener, Sender, UdpRelay, WindRx, free_udp_port  # noqa: E402

VEHICLE = ROOT / "windd" / "data" / "vehicles" / "sim-m300.yaml"
MODEL = ROOT / "windd" / "data" / "sim-m300.npz"
SCENARIO, START_S = "tunnel-sweep", 1480.0
H_MAX, V_MAX, N_SIGMA = 40.0, 10.0, 5.0
AFTER_S = 3.0
"""An estimate up to this long after an attack still counts as during it (s)."""
OUTAGE_S = 9.0
PY = sys.executable


@dataclass
class Window:
    """One attack: its name, autopilot-time span (µs) and what was sent."""

    name: str
    t0_us: int
    t1_us: int
    sent: int = 0
    extra: dict = field(default_factory=dict)


class Session:
    """Relay, simulated vehicle, daemon and a ground-station listener, all real processes
    and sockets; closed in reverse order."""

    def __init__(self, work: Path, seed: int, duration_s: float, router: str | None = None,
                 uplink_down: bool = False) -> None:
        self.work = work
        work.mkdir(parents=True, exist_ok=True)
        self.port = free_udp_port()
        self.gcs = GcsListener()
        self.procs: list[subprocess.Popen] = []
        self.relay: UdpRelay | None = None
        if router is None:
            self.relay = UdpRelay(self.port)
            if uplink_down:
                self.relay.uplink_down.set()
            link = f"udpout:127.0.0.1:{self.relay.port}"
        else:
            mp = free_udp_port()
            self._start([PY, str(Path(PY).with_name("mavproxy.py")), "--master",
                         f"udpin:127.0.0.1:{mp}", "--out", f"udpout:127.0.0.1:{self.port}",
                         "--daemon", "--non-interactive", "--state-basedir", str(work / "mp"),
                         *router.split()], work / "mavproxy.log", env={"MAVLINK20": "1"})
            link = f"udpout:127.0.0.1:{mp}"
        self._start([PY, "-m", "windd", "sim", SCENARIO, "--link", link, "--out",
                     str(work / "sim"), "--seed", str(seed), "--start", str(START_S),
                     "--duration", str(duration_s)], work / "sim.log")
        cfg = work / "windd.yaml"
        cfg.write_text(f"vehicle: {VEHICLE}\nmodel: {MODEL}\n"
                       f"autopilot: {{url: 'udpin:127.0.0.1:{self.port}'}}\n"
                       f"gcs: ['udpout:127.0.0.1:{self.gcs.port}']\n"
                       "output: {wind_cov_hz: 25}\n"
                       "logging: {format: json, counters_interval_s: 5}\n")
        self.daemon_log = work / "daemon.log"
        self.daemon = self._start([PY, "-m", "windd", "run", "--config", str(cfg)],
                                  self.daemon_log)

    def _start(self, args: list[str], log: Path, env: dict | None = None) -> subprocess.Popen:
        fh = log.open("w")
        p = subprocess.Popen(args, stdout=fh, stderr=subprocess.STDOUT, cwd=self.work,
                             env={**os.environ, "PYTHONPATH": str(ROOT), **(env or {})},
                             start_new_session=True)
        fh.close()
        self.procs.append(p)
        return p

    def now_us(self) -> int | None:
        """The vehicle's autopilot time as the downlink shows it (µs)."""
        if self.relay is not None:
            return self.relay.vehicle_time_us
        w = self.gcs.wind
        return w[-1].time_usec if w else None

    def wait(self, pred, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if pred():
                return True
            time.sleep(0.05)
        return bool(pred())

    def attack(self, name: str, source, seconds: float, as_vehicle: bool = False) -> Window:
        """Send ``source`` for ``seconds`` from another address, or (``as_vehicle``) from the
        address the vehicle's frames come from (the relay's)."""
        t0 = self.now_us() or 0
        sock = self.relay.daemon_side if as_vehicle and self.relay is not None else None
        s = Sender(("127.0.0.1", self.port), source, duration_s=seconds, sock=sock).start()
        self.wait(lambda: s.done, seconds + 30)
        s.close()
        return Window(name, t0, self.now_us() or t0, s.sent)

    def stop(self) -> dict:
        """Stop everything; the daemon's final counters (its ``stopped`` log line)."""
        with contextlib.suppress(Exception):
            self.daemon.send_signal(15)
            self.daemon.wait(20)
        for p in reversed(self.procs):
            kill_group(p)
        self.gcs.close()
        if self.relay is not None:
            self.relay.close()
        stopped: dict = {}
        for line in self.daemon_log.read_text().splitlines():
            with contextlib.suppress(ValueError):
                e = json.loads(line)
                if e.get("event") == "stopped":
                    stopped = e
        return stopped

    def truth(self) -> np.ndarray:
        return np.loadtxt(self.work / "sim" / "truth.csv", delimiter=",", skiprows=1, ndmin=2)


def _truth_at(tr: np.ndarray, t_us: np.ndarray) -> np.ndarray:
    t = np.asarray(t_us, float) / 1e6
    return np.column_stack([np.interp(t, tr[:, 0], tr[:, 1 + j]) for j in range(3)])


def judge(wind: list[WindRx], tr: np.ndarray, t0_us: int, t1_us: int) -> dict:
    """Absurd valid estimates in [t0, t1 + AFTER_S], valid share in [t0, t1], recovery."""
    during = [w for w in wind if t0_us <= w.time_usec <= t1_us]
    after = [w for w in wind if t1_us < w.time_usec <= t1_us + AFTER_S * 1e6]
    valid = [w for w in during + after if w.valid]
    absurd = 0
    worst = 0.0
    if valid:
        est = np.array([w.wind for w in valid])
        tru = _truth_at(tr, [w.time_usec for w in valid])
        sh = np.array([w.sigma_h for w in valid])
        sv = np.array([w.sigma_v for w in valid])
        err = np.abs(est - tru)
        z = np.maximum(np.maximum(err[:, 0], err[:, 1]) / sh, err[:, 2] / sv)
        bad = ((np.hypot(est[:, 0], est[:, 1]) > H_MAX) | (np.abs(est[:, 2]) > V_MAX)
               | (z > N_SIGMA))
        absurd = int(bad.sum())
        worst = float(np.max(z))
    back = next((w for w in wind if w.time_usec >= t1_us and w.valid), None)
    rec = math.inf if back is None else max(0.0, (back.time_usec - t1_us) / 1e6)
    share = sum(w.valid for w in during) / len(during) if during else 0.0
    return {"valid_absurd": absurd, "worst_sigma": round(worst, 2),
            "valid_share": round(share, 3), "recovery_s": round(rec, 2)}


ATTACKS = ("junk_flood", "junk_flood_as_vehicle", "esc_rpm_spoof", "velocity_spoof",
           "heartbeat_hijack", "second_vehicle", "time_outliers")
AS_VEHICLE = frozenset({"junk_flood_as_vehicle", "esc_rpm_spoof", "velocity_spoof",
                        "second_vehicle", "time_outliers"})


def session_attacks(work: Path, seed: int, seconds: float, quiet: float) -> tuple[dict, dict]:
    """Session 1: baseline, then each attack; per-window figures and run figures."""
    n = len(ATTACKS)
    s = Session(work, seed, duration_s=60 + n * (seconds + quiet) + 30)
    out: dict[str, dict] = {}
    try:
        if not s.wait(lambda: sum(w.valid for w in s.gcs.wind) > 50, 240):
            raise RuntimeError(f"no valid estimate before the attacks (see {s.daemon_log})")
        t0 = s.now_us() or 0
        time.sleep(quiet)
        base = Window("baseline (no attack)", t0, s.now_us() or t0)
        rss0 = rss_mb(s.daemon.pid)
        sources = {"junk_flood": junk_flood(s.now_us, seed),
                   "junk_flood_as_vehicle": junk_flood(s.now_us, seed + 1, plausible=False),
                   "esc_rpm_spoof": esc_rpm_spoof(),
                   "velocity_spoof": velocity_spoof(s.now_us),
                   "heartbeat_hijack": heartbeat_hijack(),
                   "second_vehicle": another_vehicle(),
                   "time_outliers": time_outliers(s.now_us, seed)}
        windows = [base]
        for name in ATTACKS:
            windows.append(s.attack(name, sources[name], seconds, name in AS_VEHICLE))
            time.sleep(quiet)
        rss1 = rss_mb(s.daemon.pid)
    finally:
        stopped = s.stop()
    tr = s.truth()
    for w in windows:
        out[w.name] = {"frames": w.sent, **judge(s.gcs.wind, tr, w.t0_us, w.t1_us)}
    run = {"rss_start_mb": round(rss0, 2), "rss_end_mb": round(rss1, 2),
           "rss_growth_mb": round(rss1 - rss0, 2),
           "wrong_identity": sum(w.sysid != 1 for w in s.gcs.wind),
           "wind_cov": len(s.gcs.wind), "daemon": stopped}
    return out, run


def session_outage(work: Path, seed: int) -> tuple[dict, int]:
    """Session 2: the uplink dropped for the daemon's first OUTAGE_S s."""
    s = Session(work, seed, duration_s=90, uplink_down=True)
    try:
        s.wait(lambda: s.now_us() is not None, 240)
        time.sleep(OUTAGE_S)
        assert s.relay is not None
        t_back = s.now_us() or 0
        lost = s.relay.up_dropped
        s.relay.uplink_down.clear()
        s.wait(lambda: any(w.valid and w.time_usec > t_back for w in s.gcs.wind), 60)
        time.sleep(3)
    finally:
        stopped = s.stop()
    tr = s.truth()
    res = judge(s.gcs.wind, tr, t_back, t_back)
    res.update(frames=lost, requests=stopped.get("counters", {}).get("interval_requests_sent"),
               ack_timeouts=stopped.get("counters", {}).get("interval_ack_timeouts"))
    return res, sum(w.sysid != 1 for w in s.gcs.wind)


def valid_share(work: Path, seed: int, seconds: float, router: str | None) -> dict:
    """Valid share of WIND_COV from the first valid one on, for ``seconds``."""
    s = Session(work, seed, duration_s=seconds + 60, router=router)
    try:
        s.wait(lambda: any(w.valid for w in s.gcs.wind), 240)
        n0 = len(s.gcs.wind)
        time.sleep(seconds)
        w = s.gcs.wind[n0:]
    finally:
        stopped = s.stop()
    dec = stopped.get("decoder", {})
    return {"valid_share": round(sum(x.valid for x in w) / max(1, len(w)), 4),
            "wind_cov": len(w), "rejected": dec.get("rejected", {}),
            "accepted": dec.get("accepted", {})}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=10.0, help="each attack's length (s)")
    ap.add_argument("--quiet", type=float, default=8.0, help="peace after each attack (s)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--router", action="store_true",
                    help="also compare the valid share through MAVProxy with the direct link")
    ap.add_argument("--router-seconds", type=float, default=60.0)
    ap.add_argument("--keep", type=Path, help="keep the logs of every process here")
    a = ap.parse_args(argv)
    work = a.keep or Path(tempfile.mkdtemp(prefix="windd-attack-"))
    t0 = time.monotonic()
    try:
        per, run = session_attacks(work / "attacks", a.seed, a.seconds, a.quiet)
        per["uplink_outage_at_connect"], wrong2 = session_outage(work / "outage", a.seed + 1)
        router = {}
        if a.router:
            router["direct"] = valid_share(work / "direct", a.seed + 2, a.router_seconds, None)
            router["mavproxy"] = valid_share(work / "mavproxy", a.seed + 2, a.router_seconds,
                                             "")
            router["mavproxy --streamrate -1"] = valid_share(
                work / "mavproxy-sr", a.seed + 2, a.router_seconds, "--streamrate=-1")
    finally:
        if a.keep is None:
            shutil.rmtree(work, ignore_errors=True)
    attacks = [k for k in per if k != "baseline (no attack)"]
    print(f"windd attacks: {SCENARIO} from {START_S:.0f} s, {a.seconds:g} s each, "
          f"{a.quiet:g} s apart; valid_absurd = valid with |h| > {H_MAX:g} m/s, "
          f"|v| > {V_MAX:g} m/s or an error > {N_SIGMA:g} σ\n")
    print(f"{'attack':<26} {'frames':>7} {'valid share':>11} {'valid_absurd':>12} "
          f"{'worst σ':>8} {'recovery s':>10}")
    for name, r in per.items():
        print(f"{name:<26} {r['frames']:>7} {r['valid_share']:>11.1%} {r['valid_absurd']:>12} "
              f"{r['worst_sigma']:>8.2f} {r['recovery_s']:>10.2f}")
    print(f"\nWIND_COV under another system id: {run['wrong_identity'] + wrong2}; daemon RSS "
          f"{run['rss_start_mb']:.1f} → {run['rss_end_mb']:.1f} MB "
          f"({run['rss_growth_mb']:+.2f} MB over the attacks)")
    rej = run["daemon"].get("decoder", {}).get("rejected", {})
    if rej:
        print("decoder rejections: " + ", ".join(f"{k} {v}" for k, v in sorted(
            rej.items(), key=lambda kv: -kv[1])))
    for name, r in router.items():
        print(f"router {name}: valid share {r['valid_share']:.1%} of {r['wind_cov']} WIND_COV")
    line = {
        "valid_absurd": sum(per[k]["valid_absurd"] for k in attacks),
        "wrong_identity": run["wrong_identity"] + wrong2,
        "recovery_s": {k: per[k]["recovery_s"] for k in attacks},
        "rss_growth_mb": run["rss_growth_mb"],
        "baseline_over_5sigma": per["baseline (no attack)"]["valid_absurd"],
        "attacks": per,
        "router_valid_share": {k: v["valid_share"] for k, v in router.items()},
        "wall_s": round(time.monotonic() - t0, 1),
    }
    print(json.dumps(line))
    ok = (line["valid_absurd"] == 0 and line["wrong_identity"] == 0
          and all(v <= 3.0 for v in line["recovery_s"].values())
          and line["rss_growth_mb"] <= 5.0)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
