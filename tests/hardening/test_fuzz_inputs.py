"""Bad input: ≥ 10⁵ random and mutated frames and absurd field values through the daemon's
input path (parser → decoder → aligner → estimator); nothing escapes, nothing non-finite
enters the state, every rejection is counted by kind. Regression tests for what it found.

The longer run: ``python tools/fuzz_inputs.py --frames 2000000``.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.hardening.fuzzing import (
    ABSURD_KINDS,
    FLOAT_POOL,
    INT_POOL,
    TIME_STEPS_US,
    Hover,
    Pipeline,
    absurd_message,
    heartbeat,
    run_bulk,
    summary,
)
from windd.mavlink.decode import REJECT_KINDS
from windd.mavlink.dialect import dialect


class PackingSink:
    """A ground-station output that packs every message as TcpServerOutput does (no socket)."""

    name = "sink"

    def __init__(self) -> None:
        self.mav = dialect().MAVLink(None)
        self.counters: dict[str, int] = {}
        self.wind: list = []

    def send(self, msg) -> bool:
        msg.pack(self.mav)  # raises if a value does not fit the wire
        if msg.get_type() == "WIND_COV":
            self.wind.append(msg)
        return True


def _pipeline() -> tuple[Pipeline, PackingSink, Hover]:
    pl = Pipeline()
    sink = PackingSink()
    pl.d.outputs.append(sink)
    hover = Hover(7)
    pl.feed([heartbeat()])
    pl.feed(hover.frames(150))  # warmed up: estimates valid
    assert pl.d.latest.estimate is not None and pl.d.latest.estimate.valid
    return pl, sink, hover


@pytest.mark.timeout(240)
def test_bulk_random_and_mutated_frames():
    pl = Pipeline()
    sink = PackingSink()
    pl.d.outputs.append(sink)
    info = run_bulk(100_000, seed=11, pipeline=pl)
    s = summary(pl)
    assert s["frames"] >= 100_000
    assert s["decoder_seen"] == s["decoder_counted"]  # every message counted once
    assert set(s["decoder_rejected"]) <= set(REJECT_KINDS)
    assert s["bad_data"] > 10_000 and s["decoder_rejected"]["time_jump"] > 0
    assert set(info["mutations"]) >= {"flip", "payload_recrc", "length", "msgid", "garbage"}
    assert s["valid_ticks"] > 0.1 * s["ticks"]  # clean stretches still estimate
    assert s["valid_absurd"] == 0  # nothing beyond physical bounds was called valid
    for m in sink.wind:  # a WIND_COV is either all NaN or all finite
        vals = (m.wind_x, m.wind_y, m.wind_z, m.var_horiz, m.var_vert)
        assert all(math.isfinite(v) for v in vals) or all(math.isnan(v) for v in vals[:3])


_PIPE: list[tuple[Pipeline, PackingSink, Hover]] = []

_step = st.tuples(st.sampled_from(ABSURD_KINDS), st.sampled_from(TIME_STEPS_US),
                  st.lists(st.sampled_from(FLOAT_POOL) | st.floats(width=32), min_size=1,
                           max_size=6),
                  st.lists(st.sampled_from(INT_POOL) | st.integers(-2**40, 2**40),
                           min_size=1, max_size=5),
                  st.integers(0, 3))


@pytest.mark.timeout(480)
@settings(max_examples=250, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_step, min_size=1, max_size=25))
def test_absurd_field_values_and_timestamps(steps):
    """Derandomized: the same 250 examples on every run, so CI is reproducible. Other draws:
    ``python tools/fuzz_inputs.py --seed N``, or this test with ``derandomize=False`` and
    ``pytest --hypothesis-seed=N`` (16 seeds pass; 2 of 6 failed before the decoder fixes
    of the two regression tests below)."""
    if not _PIPE:
        _PIPE.append(_pipeline())
    pl, _sink, hover = _PIPE[0]
    st_ = pl.d.decoder.stats
    for kind, dt, floats, ints, clean_ticks in steps:
        before = st_.total_accepted + st_.total_rejected
        seen_before = pl.accounted()[0]
        pl.feed([absurd_message(kind, hover.t_us + dt, floats, ints)], dt_us=0)
        seen, _ = pl.accounted()
        assert st_.total_accepted + st_.total_rejected - before == seen - seen_before
        pl.feed(hover.frames(clean_ticks))
    assert set(st_.rejected) <= set(REJECT_KINDS)
    pl.feed(hover.frames(130))  # back to clean telemetry: the estimate recovers
    assert pl.d.latest.estimate.valid, summary(pl)


# ---------------------------------------------------------------- regressions
@pytest.mark.parametrize("t_us", [2**64 - 1, 2**63, 10**15])
def test_one_frame_far_in_the_future_is_rejected_not_a_reboot(t_us):
    """Found by fuzzing: a HIGHRES_IMU stamped near 2⁶⁴ µs dragged the autopilot clock ahead
    (WIND_COV.time_usec overflowed uint64 and packing raised inside the tick) and the next
    good frame looked like a reboot (2 s of warm-up lost)."""
    pl, sink, hover = _pipeline()
    resets = pl.d.counters["estimator_resets"]
    pl.feed([absurd_message("HIGHRES_IMU", t_us, [0.0, 0.0, -9.8], [0x1A3F])])
    pl.tick()  # a tick right after the bad frame: time_usec must still fit
    pl.feed(hover.frames(20))
    assert pl.d.decoder.stats.rejected["time_jump"] == 1
    assert pl.d.decoder.stats.reboots == 0
    assert pl.d.counters["estimator_resets"] == resets
    assert pl.d.latest.estimate.valid
    assert max(m.time_usec for m in sink.wind) < hover.t_us + 1_000_000


@pytest.mark.parametrize("kind", ["ATTITUDE", "LOCAL_POSITION_NED", "HIGHRES_IMU"])
def test_one_frame_far_in_the_past_is_no_reboot(kind):
    """Found by fuzzing: one CRC-valid frame stamped > 1 s back reset the estimator."""
    pl, _, hover = _pipeline()
    vals = [0.0, 0.0, -9.8] if kind == "HIGHRES_IMU" else [0.0, 0.0, 0.5]
    pl.feed([absurd_message(kind, hover.t_us - 3_000_000, vals, [0x1A3F])])
    pl.feed(hover.frames(20))
    assert pl.d.decoder.stats.reboots == 0 and pl.d.latest.estimate.valid
    assert pl.d.decoder.stats.rejected["time_jump"] == 1


@pytest.mark.parametrize("imu", [True, False])
def test_a_real_reboot_is_still_seen_and_resets(imu):
    """Found by the live reboot test: ESC_TELEMETRY (stamped with the link's latest time,
    still the old one) must not cancel the pending jump of the timestamped streams, or an
    ArduPilot that sends no HIGHRES_IMU until asked again is never seen to reboot."""
    pl, _, hover = _pipeline()
    hover.t_us = 300_000  # the autopilot restarted: every stream's clock near 0
    pl.feed(hover.frames(40, imu=imu))  # a new time base needs 0.3 s of it, 2 streams
    assert pl.d.decoder.stats.reboots == 1
    assert pl.d.counters["autopilot_reboots"] == 1
    assert not pl.d.latest.estimate.valid
    pl.feed(hover.frames(130))
    assert pl.d.latest.estimate.valid and pl.d.latest.stamp_us < 4_000_000  # the new base


def test_a_confirmed_burst_from_the_future_is_undone_by_the_true_time_base():
    """Found by fuzzing: three agreeing ATTITUDEs 1000 s ahead were confirmed as a new time
    base; the other streams, reset, went on at the true time, the attitude stream stayed
    rejected (its back-step never confirmed while they flowed) and the ESC times, borrowed
    from the link clock, stayed 1000 s ahead: the aligner saw a reboot at every message."""
    pl, _, hover = _pipeline()
    for _ in range(3):
        pl.feed([absurd_message("ATTITUDE", hover.t_us + 1_000_000_000, [0.0], [0])])
    pl.feed(hover.frames(130))
    assert pl.d.latest.estimate.valid, summary(pl)
    assert pl.d.decoder.latest_time_us < hover.t_us + 1_000_000


def test_one_stray_quaternion_does_not_mute_attitude():
    """Found by fuzzing: one ATTITUDE_QUATERNION made every later ATTITUDE "superseded",
    though no other quaternion came: the attitude went stale for good."""
    pl, _, hover = _pipeline()
    pl.feed([absurd_message("ATTITUDE_QUATERNION", hover.t_us, [0.0, 1.0, 0.0], [1])])
    pl.feed(hover.frames(130))
    assert pl.d.latest.estimate.valid, summary(pl)
    assert pl.d.decoder.stats.rejected["superseded"] > 0   # while it was fresh


def test_a_system_time_from_the_future_does_not_move_the_esc_clock():
    pl, _, hover = _pipeline()
    pl.feed([absurd_message("SYSTEM_TIME", 10**15, [], [])])
    pl.feed(hover.frames(20))
    assert pl.d.decoder.latest_time_us < hover.t_us + 1_000_000
    assert pl.d.latest.estimate.valid


def test_tcp_output_survives_an_unpackable_message():
    from windd.service.endpoint_url import parse_url
    from windd.service.links import Identity, TcpServerOutput

    out = TcpServerOutput("gcs0", parse_url("tcpin:127.0.0.1:0", ("tcpin",)), Identity(1),
                          None)

    class _W:  # a connected client's writer
        class transport:
            @staticmethod
            def is_closing() -> bool:
                return False

            @staticmethod
            def get_write_buffer_size() -> int:
                return 0

        def write(self, b: bytes) -> None:
            raise AssertionError("nothing to write")

    out.clients.add(_W())  # type: ignore[arg-type]
    bad = dialect().MAVLink_wind_cov_message(2**64, 0, 0, 0, 0, 0, 0, 0, 0)
    assert out.send(bad) is False and out.counters["tx_errors"] == 1
