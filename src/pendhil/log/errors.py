"""Errors of the session logs (all :class:`pendhil.errors.PendhilError`)."""

from __future__ import annotations

from ..errors import PendhilError


class LogError(PendhilError):
    """A session file could not be read as asked."""


class NotMcapError(LogError):
    """The file is not an MCAP file (or cannot be read at all)."""


class CorruptLogError(LogError):
    """The file is MCAP but damaged beyond what recovery can restore."""


class MissingTopicError(LogError, KeyError):
    """The session has no (or no usable) messages on a topic that was asked for."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class RecorderError(PendhilError):
    """The recorder could not start, or was used wrongly (bad arguments, after close)."""


class SessionWriteError(RecorderError):
    """The session file could not be written (disk full, read-only filesystem, I/O error).

    The message names the file and the errno; what was written before the failure stays
    readable (``pendhil log recover`` on a disk with room, if the file could not be closed).
    """


class SessionTerminated(KeyboardInterrupt):
    """SIGTERM reached a recording process: the session ends as on Ctrl-C (status
    ``interrupted``, its reason naming SIGTERM; the command exits 130 like Ctrl-C)."""
