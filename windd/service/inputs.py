"""The autopilot link's messages into the daemon: vehicle lock, decoding, alignment, clock.

Per batch of messages received at local time ``t_us`` (µs, monotonic): HEARTBEAT goes to
the vehicle lock (:mod:`windd.service.vehicle_lock`), COMMAND_ACK to the stream requests,
COMMAND_LONG to the operator commands; until the vehicle is known everything else is
counted as ``rx_before_heartbeat``. The rest is decoded (:class:`MavlinkDecoder`, whose
``horizon_us`` is the autopilot's present time plus :data:`TIME_AHEAD_US`, or
:data:`TIME_AHEAD_START_US` while the clock settles), its clock samples feed the
:class:`AutopilotClock` and its inputs the :class:`TickAligner`. A reboot the decoder
confirms resets the clock and the tick stamps and asks for the streams again.
``GLOBAL_POSITION_INT.alt`` (mm) of the vehicle is kept as the WIND_COV altitude (m).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from windd.mavlink.decode import TIME_AHEAD_START_US, TIME_AHEAD_US
from windd.mavlink.dialect import dialect
from windd.service.signing import refused_sender
from windd.service.stream_requests import is_interval_ack

if TYPE_CHECKING:
    from windd.service.daemon import Daemon

MAV_CMD_REQUEST_MESSAGE = 512


class AutopilotInput:
    """The daemon's input path (``d``: the daemon whose decoder, aligner and clock it
    feeds). ``last_input_us``: local time of the last batch that held an input;
    ``alt_m``: the vehicle's altitude (m, NaN until known)."""

    def __init__(self, d: Daemon) -> None:
        self.d = d
        self.alt_m = math.nan
        self.last_input_us: int | None = None
        self._reboots_seen = 0

    def messages(self, msgs: list[Any], t_us: int) -> None:
        """Take the pymavlink messages ``msgs`` received at local time ``t_us`` (µs)."""
        d = self.d
        dec, al, clock = d.decoder, d.aligner, d.clock
        got_input = False
        now_ap = clock.to_autopilot(t_us)
        dec.horizon_us = None if now_ap is None else now_ap + (
            TIME_AHEAD_US if clock.settled else TIME_AHEAD_START_US)
        dec.now_local_us = t_us
        for m in msgs:
            mtype = m.get_type()
            if mtype == "HEARTBEAT":
                self.heartbeat(m)
                continue
            if mtype == "COMMAND_ACK":
                if is_interval_ack(m, d.lock.locked.system_id if d.lock.locked else None,
                                   d.identity.system_id):
                    d.streams.ack(int(m.result))
                continue
            if mtype == "COMMAND_LONG":
                d.commands.command_long(m)
                continue
            if mtype == "BAD_DATA" and d.signing is not None:
                who = refused_sender(m)
                if who is not None:
                    d.signing_rejected[who] += 1
            if d.identity.system_id is None:
                d.counters["rx_before_heartbeat"] += 1
                continue
            if mtype == "GLOBAL_POSITION_INT" and m.get_srcSystem() == d.identity.system_id:
                self.alt_m = m.alt / 1000.0
            inp = dec.decode(m)
            if dec.stats.reboots != self._reboots_seen:
                self._reboots_seen = dec.stats.reboots
                self.reboot()
            cs = dec.clock_sample
            if cs is not None:
                clock.observe(t_us, cs[1], cs[0])
            if inp is None:
                continue
            al.push(inp)
            got_input = True
        if got_input:
            self.last_input_us = t_us
            if d.ticker.start is not None:
                d.phase.arrival(t_us / 1e6, d.ticker.start)

    def link_up(self) -> None:
        """Link (re)opened: ask for a HEARTBEAT now rather than wait up to its 1 s period
        (a restarted daemon estimates sooner). Broadcast while the vehicle is unknown."""
        d = self.d
        if d.identity.system_id is not None:
            return
        msg = dialect().MAVLink_command_long_message(0, 0, MAV_CMD_REQUEST_MESSAGE, 0, 0.0,
                                                    0, 0, 0, 0, 0, 0)
        d.autopilot.send(msg)
        d.counters["heartbeat_requests_sent"] += 1

    def heartbeat(self, m: Any) -> None:
        """A HEARTBEAT: lock onto the first flight controller, count other vehicles'."""
        d = self.d
        sysid, compid = m.get_srcSystem(), m.get_srcComponent()
        verdict = d.lock.offer(sysid, compid, m.type, m.autopilot)
        if verdict == "same":
            d.autopilot.vehicle_heartbeat()
        elif verdict == "locked":
            lk = d.lock.locked
            assert lk is not None
            d.identity.learn(lk.system_id)
            d.decoder.system_id = lk.system_id
            d.decoder.component_id = lk.component_id
            d.target_component = lk.component_id
            d.autopilot_type = lk.autopilot
            d.autopilot.vehicle_heartbeat()
            d.log.info("vehicle_locked", system_id=lk.system_id, component_id=lk.component_id,
                       autopilot=lk.autopilot, mav_type=lk.mav_type, why=d.lock.why())
            d.start_requests("vehicle_found")
        elif verdict == "other":
            d.counters["other_vehicle_heartbeats"] += 1
            if d.lock.ignored.get(str(sysid)) == 1:
                d.log.warning("other_vehicle_ignored", system_id=sysid, component_id=compid,
                              mav_type=m.type, autopilot=m.autopilot,
                              serving=d.identity.system_id)

    def reboot(self) -> None:
        """The decoder confirmed an autopilot reboot: a new time base from here."""
        d = self.d
        d.counters["autopilot_reboots"] += 1
        d.clock.reset()
        d.output.reboot()  # the one place the stamps may step back
        d.log.warning("autopilot_reboot", reboots=d.counters["autopilot_reboots"])
        d.start_requests("reboot")
