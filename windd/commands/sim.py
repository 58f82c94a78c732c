"""``windd sim``: fly a simulated vehicle offline (write logs) or live (serve MAVLink).

Offline::

    windd sim tunnel-sweep --out DIR [--seed N] [--flight N] [--flavour ardupilot|px4]
                           [--airframe m300|small|light] [--controller NAME]

writes DIR/flight.tlog, DIR/truth.csv (and DIR/anemometer.csv outdoors; DIR/flight.csv and
DIR/wind_nominal.csv in the motion-capture lab's fan-array scenarios) as fast as it can.
Every random draw of a flight (wind, turbulence, sensor errors) comes from (seed,
scenario, flight, controller): ``--flight 1`` is another flight of the same scenario.
Live::

    windd sim outdoor-hover --link tcpin:127.0.0.1:5760 --out DIR [--time-scale X]

serves the vehicle on the link (connect a GCS with ``mavproxy.py --master tcp:...``).
``windd sim --list`` prints the scenarios, airframes and controller variants. Fault options
(``--loss``, ``--latency``, ``--jitter``, ``--drop T:N``, ``--reboot T``, ``--corrupt``,
``--stop-stream NAME@T[:T2]``, ``--duplicate``, ``--reorder``) work in both modes. The tlog
holds ESC_STATUS in the PX4 flavour: read it with ``windd.mavlink.dialect.connect(path)``
(pymavlink's bundled dialects skip that message).
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
from typing import Any

from windd.sim.airframes import G0
from windd.sim.faults import FaultConfig
from windd.sim.streams import FLAVOURS

EX_OK, EX_USAGE, EX_SOFTWARE = 0, 2, 70


def _scenarios() -> dict[str, Any]:
    from windd.sim.scenarios import SCENARIOS

    return SCENARIOS


def _airframes() -> tuple[str, ...]:
    from windd.sim.airframes import AIRFRAMES

    return tuple(AIRFRAMES)


def _controllers() -> dict[str, Any]:
    from windd.sim.controllers import CONTROLLERS

    return CONTROLLERS


def _flight(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        n = -1
    if not 0 <= n < 2**32:
        raise argparse.ArgumentTypeError("expected a flight index 0, 1, 2, ...")
    return n


def _drop(text: str) -> tuple[float, float]:
    try:
        at, dur = text.split(":")
        return float(at), float(dur)
    except ValueError:
        raise argparse.ArgumentTypeError("expected T:N (seconds), e.g. 30:5") from None


def _stop(text: str) -> tuple[str, float, float | None]:
    try:
        name, times = text.split("@")
        parts = times.split(":")
        return name, float(parts[0]), float(parts[1]) if len(parts) > 1 else None
    except (ValueError, IndexError):
        raise argparse.ArgumentTypeError(
            "expected NAME@T or NAME@T:T2, e.g. ATTITUDE@20:30"
        ) from None


def _spike(text: str) -> tuple[float, float, float]:
    try:
        t, n, ms = (float(x) for x in text.split(":"))
        return t, n, ms
    except ValueError:
        raise argparse.ArgumentTypeError("expected T:N:MS, e.g. 20:5:300") from None


def _rate(text: str) -> tuple[str, float]:
    try:
        name, hz = text.split("=")
        return name.upper(), float(hz)
    except ValueError:
        raise argparse.ArgumentTypeError("expected NAME=HZ, e.g. HIGHRES_IMU=200") from None


def register(subparsers: Any) -> None:
    """Add the ``sim`` subcommand."""
    p = subparsers.add_parser(
        "sim",
        help="simulated multirotor: offline logs or a live MAVLink vehicle",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("scenario", nargs="?", help="scenario name (see --list)")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--out", help="output directory")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--flight", type=_flight, default=0,
                   help="flight index: another flight of the scenario with the same seed "
                        "(its own wind draws, turbulence and sensor errors)")
    p.add_argument("--flavour", choices=FLAVOURS, default="ardupilot")
    p.add_argument("--airframe", choices=_airframes(), default="m300")
    p.add_argument("--controller", choices=tuple(_controllers()), default="baseline",
                   help="controller variant (see --list)")
    p.add_argument("--link", metavar="URL",
                   help="live mode: pymavlink URL the vehicle serves (tcpin:HOST:PORT) "
                        "or sends on (udpout:HOST:PORT)")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="live mode: simulated seconds per wall-clock second")
    p.add_argument("--duration", type=float, help="stop after this many simulated s")
    p.add_argument("--start", type=float, default=0.0, metavar="S",
                   help="fly the scenario's first S s unserved and unlogged, then start "
                        "(live: the link opens at scenario time S)")
    p.add_argument("--accel-repeat-mg", type=float, metavar="MG",
                   help="the accelerometer's per-flight offset SD per axis in mg instead of "
                        "the airframe's (about 1.2–1.4: a calibrated, warmed-up IMU; 4: one "
                        "without thermal calibration)")
    p.add_argument("--truth-hz", type=float, default=50.0, help="truth.csv rate (Hz)")
    p.add_argument("--rate", type=_rate, action="append", metavar="NAME=HZ",
                   help="companion's SET_MESSAGE_INTERVAL request at start (repeatable; "
                        "offline default HIGHRES_IMU=100; HZ 0 disables; NAME ESC = the "
                        "flavour's ESC message)")
    p.add_argument("--no-requests", action="store_true",
                   help="offline: send no requests (the flavour's defaults only)")
    f = p.add_argument_group("faults (times in simulated seconds since start)")
    f.add_argument("--loss", type=float, default=0.0, metavar="PCT", help="frame loss %%")
    f.add_argument("--latency", type=float, default=0.0, metavar="MS")
    f.add_argument("--jitter", type=float, default=0.0, metavar="MS")
    f.add_argument("--drop", type=_drop, metavar="T:N", help="link dead for N s at T")
    f.add_argument("--reboot", type=float, metavar="T", help="autopilot reboot at T")
    f.add_argument("--corrupt", type=float, default=0.0, metavar="PCT",
                   help="byte corruption %% (per byte)")
    f.add_argument("--stop-stream", type=_stop, metavar="NAME@T[:T2]",
                   help="stream NAME stops at T (resumes at T2)")
    f.add_argument("--duplicate", type=float, default=0.0, metavar="PCT")
    f.add_argument("--reorder", type=float, default=0.0, metavar="PCT")
    f.add_argument("--spike", type=_spike, metavar="T:N:MS",
                   help="latency spike: frames sent during [T, T+N) s delayed MS more")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing: sign every frame with this key file's key and "
                        "drop unsigned incoming frames (windd/service/signing.py formats)")
    p.add_argument("--allow-unsigned", action="store_true",
                   help="with --signing-key: accept unsigned incoming frames too")
    p.set_defaults(func=run)


def faults_from_args(args: argparse.Namespace) -> FaultConfig:
    """FaultConfig from the parsed options (ValueError on bad values)."""
    stop = args.stop_stream
    return FaultConfig(
        loss_pct=args.loss, latency_ms=args.latency, jitter_ms=args.jitter,
        drop_at_s=args.drop[0] if args.drop else None,
        drop_for_s=args.drop[1] if args.drop else 0.0,
        reboot_at_s=args.reboot, corrupt_pct=args.corrupt,
        stop_stream=stop[0] if stop else None, stop_at_s=stop[1] if stop else None,
        resume_at_s=stop[2] if stop else None,
        duplicate_pct=args.duplicate, reorder_pct=args.reorder,
        spike_at_s=args.spike[0] if args.spike else None,
        spike_for_s=args.spike[1] if args.spike else 0.0,
        spike_ms=args.spike[2] if args.spike else 0.0,
    )


def _list() -> int:
    scenarios = _scenarios()
    width = max(len(n) for n in scenarios)
    for name, sc in scenarios.items():
        where = "outdoor" if getattr(sc, "outdoor", False) else "indoor"
        print(f"{name:<{width}}  {sc.duration_s:7.0f} s  {sc.purpose:<11} {where:<7}  "
              f"{sc.description}")
    print(f"\nairframes (--airframe): {', '.join(_airframes())}")
    print("\ncontrollers (--controller):")
    ctrl = _controllers()
    width = max(len(n) for n in ctrl)
    for name, g in ctrl.items():
        print(f"  {name:<{width}}  {g.description}")
    return EX_OK


def run(args: argparse.Namespace) -> int:
    """Entry point of ``windd sim``."""
    if args.list:
        return _list()
    if not args.scenario or not args.out:
        print("windd sim: need SCENARIO and --out DIR (or --list)", file=sys.stderr)
        return EX_USAGE
    scenarios = _scenarios()
    if args.scenario not in scenarios:
        print(f"windd sim: unknown scenario {args.scenario!r}; try --list", file=sys.stderr)
        return EX_USAGE
    try:
        faults = faults_from_args(args)
    except ValueError as exc:
        print(f"windd sim: {exc}", file=sys.stderr)
        return EX_USAGE
    requests = dict(args.rate or [])
    common = dict(seed=args.seed, flavour=args.flavour, airframe=args.airframe,
                  flight=args.flight, controller=args.controller, faults=faults,
                  truth_hz=args.truth_hz, duration_s=args.duration)
    if args.start < 0:
        print("windd sim: --start must be >= 0", file=sys.stderr)
        return EX_USAGE
    accel = args.accel_repeat_mg
    if accel is not None and not (math.isfinite(accel) and accel >= 0):
        print(f"windd sim: --accel-repeat-mg must be a number >= 0, got {accel:g}",
              file=sys.stderr)
        return EX_USAGE
    if args.start or accel is not None:
        from windd.sim.offline import make_vehicle

        vehicle = make_vehicle(args.scenario, args.airframe, args.seed, args.flight,
                               args.controller,
                               None if accel is None else accel * 1e-3 * G0)
        vehicle.advance_to(vehicle.time_us + round(args.start * 1e6))
        common["vehicle"] = vehicle
    try:
        if args.link:
            from windd.sim.live import run_live

            stop = threading.Event()
            previous = {}
            if threading.current_thread() is threading.main_thread():
                for sig in (signal.SIGINT, signal.SIGTERM):  # stop cleanly, files closed
                    previous[sig] = signal.signal(sig, lambda *_: stop.set())
            try:
                key = None
                if args.signing_key:
                    from windd.service.signing import load_key

                    key = load_key(args.signing_key)
                summary = run_live(args.scenario, args.link, args.out,
                                   signing_key=key, allow_unsigned=args.allow_unsigned,
                                   time_scale=args.time_scale, requests_hz=requests or None,
                                   stop=stop,
                                   on_ready=lambda a: print(f"windd sim: serving on {a}",
                                                            file=sys.stderr, flush=True),
                                   **common)
            finally:
                for sig, handler in previous.items():
                    signal.signal(sig, handler)
        else:
            from windd.sim.offline import DEFAULT_REQUESTS_HZ, run_offline

            if args.no_requests:
                requests = {}
            elif not requests:
                requests = dict(DEFAULT_REQUESTS_HZ)
            summary = run_offline(args.scenario, args.out, requests_hz=requests, **common)
    except KeyError as exc:
        print(f"windd sim: {exc.args[0]}", file=sys.stderr)
        return EX_USAGE
    except KeyboardInterrupt:
        return 130
    print(json.dumps({
        "out": str(summary.out_dir), "sim_s": round(summary.sim_seconds, 3),
        "wall_s": round(summary.wall_seconds, 3),
        "realtime_factor": round(summary.realtime_factor, 1), "frames": summary.frames,
        "truth_rows": summary.truth_rows, "anemometer_rows": summary.anemometer_rows,
        "link": summary.link, "companion_wind": summary.companion_wind,
        "mocap_rows": summary.mocap_rows,
    }))
    return EX_OK
