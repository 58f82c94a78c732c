"""Errors and issues of the log readers.

Policy (the same for every format):

* Damage the reader can step over (a corrupt .tlog record, an unparsable CSV line) is an
  :class:`LogIssue` with its position; reading goes on after it.
* Damage that ends the file early (truncation, a broken header) is an issue too; what was
  read before it is kept.
* :func:`windd.logs.read_log_detailed` returns the log with all issues; :func:`windd.logs.
  read_log` raises :class:`LogReadError` on the first issue, carrying the partial
  :class:`~windd.core.telemetry.TelemetryLog` (``err.partial``) and every issue
  (``err.issues``), so a caller can still decide to use what was read.
* A log without a required stream (attitude, velocity, thrust) raises
  :class:`MissingStreamsError` (a :class:`LogReadError`) naming the streams and the
  topics/messages looked for; ``err.partial`` holds the streams that were found, and
  ``err.issues`` any damage met on the way (the message names the first).
"""

from __future__ import annotations

from dataclasses import dataclass

from windd.core.telemetry import TelemetryLog


@dataclass(frozen=True)
class LogIssue:
    """One problem in a log: ``position`` like ``"byte 1234"`` or ``"line 17"``."""

    position: str
    message: str

    def __str__(self) -> str:
        return f"{self.position}: {self.message}"


class LogReadError(Exception):
    """A log could not be read cleanly. ``path``, ``position``, ``issues`` (all problems),
    ``partial`` (what was read before/around them, or None if nothing could be read)."""

    def __init__(
        self,
        path: str,
        message: str,
        *,
        position: str | None = None,
        issues: list[LogIssue] | None = None,
        partial: TelemetryLog | None = None,
    ) -> None:
        self.path = str(path)
        self.position = position
        self.issues = list(issues or [])
        self.partial = partial
        where = f"{self.path}: {position}: " if position else f"{self.path}: "
        more = len(self.issues) - 1
        tail = f" (and {more} more issue{'s' if more > 1 else ''})" if more > 0 else ""
        super().__init__(where + message + tail)
        self._args = (path, message)
        self._kw = {"position": position, "issues": self.issues, "partial": partial}

    def __reduce__(self):  # type: ignore[override]
        # Exception pickles its args (the composed text), not __init__'s arguments: an error
        # raised in a worker process would fail to unpickle and hide itself.
        return (_rebuild, (type(self), self._args, self._kw, self.__dict__))


def _rebuild(cls: type, args: tuple, kw: dict, state: dict) -> LogReadError:
    err = LogReadError.__new__(cls)
    LogReadError.__init__(err, *args, **kw)
    err.__dict__.update(state)
    return err


class MissingStreamsError(LogReadError):
    """Required input streams absent; ``missing`` names them (e.g. ``["thrust"]``)."""

    def __init__(
        self, path: str, missing: list[str], detail: str, partial: TelemetryLog | None = None
    ) -> None:
        self.missing = list(missing)
        super().__init__(path, f"missing {', '.join(missing)} stream(s): {detail}", partial=partial)


class LogDamageWarning(UserWarning):
    """A damaged log was used for what could be read; the message names the file, how many
    issues were met and the first few (what was skipped)."""

    def __init__(self, path: str, issues: list[LogIssue], shown: int = 3) -> None:
        self.path = str(path)
        self.issues = list(issues)
        n = len(self.issues)
        head = "; ".join(str(i) for i in self.issues[:shown])
        more = f"; and {n - shown} more" if n > shown else ""
        super().__init__(f"{self.path}: damaged log, used what was readable — {n} "
                         f"issue{'s' if n != 1 else ''} skipped: {head}{more}")


class UnknownFormatError(LogReadError):
    """The file is not a log format windd reads."""
