"""``windd calibrate``: fit a vehicle's force-to-wind model from logs with known wind.

    windd calibrate --vehicle V.yaml --log LOG --truth TRUTH [--log LOG --truth TRUTH ...]
                    --out MODEL.npz [--report DIR]

Each ``--log`` pairs with the ``--truth`` after it: a CSV ``time_s,wind_n,wind_e,wind_d``
(NED m/s "towards", the log's time base), ``still`` (still air: target A_r = −v), or
``unknown-steady[:WINDOW_S]`` — a steady but unknown wind, constant over the log or over
windows of WINDOW_S s, estimated together with the map from legs flown in several headings
and speeds (the plan of ``windd plan-calibration``); a pattern that cannot separate the wind
from the airspeed (one heading only, no opposite legs, one yaw) is refused (exit 65) with
what to add. Points: every usable tick of a dynamic flight (decimated), or one per steady
hold where a log is a sequence of holds (``--points auto``, the default); the output says
what each log gave and why anything was dropped. A damaged log (truncated, corrupt records,
unparsable rows) is used for what could be read, with a warning saying what was skipped.
Exit codes: 0 ok, 2 usage, 65 bad data (truth columns, coverage, too few points, a log with
a stream missing), 66 missing file, 78 bad vehicle file.
"""

from __future__ import annotations

import argparse
import math
import sys
import warnings

from windd.pipeline.errors import EX_DATAERR, EX_NOINPUT, InputDataError

EX_USAGE = 2


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="fit the force-to-wind model from calibration logs",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--vehicle", required=True, help="vehicle YAML file")
    p.add_argument("--log", action="append", required=True, help="log file (repeatable)")
    p.add_argument("--truth", action="append", required=True,
                   help="truth CSV, 'still' or 'unknown-steady[:WINDOW_S]' for the preceding "
                        "--log (repeatable)")
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument("--report", metavar="DIR", help="write report.txt/json and PNGs here")
    p.add_argument("--form", choices=("auto", "vector", "scalar", "hybrid"), default="auto",
                   help="horizontal form the daemon uses (auto: scalar where its CV error is "
                        "lower, else hybrid)")
    p.add_argument("--frame", choices=("body", "heading"), default="body",
                   help="map frame: body (force and airflow in the body's x-y plane; holds in "
                        "manoeuvres) or heading (the paper's frame C)")
    p.add_argument("--vertical-axis", choices=("auto", "ned", "body"), default="auto",
                   help="the vertical model's axis: body (along the body's z axis, the rotor "
                        "axis: the thrust answers the airflow through the disc, which in a "
                        "banked turn in wind differs from the vertical airflow; --frame body "
                        "only), ned (the NED vertical force and airflow, the paper's); auto: "
                        "body in the body frame, ned in the heading frame")
    p.add_argument("--load", choices=("auto", "off"), default="auto",
                   help="whether the map reads the load factor (auto: where the logs span it "
                        "and cross-validation prefers it)")
    t = p.add_argument_group("calibration points")
    t.add_argument("--points", choices=("auto", "steady", "time"), default="auto",
                   help="time: every usable tick (decimated) of every log; steady: one point "
                        "per steady hold; auto: steady for logs that are sequences of holds, "
                        "time for the others")
    t.add_argument("--decimate", type=float, default=0.25, metavar="S",
                   help="spacing of time-resolved points (s)")
    t.add_argument("--cv-block", type=float, default=30.0, metavar="S",
                   help="length of the stretches of flight cross-validation leaves out (s)")
    t.add_argument("--max-centres", type=int, default=600, metavar="N",
                   help="cap on the TPS centres (more points are merged into cell means)")
    g = p.add_argument_group("steady-segment selection")
    g.add_argument("--window", type=float, default=2.0, metavar="S",
                   help="steadiness window (s)")
    g.add_argument("--target-sd", type=float, default=0.15, metavar="M_S",
                   help="max SD of the true airflow per axis in a window (m/s)")
    g.add_argument("--yaw-sd", type=float, default=1.0, metavar="DEG",
                   help="max SD of the yaw in a window (deg)")
    g.add_argument("--drift", type=float, default=0.2, metavar="M_S",
                   help="max drift of 1-s means within a segment (m/s)")
    g.add_argument("--settle", type=float, default=5.0, metavar="TAU",
                   help="discarded after each change, in observer time constants")
    g.add_argument("--min-duration", type=float, default=3.0, metavar="S",
                   help="shortest segment kept after settling (s)")
    g.add_argument("--max-duration", type=float, default=None, metavar="S",
                   help="split longer segments into points of about this length (s)")
    p.add_argument("--no-noise-pass", action="store_true",
                   help="skip the second pass that measures the streaming noise for σ")
    p.add_argument("--cv", choices=("blocks", "random", "levels"), default="blocks",
                   help="folds of the cross-validation behind λ, the load input, K, J and σ: "
                        "blocks (contiguous stretches of --cv-block s, the default), random "
                        "points, or leave one speed level out")
    p.add_argument("--no-align-logs", action="store_true",
                   help="keep each log's own zero-airspeed force (by default every log with "
                        "zero-airspeed points is shifted to their common zero)")
    p.set_defaults(func=run)


_AXIS_WORDS = {"ned": "NED", "body": "along the body z axis"}
_FLAGS = {"window_s": "--window", "target_sd_max_m_s": "--target-sd",
          "yaw_sd_max_deg": "--yaw-sd", "drift_max_m_s": "--drift",
          "settle_time_constants": "--settle", "min_duration_s": "--min-duration",
          "max_duration_s": "--max-duration", "decimate_s": "--decimate",
          "block_s": "--cv-block"}
"""Parameter names of SegmentParams / PointParams → the flags that set them."""


def _flag_error(exc: ValueError) -> str:
    """A parameter error in the words of the command line."""
    msg = str(exc)
    for name, flag in sorted(_FLAGS.items(), key=lambda kv: -len(kv[0])):
        msg = msg.replace(name, flag)
    return msg.replace("segment parameter ", "")


def run(args: argparse.Namespace) -> int:
    if len(args.log) != len(args.truth):
        print(f"windd calibrate: {len(args.log)} --log but {len(args.truth)} --truth; give "
              f"one --truth (a CSV or 'still') per --log", file=sys.stderr)
        return EX_USAGE
    from windd.calib.calibrate import CalibrationOptions, calibrate
    from windd.calib.points import PointParams
    from windd.calib.segments import SegmentParams
    from windd.config import load_vehicle
    from windd.logs import LogReadError
    from windd.logs.errors import LogDamageWarning
    from windd.model_file import save_model

    vehicle = load_vehicle(args.vehicle)
    try:
        seg = SegmentParams(args.window, args.target_sd, args.yaw_sd, args.drift, args.settle,
                            args.min_duration, args.max_duration)
        pts = PointParams(args.points, args.decimate, args.cv_block)
    except ValueError as exc:
        print(f"windd calibrate: {_flag_error(exc)}", file=sys.stderr)
        return EX_USAGE
    if args.vertical_axis == "body" and args.frame != "body":
        print("windd calibrate: --vertical-axis body needs --frame body", file=sys.stderr)
        return EX_USAGE
    if args.max_centres < 20:
        print(f"windd calibrate: --max-centres must be at least 20, got {args.max_centres}",
              file=sys.stderr)
        return EX_USAGE
    opts = CalibrationOptions(segments=seg, points=pts, form=args.form,
                              noise_pass=not args.no_noise_pass,
                              align_logs=not args.no_align_logs, cv=args.cv, frame=args.frame,
                              vertical_axis=None if args.vertical_axis == "auto"
                              else args.vertical_axis, load=args.load,
                              max_centres=args.max_centres)

    def progress(msg: str) -> None:
        print(f"windd calibrate: {msg}", file=sys.stderr, flush=True)

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", LogDamageWarning)
            result = calibrate(vehicle, list(zip(args.log, args.truth, strict=True)), opts,
                               progress)
        for w in caught:
            if issubclass(w.category, LogDamageWarning):
                print(f"windd calibrate: warning: {w.message}", file=sys.stderr)
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    except FileNotFoundError as exc:
        print(f"windd calibrate: {exc}", file=sys.stderr)
        return EX_NOINPUT
    except (InputDataError, LogReadError) as exc:
        print(f"windd calibrate: {exc}", file=sys.stderr)
        return EX_DATAERR
    except ValueError as exc:
        if "unknown-steady" not in str(exc):
            raise
        print(f"windd calibrate: {exc}", file=sys.stderr)
        return EX_USAGE
    path = save_model(result.model, args.out, fingerprint=vehicle.fingerprint())
    m = result.model
    for lp in result.log_points:
        print(f"log: {lp.log_path}: {lp.describe()}")
    print(f"wrote {path}: {len(result.points)} points from {len(result.logs)} log(s), form "
          f"{m.form}, λ scalar {m.scalar.smoothing:g} / vector {m.vector.smoothing:g}, "
          f"vertical K={m.vertical.degree} J={len(m.vertical.fh_coeffs)}, CV RMS per axis "
          f"{m.meta['cv_rms_h_' + m.form]:.3f} m/s (h), {m.meta['cv_rms_v']:.3f} m/s (v), "
          f"{m.frame} frame, vertical {_AXIS_WORDS[m.vertical_axis]}, "
          f"load input {'on' if m.load_scale > 0 else 'off'}, "
          f"{m.meta.get('cv')} CV over {m.meta.get('cv_folds')} folds")
    if args.report:
        from windd.calib.report import write_report

        for p in write_report(result, args.report):
            print(f"wrote {p}")
    frame = f"{m.frame} frame"  # the map frame C the forces are in
    for w in m.meta.get("log_force_offsets_n", []):
        x, y, z = w["shift_n"]
        if not w["shifted"]:
            what = "not shifted (no zero-airspeed points with a known truth)"
        elif w.get("from") == "map":
            what = (f"shifted {x:+.3f} {y:+.3f} N (x y, {frame}), found from the map "
                    f"(unknown wind: no known zero)")
        else:
            what = (f"shifted {x:+.3f} {y:+.3f} {z:+.3f} N (x y z, {frame}) to the "
                    f"logs' common zero")
        print(f"log offset: {w['log']}: {what}; {w['zero_points']} zero-airspeed point(s)")
    for w in result.wind_windows:
        n, e, _ = w["wind_n"]
        print(f"wind (estimated, unknown-steady): {w['log']} {w['t0_s']:.0f}–"
              f"{w['t1_s']:.0f} s: north {n:+.2f} east {e:+.2f} m/s (±{w['se_m_s']:.2f})")
    if result.wind_fit is not None:
        for msg in result.wind_fit.warnings:
            print(f"warning: {msg}", file=sys.stderr)
    for g in result.coverage.gaps():
        print(f"coverage: {g}")
    if 0 in result.coverage.missing_levels:
        for w in result.wind_windows:
            n, e, _ = w["wind_n"]
            course = math.degrees(math.atan2(e, n)) % 360.0
            print(f"coverage: zero airspeed in {w['log']} {w['t0_s']:.0f}–"
                  f"{w['t1_s']:.0f} s: fly a leg on course {course:.0f}° at "
                  f"{math.hypot(n, e):.1f} m/s (downwind at the estimated wind)")
    return 0
