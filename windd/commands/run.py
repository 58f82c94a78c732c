"""``windd run``: the daemon — autopilot telemetry in, WIND_COV out at a fixed tick.

    windd run --config /etc/windd/windd.yaml
    windd run --autopilot tcp:127.0.0.1:5760 --gcs udpout:127.0.0.1:14550 \\
              --vehicle configs/vehicles/sim-m300.yaml --model windd/data/sim-m300.npz

Flags override the config file's values (``--gcs`` replaces its list). Exit codes: 0 after
SIGTERM/SIGINT (also during start-up), 70 when a part of the daemon failed (logged with its
traceback), 78 for a configuration error (the message names the key).
"""

from __future__ import annotations

import argparse
import asyncio
import signal
import sys

from windd.schema import ConfigError


class StartupInterrupted(BaseException):
    """SIGTERM/SIGINT before the daemon's own handlers are in place (start-up)."""


def _interrupted(signum: int, frame: object) -> None:
    raise StartupInterrupted(signum)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run the wind-estimation daemon",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", help="daemon config YAML (see configs/windd.example.yaml)")
    p.add_argument("--autopilot", metavar="URL",
                   help="autopilot link: /dev/DEVICE[,BAUD], udpin:H:P, udpout:H:P, tcp:H:P")
    p.add_argument("--gcs", metavar="URL", action="append",
                   help="ground-station output: udpout:H:P, udpbcast:H:P, tcpin:H:P "
                        "(repeatable)")
    p.add_argument("--vehicle", metavar="FILE", help="vehicle YAML file")
    p.add_argument("--model", metavar="FILE", help="model file (.npz)")
    p.add_argument("--log-format", choices=("auto", "json", "console"),
                   help="override logging.format")
    p.set_defaults(func=run)


def load_config(args: argparse.Namespace):  # -> DaemonConfig
    """The effective config: the file (if any) with the flags applied."""
    from windd.service.config import config_from_args, load_daemon_config

    if args.config:
        cfg = load_daemon_config(args.config)
        return cfg.with_overrides(autopilot=args.autopilot, gcs=args.gcs,
                                  vehicle=args.vehicle, model=args.model)
    if not args.autopilot or not args.vehicle:
        raise ConfigError("--config", "a config file, or both --autopilot and --vehicle")
    return config_from_args(args.autopilot, args.vehicle, args.gcs, args.model)


def run(args: argparse.Namespace) -> int:
    """Start the daemon. A stop signal during start-up (imports, config, vehicle, model,
    dialect) ends it with 0, as a stop once running does; the daemon's loop installs its own
    handlers when it has been built."""
    previous = {sig: signal.signal(sig, _interrupted) for sig in (signal.SIGTERM,
                                                                   signal.SIGINT)}
    try:
        import dataclasses

        from windd.service.daemon import serve
        from windd.service.logsetup import setup_logging

        cfg = load_config(args)
        if args.log_format:
            cfg = dataclasses.replace(cfg, logging=dataclasses.replace(cfg.logging,
                                                                       format=args.log_format))
        setup_logging(cfg.logging.level, cfg.logging.format)
        return asyncio.run(serve(cfg))
    except StartupInterrupted as exc:
        print(f"windd: stopped during start-up ({signal.Signals(exc.args[0]).name})",
              file=sys.stderr)
        return 0
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
