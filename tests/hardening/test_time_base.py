"""The autopilot time base under outliers: one frame stamped in the future neither shifts the
daemon's clock nor blanks the estimate; back-dated frames fake no reboot; WIND_COV's
time_usec never steps back except after a real reboot.

Through the daemon's own input path on a simulated local clock (tests/hardening/fuzzing.py).
"""

from __future__ import annotations

import itertools

import pytest

from tests.hardening.fuzzing import Hover, Pipeline, absurd_message, heartbeat
from windd.mavlink.dialect import dialect

VALUES = {"ATTITUDE": [0.01, -0.02, 0.3], "LOCAL_POSITION_NED": [0.0, 0.0, -10.0],
          "HIGHRES_IMU": [0.0, 0.0, -9.8]}


class WindSink:
    """A ground-station output that keeps every WIND_COV the daemon sends."""

    name = "sink"

    def __init__(self) -> None:
        self.counters: dict[str, int] = {}
        self.wind: list = []

    def send(self, msg) -> bool:
        if msg.get_type() == "WIND_COV":
            self.wind.append(msg)
        return True


def _pipeline(seed: int = 5) -> tuple[Pipeline, WindSink, Hover]:
    pl = Pipeline()
    sink = WindSink()
    pl.d.outputs.append(sink)
    hover = Hover(seed)
    pl.feed([heartbeat()])
    pl.feed(hover.frames(200))
    assert pl.d.latest.estimate.valid
    return pl, sink, hover


def _valid_ticks(pl: Pipeline, hover: Hover, ticks: int, inject=None) -> list[bool]:
    """Validity after each of ``ticks`` ticks of hover; ``inject(k)`` frames arrive in the
    middle of tick k's frames, taking no time of their own (the link's delay is unchanged)."""
    out = []
    for k in range(ticks):
        frames = hover.frames(1)
        pl.feed(frames[:1])
        if inject is not None:
            pl.feed(inject(k), dt_us=0)
        pl.feed(frames[1:])
        out.append(pl.d.latest.estimate.valid)
    return out


def _stamps_monotonic(sink: WindSink) -> bool:
    t = [m.time_usec for m in sink.wind]
    return all(b >= a for a, b in itertools.pairwise(t))


@pytest.mark.parametrize("kind", sorted(VALUES))
def test_one_frame_stamped_0_9_s_ahead_changes_nothing(kind):
    pl, sink, hover = _pipeline()
    offset = pl.d.clock.offset_us
    frame = absurd_message(kind, hover.t_us + 900_000, VALUES[kind], [0x1A3F])
    valid = _valid_ticks(pl, hover, 300, lambda k: [frame] if k == 5 else [])
    assert all(valid), f"{valid.count(False)} invalid ticks after one outlier"
    assert abs(pl.d.clock.offset_us - offset) < 20_000  # < one tick: the streams' spread
    assert pl.d.decoder.stats.rejected["time_jump"] == 1
    assert _stamps_monotonic(sink)


def test_outliers_on_one_stream_every_second_do_not_move_the_clock():
    pl, _, hover = _pipeline()
    offset = pl.d.clock.offset_us
    frame = [None]

    def inject(k):
        if k % 50:
            return []
        frame[0] = absurd_message("ATTITUDE", hover.t_us + 900_000, VALUES["ATTITUDE"], [0])
        return [frame[0]]

    valid = _valid_ticks(pl, hover, 600, inject)
    assert valid.count(False) == 0
    assert abs(pl.d.clock.offset_us - offset) < 20_000  # < one tick: the streams' spread


@pytest.mark.parametrize("back_s", [1.5, 5.0, 8.0])
def test_three_back_dated_frames_fake_no_reboot(back_s):
    """Three agreeing frames of three streams, in a burst: the old rule's reboot."""
    pl, sink, hover = _pipeline()
    resets = pl.d.counters["estimator_resets"]
    t = hover.t_us - round(back_s * 1e6)
    burst = [absurd_message(k, t + 1000 * i, VALUES[k], [0x1A3F])
             for i, k in enumerate(sorted(VALUES))]
    valid = _valid_ticks(pl, hover, 200, lambda k: burst if k == 3 else [])
    assert pl.d.decoder.stats.reboots == 0 and pl.d.counters.get("autopilot_reboots", 0) == 0
    assert pl.d.counters["estimator_resets"] == resets
    assert all(valid) and _stamps_monotonic(sink)


def test_a_run_of_back_dated_frames_interleaved_with_the_true_ones_is_no_reboot():
    """0.5 s of back-dated ATTITUDE and LOCAL_POSITION_NED between the vehicle's frames."""
    pl, _, hover = _pipeline()
    m = dialect()
    from tests.hardening.fuzzing import _mav

    mav = _mav()

    def inject(k):
        if k >= 25:
            return []
        t = hover.t_us - 3_000_000
        return [m.MAVLink_attitude_message(t // 1000, 0, 0, 0.3, 0, 0, 0).pack(mav),
                m.MAVLink_local_position_ned_message(t // 1000, 0, 0, -10, 0, 0, 0).pack(mav)]

    valid = _valid_ticks(pl, hover, 200, inject)
    assert pl.d.decoder.stats.reboots == 0
    assert all(valid[30:])


def test_a_real_reboot_is_seen_and_time_usec_restarts_only_then():
    pl, sink, hover = _pipeline()
    before = len(sink.wind)
    hover.t_us = 2_000_000  # the autopilot restarted; its streams resume near 0
    pl.feed(hover.frames(200))
    assert pl.d.decoder.stats.reboots == 1 and pl.d.counters["autopilot_reboots"] == 1
    assert pl.d.latest.estimate.valid
    t = [m.time_usec for m in sink.wind[before:]]
    backs = [i for i in range(1, len(t)) if t[i] < t[i - 1]]
    assert len(backs) == 1, backs  # once, at the reboot
    assert _stamps_monotonic(type(sink)()) and t[-1] < 6_000_000


def test_time_usec_holds_rather_than_steps_back_when_the_link_delay_grows():
    """The link delay grows by 0.3 s and stays: once the low-delay seconds leave the clock's
    window its offset grows, and the stamps must not step back."""
    pl, sink, hover = _pipeline()
    pl.local_us += 300_000  # everything from now on arrives 0.3 s later
    pl.next_tick_us += 300_000
    pl.feed(hover.frames(15 * 50))  # 15 s: longer than the 10 s window
    assert _stamps_monotonic(sink)
    assert pl.d.decoder.stats.reboots == 0
