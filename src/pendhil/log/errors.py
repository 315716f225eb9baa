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
