"""``windd replay``: run the daemon's estimator over a log; with truth, score it.

    windd replay [--config FILE] [--vehicle FILE] [--model FILE] --log LOG
                 [--truth TRUTH] --out DIR [--variant NAME ...] [--progress]
                 [--bias-trim START:END ...]

Vehicle and model come from the daemon config (``--config``) unless given; the model
defaults to the vehicle file's ``model``. Writes DIR/estimates.csv (time_s, wind_n, wind_e,
wind_d, speed_h, dir_from_deg, sigma_h, sigma_v, valid); with ``--truth`` (CSV or
``still``) also metrics.json and timeseries/errors/correlation PNGs. ``--variant`` adds
estimators side by side (``--list-variants``: windd's other forms and frames, and the
baselines — tilt, polynomial, drag — fitted by ``windd calibrate`` on the model's own
calibration logs).
``--bias-trim START:END`` (seconds, the log's time base; repeatable) marks a still-air
hover as ``windd trim start``/``finish`` would on the running daemon: the trim is checked,
bounded and applied from the end of the mark on (with ``--config``, by the config's
``bias_trim`` limits); DIR/trims.json says what was applied or why not. The trim applies to
windd's estimate (estimates.csv), not to the ``--variant`` estimators.
A damaged log (truncated, corrupt records, unparsable rows) is replayed for what could be
read, with a warning saying what was skipped (metrics.json ``skipped``, ``warnings``); more
than 20 % invalid ticks is a warning naming why (metrics.json ``invalid``, ``warnings``).
Exit codes: 0 ok (warnings on stderr), 2 usage, 65 bad data (a stream missing, truth not
covering the log), 66 missing file, 78 configuration.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from windd.core.offset import AT_BOUND_HINT
from windd.pipeline.errors import EX_DATAERR, EX_NOINPUT, InputDataError

EX_USAGE = 2


def offset_line(rec: dict) -> str:
    """One line on the offset at the log's end (:func:`~windd.evaluation.replay.offset_record`)."""
    (bx, by), (sx, sy) = rec["b_n"], rec["sd_n"]
    if not rec["enabled"]:
        how = "offset learning off"
    elif rec["updates"]:
        how = f"learnt in {rec['updates']} updates"
    else:
        how = "not learnt: the heading never turned enough"
    if rec["at_bound"]:
        how += f"; AT ITS BOUND ±{rec['bound_n']:g} N: {AT_BOUND_HINT}"
    return (f"force offset at the end: ({bx:+.3f} ± {sx:.3f}, {by:+.3f} ± {sy:.3f}) N, "
            f"{how}")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="run the estimator over a log and score it on truth",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", help="daemon config file (gives vehicle and model)")
    p.add_argument("--vehicle", help="vehicle YAML file")
    p.add_argument("--model", help="model file (.npz)")
    p.add_argument("--log", help="log file (.tlog, .bin, .ulg, .csv); required unless "
                                 "--list-variants")
    p.add_argument("--truth", help="truth CSV or 'still'")
    p.add_argument("--out", help="output directory; required unless --list-variants")
    p.add_argument("--variant", action="append", default=[], metavar="NAME",
                   help="extra estimator to run side by side (repeatable)")
    p.add_argument("--list-variants", action="store_true",
                   help="list the variants (with what each is) and exit")
    p.add_argument("--horizontal-truth", action="store_true",
                   help="the truth has no measured vertical (e.g. a 2-D anemometer)")
    p.add_argument("--min-dir-speed", type=float, default=0.5, metavar="M_S",
                   help="score direction only where the true speed is at least this (m/s)")
    p.add_argument("--bias-trim", action="append", default=[], metavar="START:END",
                   help="a still-air hover to trim the force bias on, seconds (repeatable)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--progress", action="store_true", help="progress bar even without a tty")
    p.set_defaults(func=run)


def resolve_inputs(args: argparse.Namespace) -> tuple[str, str | None]:
    """(vehicle path, model path or None) from --vehicle/--model, else the daemon config."""
    vehicle, model = args.vehicle, args.model
    if args.config and (vehicle is None or model is None):
        # The daemon's own loader: a config the daemon would refuse is refused here too.
        from windd.service.config import load_daemon_config

        cfg = load_daemon_config(args.config)
        vehicle = vehicle or str(cfg.resolve(cfg.vehicle))
        model = model or (str(cfg.resolve(cfg.model)) if cfg.model else None)
    if vehicle is None:
        from windd.schema import ConfigError

        raise ConfigError("--vehicle", "a vehicle file (or --config naming one)")
    return str(vehicle), None if model is None else str(model)


def run(args: argparse.Namespace) -> int:
    from windd.evaluation.variants import VariantContext, describe_variants, make_variants

    if args.list_variants:
        for name, what in sorted(describe_variants().items()):
            print(f"{name:14s} {what}")
        return 0
    missing = [f for f, v in (("--log", args.log), ("--out", args.out)) if not v]
    if missing:
        print(f"windd replay: {' and '.join(missing)} required (or --list-variants)",
              file=sys.stderr)
        return EX_USAGE
    from windd.config import load_vehicle
    from windd.evaluation.progress import Progress
    from windd.evaluation.replay import replay, write_outputs
    from windd.logs import LogReadError
    from windd.model_file import load_model
    from windd.pipeline.truth import load_truth

    vpath, mpath = resolve_inputs(args)
    vehicle = load_vehicle(vpath)
    if mpath is None and vehicle.model_path() is not None:
        mpath = str(vehicle.model_path())
    model = load_model(mpath, vehicle=vehicle.name, fingerprint=vehicle.fingerprint(),
                       warn=lambda t: print(f"windd replay: warning: {t}", file=sys.stderr)
                       ) if mpath else None
    if model is None:
        print("windd replay: no model (give --model or a vehicle file with 'model'); "
              "estimates will be invalid, only observer forces are computed", file=sys.stderr)
    try:
        variants = make_variants(args.variant, VariantContext(
            vehicle, vehicle.estimator_params(), model))
    except KeyError as exc:
        print(f"windd replay: {exc.args[0]}", file=sys.stderr)
        return EX_USAGE
    from windd.evaluation.trim_replay import TrimMark

    try:
        marks = [TrimMark.parse(t) for t in args.bias_trim]
    except ValueError as exc:
        print(f"windd replay: {exc}", file=sys.stderr)
        return EX_USAGE
    if marks and model is None:
        print("windd replay: --bias-trim needs a model (--model or the vehicle's 'model')",
              file=sys.stderr)
        return EX_USAGE
    trim_params = None
    if marks and args.config:
        from windd.service.config import load_daemon_config

        trim_params = load_daemon_config(args.config).bias_trim.params()
    prog = Progress(enabled=True if args.progress else None, label="replay ")
    try:
        truth = load_truth(args.truth) if args.truth else None
        if not Path(args.log).exists():
            raise FileNotFoundError(f"{args.log}: no such log file")
        res = replay(args.log, vehicle, model, truth, variants,
                     vertical_truth=not args.horizontal_truth,
                     min_dir_speed_m_s=args.min_dir_speed, progress=prog, trims=marks,
                     trim_params=trim_params)
        with prog.stage("writing outputs", 0.95, 1.0):
            paths = write_outputs(res, args.out, plots=not args.no_plots,
                                  vertical_truth=not args.horizontal_truth,
                                  min_dir_speed_m_s=args.min_dir_speed)
        prog.done()
    except FileNotFoundError as exc:
        print(f"windd replay: {exc}", file=sys.stderr)
        return EX_NOINPUT
    except (InputDataError, LogReadError) as exc:
        print(f"windd replay: {exc}", file=sys.stderr)
        return EX_DATAERR
    for w in res.warnings:
        print(f"windd replay: warning: {w}", file=sys.stderr)
    for t in res.trims:
        if t["from_s"] is not None:
            print(f"bias trim {t['start_s']:g}:{t['end_s']:g} s applied from {t['from_s']:.2f} s: "
                  f"trim {', '.join(f'{x:+.3f}' for x in t['trim_n'])} N (x, y in C; z)")
    n, nv = len(res.estimates), int(res.estimates.valid.sum())
    print(f"{res.source}: {n} ticks, {nv} valid, {res.timings['total_s']:.2f} s")
    if res.offset is not None:
        print(offset_line(res.offset))
    if res.metrics:
        m = res.metrics["windd"]
        line = {"speed_rmse": m["speed_h"]["rmse"], "speed_r": m["speed_h"]["r"],
                "dir_rmse_deg": m["direction"]["rmse"]}
        if "vertical" in m:
            line["vertical_rmse"] = m["vertical"]["rmse"]
        if "sigma_h" in m:
            line["sigma_cover_1"] = m["sigma_h"]["sigma_cover_1"]
            line["sigma_cover_2"] = m["sigma_h"]["sigma_cover_2"]
        print("windd: " + json.dumps(line))
        for name, vm in res.metrics["variants"].items():
            print(f"{name}: " + json.dumps({"speed_rmse": vm["speed_h"]["rmse"],
                                             "dir_rmse_deg": vm["direction"]["rmse"]}))
    for p in paths:
        print(f"wrote {p}")
    return 0
