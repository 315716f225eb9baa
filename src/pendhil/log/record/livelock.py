"""A session being recorded is locked: its writer holds ``flock(LOCK_EX)`` on the ``.part``.

The MCAP writer (in its process or thread, :class:`pendhil.log.record.writer.SessionWriter`)
takes an exclusive ``fcntl.flock`` on the ``NAME.mcap.part`` it writes, from the moment it
opens it until it closes it (renamed to ``NAME.mcap``). The kernel drops the lock when the
writer's descriptor closes, however the writer ends — a ``.part`` left by a crash (both
processes killed) is unlocked, and that is the one ``pendhil log recover`` is for.
``pendhil log recover`` takes a shared lock without waiting and refuses a locked file,
naming it, so it never copies a session still growing and never deletes its ``.part``
(``--delete``). Advisory: only pendhil takes these locks; a filesystem without ``flock``
records unlocked.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path

from ..errors import LogError


class LiveSessionError(LogError):
    """The file is a session still being recorded (its writer holds the lock)."""


def lock_for_writing(fd: int) -> bool:
    """Take the writer's exclusive lock on ``fd`` (not waiting); False when the
    filesystem has no ``flock`` (the session records unlocked)."""
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise
    except OSError:
        return False
    return True


def lock_for_reading(fd: int, path: Path) -> None:
    """Take a shared lock on ``fd`` (released when ``fd`` closes), or raise
    :class:`LiveSessionError` naming ``path`` if a writer holds it."""
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        raise LiveSessionError(
            f"{path} is a session still being recorded (its writer holds the lock): "
            "nothing recovered, nothing deleted; it becomes a .mcap when the recording "
            "ends (recover it only if that process is gone)") from None
    except OSError:  # pragma: no cover - no flock here: nothing can be told
        return


def is_live(path: Path) -> bool:
    """True if a writer holds the lock of ``path`` now (for ``pendhil log list``)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError:
        return False
    try:
        lock_for_reading(fd, path)
    except LiveSessionError:
        return True
    finally:
        os.close(fd)
    return False
