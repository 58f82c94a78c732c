"""One estimator tick and what it sends: WIND_COV (and WIND, MAV_CMD_EXTERNAL_WIND_ESTIMATE)
to the autopilot and the ground-station outputs, and the companion's HEARTBEAT.

A tick at local loop time ``t`` (s) is stamped in the autopilot's time base
(:class:`~windd.service.clock.AutopilotClock`, µs); the stamps never step back except across
an autopilot reboot (:meth:`TickOutput.reboot`): a stamp at or before the previous one is
held at previous + 1 µs. The aligned sample goes to :meth:`WindEstimator.step`; without a
clock yet the estimate is INPUT_INVALID (counted as ``NO_CLOCK``). WIND_COV goes out every
``out_every`` ticks once the vehicle is known: the estimate when valid, else NaN wind and
variances (a number is only ever sent in the tick that computed it). ``time_usec`` is the
stamp clamped to uint64.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
from typing import TYPE_CHECKING

from windd.core.estimator import Estimate, EstimateFlag
from windd.core.telemetry import SampleFlag
from windd.mavlink.dialect import dialect
from windd.mavlink.wind_messages import encode_external_wind_estimate, encode_wind, encode_wind_cov
from windd.service.identity import now_us

if TYPE_CHECKING:
    from windd.service.daemon import Daemon

MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_AUTOPILOT_INVALID = 8
MAV_STATE_ACTIVE = 4
NAN3 = (math.nan, math.nan, math.nan)
UINT64_MAX = (1 << 64) - 1
_WARMING_UP, _RESET = int(EstimateFlag.WARMING_UP), int(EstimateFlag.RESET)


class TickOutput:
    """The daemon's tick (``d``: the daemon whose clock, aligner, estimator and links it
    uses). ``state`` ("valid", "warming_up", "invalid") is logged when it changes."""

    def __init__(self, d: Daemon) -> None:
        self.d = d
        self.last_stamp: int | None = None
        self.state = "none"
        self._last_wd = 0.0

    def reboot(self) -> None:
        """The autopilot rebooted: the next stamp may be earlier than the last."""
        self.last_stamp = None

    def tick(self, deadline_s: float, woke_s: float) -> None:
        """One tick due at loop time ``deadline_s`` (s), run at ``woke_s`` (s)."""
        d = self.d
        t_local = round(deadline_s * 1e6)
        stamp = d.clock.to_autopilot(t_local)
        if stamp is not None:
            last = self.last_stamp
            if last is not None and stamp <= last:  # the clock's offset grew: hold, not back
                stamp = last + 1
            self.last_stamp = stamp
        sample = d.aligner.tick(stamp if stamp is not None else 0)
        if stamp is None:
            est = Estimate(0, NAN3, NAN3, NAN3, math.nan, math.nan, EstimateFlag.INPUT_INVALID)
            d.invalid_reasons["NO_CLOCK"] += 1
        else:
            est = d.estimator.step(sample)
        d.latest.estimate, d.latest.stamp_us = est, stamp
        eflags = int(est.flags)  # int arithmetic: IntFlag operators cost µs each
        valid = est.valid
        state = "valid" if valid else ("warming_up" if eflags & _WARMING_UP else "invalid")
        if state != self.state:
            self.state = state
            d.log.info("estimate_state", state=state, flags=int(est.flags),
                       inputs=int(sample.flags), autopilot_time_us=stamp)
        c = d.counters
        if eflags & _RESET:
            c["estimator_resets"] += 1
        if valid:
            c["valid"] += 1
        else:
            c["invalid"] += 1
            if stamp is not None:
                self.count_reasons(sample.flags, est.flags)
        k = d.ticker.ticks
        sysid = d.identity.system_id
        if k % d.out_every == 0 and sysid is not None:
            self.send_wind(est, stamp or 0)
            last_in = d.inputs.last_input_us
            if last_in is not None and valid:
                d.latency_ms.append((now_us() - last_in) / 1e3)
        if (d.cfg.output.external_wind_estimate and valid
                and k % d.ext_every == 0 and sysid is not None):
            d.autopilot.send(encode_external_wind_estimate(
                sysid, d.target_component, est.wind_n, est.sigma_h, math.nan))
            c["external_wind_sent"] += 1
        wd = d.notifier.watchdog_s
        if wd is not None and woke_s - self._last_wd >= wd / 4:
            self._last_wd = woke_s
            d.notifier.watchdog()
        # Phase advice 1 s after start (ticks follow the bursts before the warm-up ends), then
        # every 5 s (the autopilot's clock drifts against ours).
        rate = d.rate_hz
        if k % round(5 * rate) == round(5 * rate) - 1 or k == round(rate) - 1:
            shift = d.phase.advice()
            if shift:
                d.ticker.shift(shift)

    def count_reasons(self, sflags: SampleFlag, eflags: EstimateFlag) -> None:
        """Count an invalid tick's input flags and estimator flags by name."""
        r = self.d.invalid_reasons
        for f in SampleFlag:
            if f and sflags & f:
                r[f.name or str(int(f))] += 1
        for f in (EstimateFlag.NO_MODEL, EstimateFlag.WARMING_UP, EstimateFlag.IMPLAUSIBLE):
            if eflags & f:
                r[f.name or str(int(f))] += 1

    def send_wind(self, est: Estimate, stamp: int) -> None:
        """WIND_COV of ``est`` at autopilot time ``stamp`` (µs) to the autopilot (when
        configured) and every output; WIND too when configured and valid."""
        d = self.d
        stamp = min(max(stamp, 0), UINT64_MAX)  # WIND_COV.time_usec is uint64
        if est.valid:
            msg = encode_wind_cov(stamp, est.wind_n, est.sigma_h, est.sigma_v, d.inputs.alt_m,
                                  est.sigma_h, est.sigma_v)
        else:
            msg = encode_wind_cov(stamp, NAN3, math.nan, math.nan, math.nan, 0.0, 0.0)
        wind = encode_wind(est.wind_n) if (d.cfg.output.wind and est.valid) else None
        if d.cfg.output.to_autopilot:
            d.autopilot.send(msg)
        for o in d.outputs:
            o.send(msg)
            if wind is not None:
                o.send(wind)
        d.counters["wind_cov_sent"] += 1

    async def heartbeats(self, stop: asyncio.Event) -> None:
        """Until ``stop``: the companion's HEARTBEAT (MAV_TYPE_ONBOARD_CONTROLLER,
        MAV_AUTOPILOT_INVALID) at ``output.heartbeat_hz`` to the autopilot once the vehicle
        is known (on a ``udpout`` link before too: the autopilot learns our address from
        it), and to the outputs once the vehicle is known."""
        d = self.d
        mod = dialect()
        period = 1.0 / d.cfg.output.heartbeat_hz
        provisional = d.autopilot.ep.kind == "udpout"
        while not stop.is_set():
            if d.identity.system_id is not None or provisional:
                hb = mod.MAVLink_heartbeat_message(MAV_TYPE_ONBOARD_CONTROLLER,
                                                   MAV_AUTOPILOT_INVALID, 0, 0,
                                                   MAV_STATE_ACTIVE, 3)
                d.autopilot.send(hb)
                if d.identity.system_id is not None:
                    for o in d.outputs:
                        o.send(hb)
                d.counters["heartbeats_sent"] += 1
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), period)
