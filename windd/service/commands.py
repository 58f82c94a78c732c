"""Operator commands: the control socket's text commands and the bias-trim COMMAND_LONG.

Commands: ``status``, ``trim-start``, ``trim-finish``, ``trim-revert``; each answers
``{"ok": bool, "text": str, ...}``. A ground station reaches the trim over MAVLink with
COMMAND_LONG ``bias_trim.command`` addressed to this companion (component 191) and
``param1`` 1 = start, 0 = finish, -1 = revert; the answer is a COMMAND_ACK (ACCEPTED,
DENIED, or UNSUPPORTED when the trim is off) and a STATUSTEXT of at most 50 characters.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from windd.mavlink.dialect import dialect
from windd.service.identity import COMPANION_COMPONENT

if TYPE_CHECKING:
    from windd.service.daemon import Daemon

TRIM_ACTIONS = {1: "trim-start", 0: "trim-finish", -1: "trim-revert"}
"""COMMAND_LONG param1 (rounded) → command."""


class Commands:
    """The daemon's command handling (``d``: the daemon whose trim and status it uses)."""

    def __init__(self, d: Daemon) -> None:
        self.d = d

    def command(self, cmd: str) -> dict[str, Any]:
        """One operator command (control socket or MAVLink): ``{"ok", "text", ...}``."""
        d = self.d
        if cmd == "status":
            return {"ok": True, "text": d.status_text(),
                    "trim": d.trim.status() if d.trim else None,
                    **{k: v for k, v in d.snapshot().items()
                       if k in ("uptime_s", "ticks", "missed_ticks", "system_id")}}
        if cmd not in ("trim-start", "trim-finish", "trim-revert"):
            return {"ok": False, "text": f"unknown command {cmd!r}: status, trim-start, "
                    "trim-finish, trim-revert"}
        if d.trim is None:
            why = ("no model" if d.estimator.model is None
                   else "bias_trim.enabled is false in the config")
            return {"ok": False, "text": f"bias trim is off ({why})"}
        stamp = d.latest.stamp_us
        if cmd == "trim-revert":
            ok, text = d.trim.revert()
        elif stamp is None:
            ok, text = False, "no autopilot time yet (no telemetry)"
        elif cmd == "trim-start":
            ok, text = d.trim.start(stamp)
        else:
            ok, text = d.trim.finish(stamp)
        return {"ok": ok, "text": text, "trim": d.trim.status()}

    def command_long(self, m: Any) -> None:
        """COMMAND_LONG from the autopilot link (a ground station's, routed by the autopilot):
        only the bias-trim command, only addressed to this companion."""
        d = self.d
        if (m.command != d.cfg.bias_trim.command
                or m.target_component != COMPANION_COMPONENT
                or m.target_system not in (0, d.identity.system_id)):
            return
        d.counters["commands_received"] += 1
        p1 = float(m.param1)
        action = TRIM_ACTIONS.get(round(p1)) if math.isfinite(p1) else None
        reply = (self.command(action) if action else
                 {"ok": False, "text": "param1: 1 = start, 0 = finish, -1 = revert"})
        mod = dialect()
        result = (mod.MAV_RESULT_ACCEPTED if reply["ok"] else
                  mod.MAV_RESULT_UNSUPPORTED if d.trim is None else mod.MAV_RESULT_DENIED)
        d.autopilot.send(mod.MAVLink_command_ack_message(
            m.command, result, 0, 0, m.get_srcSystem(), m.get_srcComponent()))
        text = ("windd: " + reply["text"])[:50]
        d.autopilot.send(mod.MAVLink_statustext_message(
            mod.MAV_SEVERITY_INFO if reply["ok"] else mod.MAV_SEVERITY_WARNING, text.encode()))

    def trim_event(self, event: str, fields: dict[str, Any]) -> None:
        """A bias-trim event: logged (a refusal or failure as a warning), applied trims
        counted as ``bias_trims_applied``."""
        d = self.d
        refused = event == "bias_trim" and not fields.get("accepted", True)
        level = d.log.warning if refused or event.endswith("failed") else d.log.info
        level(event, **fields)
        if event == "bias_trim_applied":
            d.counters["bias_trims_applied"] += 1
