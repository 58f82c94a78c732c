"""The ``windd`` command line: one console script, subcommands behind ``main(argv) -> int``.

Each subcommand lives in its own module and exposes ``register(subparsers)``, which adds
its parser and sets ``func(args) -> int`` as the parser default. Exit codes follow
sysexits: 0 ok, 2 usage, 65 bad input data, 66 missing input, 78 configuration error.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from windd import __version__

# Modules that provide subcommands; each must define ``register(subparsers)``.
SUBCOMMAND_MODULES: tuple[str, ...] = (
    "windd.commands.check_config",
    "windd.commands.demo",
    "windd.commands.run",
    "windd.commands.sim",
    "windd.commands.calibrate",
    "windd.commands.replay",
    "windd.commands.overlay",
    "windd.commands.plan_calibration",
    "windd.commands.plan_trim",
    "windd.commands.trim",
)

EX_OK = 0
EX_USAGE = 2
EX_DATAERR = 65
EX_NOINPUT = 66
EX_SOFTWARE = 70
EX_CONFIG = 78


def single_blas_thread() -> None:
    """One BLAS thread, even when NumPy was imported before windd (see windd/__init__)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the environment variables set in windd/__init__ still apply
        return
    threadpool_limits(1, user_api="blas")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="windd",
        description="Wind estimation from multirotor telemetry over MAVLink.",
    )
    parser.add_argument("--version", action="version", version=f"windd {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in SUBCOMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:  # a subcommand whose module is not there yet
            if exc.name != name:
                raise
            continue
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``windd`` with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    single_blas_thread()
    parser = build_parser()
    args = parser.parse_args(list(argv) if argv is not None else None)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help(sys.stderr)
        return EX_USAGE
    from windd.core.estimator import ModelMismatchError
    from windd.model_file import ModelFileError
    from windd.schema import ConfigError

    try:
        return int(func(args))
    except (ConfigError, ModelFileError, ModelMismatchError) as exc:
        print(f"windd: configuration error: {exc}", file=sys.stderr)
        return EX_CONFIG


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
