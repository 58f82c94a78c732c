"""MAVLink 2 message signing on the autopilot link: the key, the timestamp, the policy.

The key comes from a file that only its owner may access (mode 0600 or stricter: a key that
group or others can read is refused, exit 78). The file holds the 32-byte secret as raw
bytes or as 64 hex digits, or else a passphrase whose SHA-256 is the key (MAVProxy's
``signing setup PASSPHRASE`` does the same, so both ends can be set up alike).

The signing timestamp (10 µs units since 2015-01-01, the MAVLink spec's) must never go
back: a receiver accepts a new stream only within a minute of its own timestamp, and a
companion without a real-time clock may boot with its clock in 1970. So the timestamp is
persisted — atomically (temporary file, fsync, rename), every :data:`SAVE_INTERVAL_S` and at
exit — and on start the link begins at ``max(wall clock, saved + RESTART_MARGIN)``. The margin
covers what was used after the last save, so a restart never reopens a window in which
frames recorded before it (ours or the autopilot's) would be accepted again.

Incoming frames must be signed with the key; unsigned ones are rejected (counted by
pymavlink's ``reject_count``) unless ``allow_unsigned`` is configured.
"""

from __future__ import annotations

import asyncio
import contextlib
import hashlib
import os
import stat
import tempfile
import time
from collections import Counter
from pathlib import Path
from typing import Any

from windd.schema import ConfigError

EPOCH_2015_S = 1_420_070_400
SAVE_INTERVAL_S = 10.0
RESTART_MARGIN = 80 * 100_000
"""Added to the saved timestamp at start (10 µs units = 80 s): pymavlink (like the MAVLink
C library) accepts a new stream whose timestamp is at most 60 s behind its own, and up to one
save interval (10 s of the autopilot's clock, plus one count per frame) may have been seen
after the last save; 10 s to spare."""


def load_key(path: str | Path) -> bytes:
    """The 32-byte secret from ``path``; :class:`ConfigError` naming the file when it is
    missing, unreadable, empty or accessible by group or others."""
    p = Path(path)
    key = f"{p}"
    try:
        st = p.stat()
    except OSError as exc:
        raise ConfigError(key, f"a readable signing key file ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(key, "a regular file holding the signing key")
    if st.st_mode & 0o077:
        raise ConfigError(key, f"a signing key file only its owner can access (mode is "
                               f"{stat.S_IMODE(st.st_mode):04o}; chmod 600 {p})")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(key, f"a readable signing key file ({exc.strerror or exc})") from None
    text = raw.strip()
    if not text:
        raise ConfigError(key, "a signing key file that is not empty")
    if len(raw) == 32:
        return raw
    with contextlib.suppress(ValueError):
        hexed = bytes.fromhex(text.decode("ascii"))
        if len(hexed) == 32:
            return hexed
    return hashlib.sha256(text).digest()


def wall_timestamp() -> int:
    """The signing timestamp of the wall clock now (10 µs units since 2015)."""
    return max(0, int((time.time() - EPOCH_2015_S) * 100_000))


def read_timestamp(path: Path) -> int | None:
    """The saved timestamp, or None when there is none (or it is unreadable)."""
    try:
        return int(path.read_text().strip())
    except (OSError, ValueError):
        return None


def write_timestamp(path: Path, value: int) -> None:
    """Save ``value`` atomically: a reader sees the old or the new number, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".signing-", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{int(value)}\n")
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class Signing:
    """The link's signing state across reconnects and restarts."""

    def __init__(self, key: bytes, timestamp_file: Path, allow_unsigned: bool = False,
                 link_id: int = 0) -> None:
        self.key = key
        self.timestamp_file = timestamp_file
        self.allow_unsigned = allow_unsigned
        self.link_id = link_id
        saved = read_timestamp(timestamp_file)
        self.timestamp = max(wall_timestamp(), (saved or 0) + RESTART_MARGIN)
        """The next timestamp to use (10 µs units since 2015)."""
        self.saves = 0
        self._mav: Any = None

    def _allow(self, mav: Any, msg_id: int) -> bool:
        return self.allow_unsigned

    def apply(self, conn: Any) -> None:
        """Set up signing on a freshly opened pymavlink connection."""
        conn.setup_signing(self.key, sign_outgoing=True, allow_unsigned_callback=self._allow,
                           initial_timestamp=self.timestamp, link_id=self.link_id)
        self._mav = conn.mav

    def release(self) -> None:
        """The connection is closing: keep its timestamp, save it."""
        self.sync()
        self._mav = None
        self.save()

    def sync(self) -> int:
        """Take the live connection's timestamp (and the wall clock, if ahead)."""
        mav = self._mav
        if mav is not None:
            self.timestamp = max(self.timestamp, int(mav.signing.timestamp))
            wall = wall_timestamp()
            if wall > mav.signing.timestamp:
                mav.signing.timestamp = wall
        return self.timestamp

    def save(self) -> None:
        self.sync()
        write_timestamp(self.timestamp_file, self.timestamp)
        self.saves += 1

    def counters(self) -> dict[str, int]:
        mav = self._mav
        if mav is None:
            return {}
        s = mav.signing
        return {"good": s.goodsig_count, "bad": s.badsig_count, "unsigned_accepted":
                s.unsigned_count, "rejected": s.reject_count}


def from_config(sc: Any, resolve: Any, source: str | None) -> Signing | None:
    """The autopilot link's :class:`Signing` from ``autopilot.signing`` (``sc``; None: an
    unsigned link). ``resolve`` makes config paths absolute. The timestamp file is
    ``timestamp_file``, else ``signing.timestamp`` in systemd's ``STATE_DIRECTORY``, else
    beside the key file. A bad key file is a :class:`ConfigError` naming
    ``autopilot.signing.key_file``."""
    if sc is None:
        return None
    key_path = resolve(sc.key_file)
    assert key_path is not None
    try:
        key = load_key(key_path)
    except ConfigError as exc:  # name the config key and file as well as the key file
        raise ConfigError("autopilot.signing.key_file", exc.expected, str(key_path),
                          source) from None
    if sc.timestamp_file:
        ts = resolve(sc.timestamp_file)
    elif os.environ.get("STATE_DIRECTORY"):
        ts = Path(os.environ["STATE_DIRECTORY"].split(":")[0]) / "signing.timestamp"
    else:
        ts = key_path.with_name(key_path.name + ".timestamp")
    assert ts is not None
    return Signing(key, ts, sc.allow_unsigned, sc.link_id)


async def keep_saved(signing: Signing, stop: asyncio.Event, counters: Counter[str],
                     log: Any) -> None:
    """Until ``stop``: save the timestamp every :data:`SAVE_INTERVAL_S` (a failed save is
    counted as ``signing_save_errors`` and logged, never fatal)."""
    while not stop.is_set():
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), SAVE_INTERVAL_S)
        try:
            signing.save()
        except OSError as exc:
            counters["signing_save_errors"] += 1
            log.warning("signing_timestamp_not_saved", error=str(exc),
                        file=str(signing.timestamp_file))


def refused_sender(m: Any) -> tuple[int, str] | None:
    """(sending system id, "bad signature" | "unsigned") of a frame the signing refused
    (pymavlink's BAD_DATA "Invalid signature": the raw header gives the system id and the
    MAVLink 2 signed flag); None for any other BAD_DATA."""
    if getattr(m, "reason", "") != "Invalid signature":
        return None
    data = bytes(m.data)
    if len(data) >= 10 and data[0] == 0xFD:
        return data[5], "bad signature" if data[2] & 1 else "unsigned"
    if len(data) >= 6 and data[0] == 0xFE:
        return data[3], "unsigned"
    return None
