"""The daemon's operator trim of the force offset (config ``bias_trim``, off by default).

The operator marks a hover — ``windd trim start`` / ``windd trim finish`` on the companion
(the control socket), or MAV_CMD_USER_1 (param1 1 = start, 0 = finish, -1 = revert) sent
to component 191 through the autopilot. While marked, the estimator collects its own
observer force and offset readings (:mod:`windd.core.trim`). At the finish the hover is
measured — by the heading turned ≥ 360° in any steady wind (a rotation trim), otherwise as
a still-air hover — checked and bounded; an accepted trim is the force offset the estimator
subtracts from then on (a subtraction: it applies at the next tick). Trims never
accumulate: each measures the offset against the calibrated model. ``revert`` goes back to
the calibration's own zero.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from windd.core.estimator import WindEstimator
from windd.core.trim import TrimParams


class TrimController:
    """One marked hover at a time; results go to ``on_result(event, fields)`` (the log)."""

    def __init__(self, estimator: WindEstimator, params: TrimParams,
                 on_result: Callable[[str, dict[str, Any]], None]) -> None:
        self.estimator = estimator
        self.params = params
        self.on_result = on_result
        self.applied: dict[str, Any] | None = None

    @property
    def marking(self) -> bool:
        return self.estimator.trim_active

    def start(self, time_us: int) -> tuple[bool, str]:
        self.estimator.trim_start(time_us, self.params)
        self.on_result("bias_trim_mark", {"action": "start", "time_us": time_us})
        p = self.params
        return True, (f"marking a hover: hold still for at least "
                      f"{p.min_duration_s + p.settle_s:g} s in still air, or turn through "
                      f"{p.rotation_min_deg:g}° over {p.rotation_min_s + p.settle_s:g}–60 s "
                      f"in any steady wind, then finish")

    def finish(self, time_us: int) -> tuple[bool, str]:
        """End the mark; an accepted trim applies at the next tick."""
        if not self.estimator.trim_active:
            return False, "no hover is being marked (start first)"
        result = self.estimator.trim_finish(time_us)
        self.on_result("bias_trim", result.as_dict())
        if not result.accepted:
            return False, f"trim refused: {result.reason}"
        self.applied = result.as_dict()
        self.on_result("bias_trim_applied", {"trim_n": list(result.trim_n),
                                             "kind": result.kind, "sd_n": list(result.sd_n)})
        t, sd = result.trim_n, result.sd_n
        return True, (f"{result.kind} trim applied: ({t[0]:+.2f} ± {sd[0]:.2f}, "
                      f"{t[1]:+.2f} ± {sd[1]:.2f}, {t[2]:+.2f}) N")

    def revert(self) -> tuple[bool, str]:
        self.estimator.clear_offset()
        self.applied = None
        self.on_result("bias_trim_reverted", {})
        return True, "back to the calibration's own zero"

    def status(self) -> dict[str, Any]:
        st = self.estimator.offset_state()
        return {"marking": self.marking, "applied": self.applied,
                "offset_n": list(st.b), "offset_learning": st.learning,
                "offset_updates": st.updates, "offset_bound_n": st.bound_n,
                "offset_at_bound": st.at_bound}
