"""SIGTERM ends a recording like Ctrl-C does.

A service manager, ``timeout`` or ``kill`` sends SIGTERM; its default action kills the
process at once, leaving the session as a ``.part``. While a recorder is open in the main
thread, :class:`SigtermAsInterrupt` makes SIGTERM raise :class:`SessionTerminated` (a
``KeyboardInterrupt``) instead, so the code that handles Ctrl-C closes the session as
``interrupted`` and the command exits 130 as on Ctrl-C.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType
from typing import Any

from ..errors import SessionTerminated


def _raise(_signum: int, _frame: FrameType | None) -> None:
    raise SessionTerminated("terminated by SIGTERM")


class SigtermAsInterrupt:
    """Install with :meth:`install`, undo with :meth:`restore` (both idempotent). Does
    nothing outside the main thread, or when SIGTERM already has a handler other than
    the default (somebody else decides what it does)."""

    def __init__(self) -> None:
        self._prev: Any = None

    def install(self) -> None:
        """SIGTERM → :class:`SessionTerminated` in the main thread from now on."""
        if self._prev is not None or threading.current_thread() is not threading.main_thread():
            return
        try:
            if signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
                return
            self._prev = signal.signal(signal.SIGTERM, _raise)
        except (ValueError, OSError):  # pragma: no cover - not the main interpreter
            self._prev = None

    def restore(self) -> None:
        """Give SIGTERM back its previous handler (if ours is still the one installed)."""
        if self._prev is None:
            return
        try:
            if signal.getsignal(signal.SIGTERM) is _raise:
                signal.signal(signal.SIGTERM, self._prev)
        except ValueError:  # pragma: no cover - restored from another thread
            return
        self._prev = None
