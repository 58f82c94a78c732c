"""Who the daemon speaks as on every link: the vehicle's system id and component 191.

Each connection's ``MAVLink`` packer is attached to one :class:`Identity`; once the
vehicle's system id is learnt (its HEARTBEAT), every attached packer sends as that id.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any

COMPANION_COMPONENT = 191
"""MAV_COMP_ID_ONBOARD_COMPUTER."""


def now_us() -> int:
    """Local monotonic time, µs (the event loop's clock)."""
    return time.monotonic_ns() // 1000


class Identity:
    """Who the daemon speaks as: the vehicle's system id and component 191."""

    def __init__(self, system_id: int | None) -> None:
        self.system_id = system_id
        self.configured = system_id is not None
        self._links: list[Any] = []

    def attach(self, mav: Any) -> None:
        mav.srcSystem = self.system_id or 1
        mav.srcComponent = COMPANION_COMPONENT
        self._links.append(mav)

    def detach(self, mav: Any) -> None:
        with contextlib.suppress(ValueError):
            self._links.remove(mav)

    def learn(self, system_id: int) -> bool:
        """Adopt the vehicle's id (unless configured); True if it changed."""
        if self.configured or system_id == self.system_id:
            return False
        self.system_id = system_id
        for mav in self._links:
            mav.srcSystem = system_id
        return True
