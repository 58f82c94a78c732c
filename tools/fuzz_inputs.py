#!/usr/bin/env python3
"""The long fuzz run: random and mutated MAVLink frames, and frames with absurd field values
and timestamps, through the daemon's input path (parser → decoder → aligner → estimator →
WIND_COV encoding), checking its state after every tick (tests/hardening/fuzzing.py).

Per round: 100 ticks of clean hover telemetry, 100 ticks of it mutated (bit flips, payload
bytes with a recomputed CRC, truncation, extension, wrong length byte, unknown ids, garbage,
splices, zeroed payloads) and ``--absurd`` frames of a used type with field values drawn
from NaN, ±Inf, huge, denormal, negative and absurd RPM, fields_updated = 0, and timestamps
repeated, stepped back and jumped forward. Any exception or non-finite state stops the run
(exit 1), as does a valid estimate beyond physical bounds (``valid_absurd``: |horizontal|
> 40 m/s or |vertical| > 10 m/s). Prints the counts (frames, rejections by kind, ticks,
valid ticks, valid_absurd) as a table and one JSON line.

    python tools/fuzz_inputs.py [--frames 2000000] [--seed 0]
"""

from __future__ import annotations

import argparse
import io
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=2_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--absurd", type=int, default=50, help="absurd-value frames per round")
    a = ap.parse_args(argv)

    import numpy as np

    from tests.hardening.fuzzing import (
        ABSURD_KINDS,
        FLOAT_POOL,
        INT_POOL,
        TIME_STEPS_US,
        Hover,
        Pipeline,
        absurd_message,
        heartbeat,
        mutate,
        summary,
    )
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
