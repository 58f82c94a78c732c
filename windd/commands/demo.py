"""``windd demo``: the whole product on one machine — simulated vehicle, daemon, ground station.

Starts the simulated M300 on loopback (TCP, like ArduPilot SITL), runs the windd daemon
against it with the calibrated model that ships in windd/data/ (rebuilt by
tools/make_demo_model.py from the simulator's calibration scenarios), listens as a ground
station on UDP for the WIND_COV the daemon sends, prints a live table (time, true wind,
estimated wind, error, σ), and at the end writes a PNG (estimate vs truth with the ±1σ
band) and prints the RMSE. The flight is ``tunnel-validation`` from 140 s on by default
(5 → 8 m/s at a fixed heading of 30° to the flow; a different seed than the calibration).

``windd demo --synthetic`` runs the estimator alone on a synthetic flight instead.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import select
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data"
VEHICLES = DATA / "vehicles"  # configs/vehicles as installed with the package


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="simulated vehicle + daemon + ground station, live",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="tunnel-validation", help="simulator scenario")
    p.add_argument("--start", type=float, default=140.0,
                   help="scenario time (s) to start from (flown ahead offline)")
    p.add_argument("--seconds", type=float, default=60.0, help="live run length (s)")
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--flavour", choices=("ardupilot", "px4"), default="ardupilot")
    p.add_argument("--plot", type=Path, default=Path("windd-demo.png"), help="PNG to write")
    p.add_argument("--every", type=float, default=2.0, help="table row every N s")
    p.add_argument("--synthetic", action="store_true",
                   help="the estimator alone on a synthetic flight (no simulator, no daemon)")
    p.set_defaults(func=run)


class _Gcs:
    """A UDP ground station (pymavlink) collecting WIND_COV: (time_usec, wind, σ_h, σ_v)."""

    def __init__(self) -> None:
        from windd.mavlink.dialect import connect

        self.conn = connect("udpin:127.0.0.1:0")
        self.port = self.conn.port.getsockname()[1]
        self.rows: list[tuple[int, float, float, float, float, float]] = []
        self.ids: set[tuple[int, int]] = set()
        self._stop = threading.Event()
        self._th = threading.Thread(target=self._run, daemon=True)
        self._th.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            if not select.select([self.conn.fd], [], [], 0.05)[0]:
                continue
            while (m := self.conn.recv_msg()) is not None:
                if m.get_type() == "WIND_COV":
                    self.ids.add((m.get_srcSystem(), m.get_srcComponent()))
                    self.rows.append((m.time_usec, m.wind_x, m.wind_y, m.wind_z, m.var_horiz,
                                      m.var_vert))

    def close(self) -> None:
        self._stop.set()
        self._th.join(2)
        self.conn.close()


def _start_sim(args: argparse.Namespace, out: Path) -> tuple[dict[str, Any], threading.Event]:
    from windd.sim.live import run_live
    from windd.sim.vehicle import SimVehicle

    vehicle = SimVehicle(scenario=args.scenario, airframe="m300", seed=args.seed)
    start = min(args.start, max(vehicle.duration_s - args.seconds - 1.0, 0.0))
    vehicle.advance_to(vehicle.time_us + round(start * 1e6))
    box: dict[str, Any] = {"vehicle": vehicle, "start": start}
    ready, stop = threading.Event(), threading.Event()

    def on_ready(addr: Any) -> None:
        box["addr"] = addr
        ready.set()

    def target() -> None:
        try:
            box["summary"] = run_live(args.scenario, "tcpin:127.0.0.1:0", out, seed=args.seed,
                                      flavour=args.flavour, vehicle=vehicle,
                                      duration_s=args.seconds + 3.0, stop=stop,
                                      on_ready=on_ready)
        except BaseException as exc:  # shown to the user below
            box["error"] = exc
            ready.set()

    threading.Thread(target=target, daemon=True, name="sim").start()
    if not ready.wait(30) or "error" in box:
        raise RuntimeError(f"simulator failed to start: {box.get('error')}")
    return box, stop


def _row(e: Any, truth: Any, t_s: float) -> str:
    from windd.core.frames import direction_from_deg

    tw = truth.wind_n
    ts = math.hypot(tw[0], tw[1])
    if e is None or not e.valid:
        return (f"{t_s:7.1f}  {ts:5.2f} m/s from {direction_from_deg(tw[0], tw[1]):5.1f}°"
                f"   {'(no valid estimate yet)':>34}")
    err = math.hypot(e.wind_n[0] - tw[0], e.wind_n[1] - tw[1])
    return (f"{t_s:7.1f}  {ts:5.2f} m/s from {direction_from_deg(tw[0], tw[1]):5.1f}°   "
            f"{e.speed_h:5.2f} m/s from {e.dir_from_deg:5.1f}°   {err:5.2f} m/s  "
            f"{e.sigma_h:5.2f}  {tw[2]:+5.2f}/{e.wind_n[2]:+5.2f}")


async def _live(args: argparse.Namespace, cfg: Any, box: dict[str, Any]) -> None:
    from windd.service.daemon import Daemon, install_signal_handlers

    stop = asyncio.Event()
    with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
        install_signal_handlers(stop)
    daemon = Daemon(cfg)
    task = asyncio.ensure_future(daemon.run(stop))
    print(f"{'t (s)':>7}  {'true wind':^21}   {'estimated':^21}   {'error':^9}  "
          f"{'σ_h':^5}  {'w_d true/est':^11}")
    vehicle = box["vehicle"]
    end = time.monotonic() + args.seconds
    while time.monotonic() < end and not stop.is_set() and "summary" not in box:
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), args.every)
        print(_row(daemon.latest.estimate, vehicle.truth(), vehicle.time_us / 1e6), flush=True)
    stop.set()
    await task


def _report(rows: list[tuple], out: Path, plot: Path) -> float | None:
    from windd.commands.demo_plot import plot_estimate

    if not rows or not (out / "truth.csv").exists():
        print("no WIND_COV received")
        return None
    a = np.array(rows, float)
    a = a[a[:, 0] > 0]
    tr = np.loadtxt(out / "truth.csv", delimiter=",", skiprows=1, ndmin=2)
    truth = np.column_stack([np.interp(a[:, 0], tr[:, 0] * 1e6, tr[:, 1 + j]) for j in range(3)])
    valid = np.isfinite(a[:, 1:4]).all(axis=1)
    if not valid.any():
        print("no valid estimate")
        return None
    err = a[valid, 1:4] - truth[valid]
    rmse_h = float(np.sqrt(np.mean(err[:, 0] ** 2 + err[:, 1] ** 2)))
    rmse = np.sqrt(np.mean(err**2, axis=0))
    inside = float(np.mean(np.abs(err[:, :2]) <= a[valid, 4:5]))
    plot_estimate(a[:, 0] / 1e6, a[:, 1:4], a[:, 4], a[:, 5], tr[:, 0], tr[:, 1:4], plot,
                  title=f"windd demo: horizontal RMSE {rmse_h:.2f} m/s")
    print(f"\n{int(valid.sum())} valid WIND_COV of {len(a)}; RMSE north {rmse[0]:.2f}, east "
          f"{rmse[1]:.2f}, down {rmse[2]:.2f} m/s; horizontal (vector) RMSE {rmse_h:.2f} m/s; "
          f"{100 * inside:.0f} % of horizontal errors within ±1σ")
    print(f"plot: {plot}")
    return rmse_h


def run(args: argparse.Namespace) -> int:
    if args.synthetic:
        from windd.commands import demo_synthetic

        return demo_synthetic.run(args)
    from windd.schema import load
    from windd.service.config import DaemonConfig
    from windd.service.logsetup import setup_logging

    setup_logging("warning", "console")
    gcs = _Gcs()
    with tempfile.TemporaryDirectory(prefix="windd-demo-") as tmp:
        out = Path(tmp)
        print(f"simulated vehicle: {args.scenario} (seed {args.seed}, {args.flavour}), flying "
              f"ahead to t = {args.start:g} s ...", flush=True)
        box, sim_stop = _start_sim(args, out)
        port = box["addr"][1]
        cfg = load(DaemonConfig, {
            "vehicle": str(VEHICLES / "sim-m300.yaml"), "model": str(DATA / "sim-m300.npz"),
            "autopilot": {"url": f"tcp:127.0.0.1:{port}"},
            "gcs": [f"udpout:127.0.0.1:{gcs.port}"], "output": {"wind_cov_hz": 10.0},
            "logging": {"counters_interval_s": 3600.0}})
        print(f"daemon: autopilot tcp:127.0.0.1:{port}, ground station udp:{gcs.port}, model "
              f"windd/data/sim-m300.npz\n", flush=True)
        try:
            asyncio.run(_live(args, cfg, box))
        finally:
            sim_stop.set()
            for _ in range(100):
                if "summary" in box or "error" in box:
                    break
                time.sleep(0.05)
            gcs.close()
        print(f"\nground station saw WIND_COV from (system, component) {sorted(gcs.ids)}")
        rmse = _report(gcs.rows, out, args.plot)
    return 0 if rmse is not None else 1
