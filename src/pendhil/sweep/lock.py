"""One sweep at a time per output directory: an exclusive ``flock`` on the directory.

A second ``pendhil sweep`` into the same ``--out`` while one runs would share its
``<name>.parts/`` (the first to finish merges and removes it under the other), so the
directory itself is locked (``fcntl.flock`` on an open descriptor of it, ``LOCK_EX |
LOCK_NB``) for the whole sweep: the second gets a :class:`SweepError` at once. The lock is
the kernel's: it ends with the process however the process ends (no stale lock file to
clean up). Advisory: only pendhil sweeps take it.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from types import TracebackType

from ..log.naming import os_error_text
from .spec import SweepError

#: descriptors of the locks this process holds (a forked worker closes its copies:
#: :func:`drop_inherited`)
_HELD: set[int] = set()


def drop_inherited() -> None:
    """In a forked child: close the inherited copies of the parent's lock descriptors, so
    the lock ends with the parent even if this child outlives it (a ``flock`` lasts while
    any descriptor of it is open)."""
    while _HELD:
        try:
            os.close(_HELD.pop())
        except OSError:
            pass


class OutputLock:
    """``with OutputLock(out_dir):`` holds the directory's lock (the directory exists)."""

    def __init__(self, out_dir: Path) -> None:
        self.out_dir = out_dir
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        try:
            fd = os.open(self.out_dir, os.O_RDONLY | os.O_DIRECTORY)
        except OSError as exc:
            raise SweepError(f"--out {self.out_dir}: cannot open the directory: "
                             f"{os_error_text(exc)}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise SweepError(f"--out {self.out_dir}: another pendhil sweep is writing into "
                             "this directory (it holds the directory's lock); wait for it "
                             "to end or give another --out") from None
        except OSError as exc:  # pragma: no cover - a filesystem without flock
            os.close(fd)
            raise SweepError(f"--out {self.out_dir}: cannot lock the directory: "
                             f"{os_error_text(exc)}") from None
        self._fd = fd
        _HELD.add(fd)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self._fd is not None:
            _HELD.discard(self._fd)
            os.close(self._fd)  # releases the lock
            self._fd = None
