"""Random streams of one simulated flight, keyed by (seed, scenario, flight, controller).

Every random draw of a flight — its wind and gusts, its turbulence, the sensors' per-flight
offsets and noise, the attitude estimator's and the velocity estimate's errors, the ESC
noise, the rotors' wake unsteadiness — comes from a :class:`FlightKey`, so two scenarios
flown with the same ``seed`` (a calibration flight and a validation flight) draw
independent errors, and the same key reproduces a flight exactly. What the airframe *is*
(its constants, the IMU unit's fixed offset, the motion-capture markers' misalignment) is
not drawn: it is the same on every flight.

Strings enter the entropy through a stable hash (BLAKE2b, 128 bits), never Python's salted
``hash()``; every field has a fixed width, so no two keys share an entropy list.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

DEFAULT_CONTROLLER = "baseline"
"""The controller variant a flight uses unless told otherwise."""

_U32 = 0xFFFFFFFF


def text_words(text: str) -> tuple[int, int, int, int]:
    """Four uint32 words of the BLAKE2b-128 digest of ``text`` (UTF-8): a hash that is the
    same in every process and on every machine."""
    d = hashlib.blake2b(text.encode("utf-8"), digest_size=16).digest()
    return tuple(int.from_bytes(d[4 * i:4 * i + 4], "little") for i in range(4))  # type: ignore[return-value]


@dataclass(frozen=True)
class FlightKey:
    """Identity of one flight's random draws. ``seed`` in [0, 2⁶⁴), ``flight`` (the flight
    index: another battery, another day) in [0, 2³²)."""

    seed: int
    scenario: str
    flight: int = 0
    controller: str = DEFAULT_CONTROLLER

    def __post_init__(self) -> None:
        if not 0 <= self.seed < 2**64:
            raise ValueError(f"seed must be in [0, 2**64), got {self.seed}")
        if not 0 <= self.flight < 2**32:
            raise ValueError(f"flight must be in [0, 2**32), got {self.flight}")

    def entropy(self, stream: str) -> list[int]:
        """The SeedSequence entropy of ``stream`` (e.g. "sensors", "wind") of this flight."""
        return [self.seed & _U32, self.seed >> 32, self.flight, *text_words(self.scenario),
                *text_words(self.controller), *text_words(stream)]

    def sequence(self, stream: str) -> np.random.SeedSequence:
        return np.random.SeedSequence(self.entropy(stream))

    def rng(self, stream: str) -> np.random.Generator:
        return np.random.default_rng(self.sequence(stream))
