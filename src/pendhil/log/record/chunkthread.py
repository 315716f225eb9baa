"""The chunk writer thread: a chunk compressed and written on another core.

The inline writer of a co-simulation (:mod:`pendhil.log.record.inline`) records, compresses
and writes in the recording thread; on two cores the second sits idle meanwhile. Here a
thread of pendhil's native library (``native/chunkwriter.c``, in ``libpendhil_loop``: no
Python and no GIL in it, every signal blocked) takes each complete chunk — the CRC-32 of
its records, zstd, the chunk record, one ``writev`` with its message indexes, the data
section's CRC carried on — while the recording thread goes on with the next.
:class:`~pendhil.log.record.chunkfile.ChunkFile` keeps at most one chunk in flight and
collects its result before it submits another or writes anything itself, so the file is
the one it writes alone (the chunk record laid out as :func:`~pendhil.log.mcap.records.
chunk_record` lays it out; only zstd's bytes may differ, the system's libzstd against the
zstandard package's) and what a SIGKILL loses stays near the lag bound: the chunk being
handed over and the one in flight, 0.25 s of session and the tick that closes it each.

:meth:`ChunkThread.open` gives None where the library, the system's ``libzstd``/``libz``
or a thread cannot be had (Windows, a build without them): the recording thread then
writes the chunks itself, as before.
"""

from __future__ import annotations

import ctypes
import functools
import os
from typing import Any

#: chunkwriter.h's PCW_VERSION this module speaks
VERSION = 4


class ChunkResult:
    """What writing one chunk gave: ``errno`` 0 or the failure's errno; the bytes written
    (chunk record and message indexes); the compressed records' size; the data section's
    CRC-32 after them; ``by_thread`` True when the thread wrote it, False when the caller
    did (it needed the result before the thread had begun); the chunk's first and last
    log time ``t0``, ``t1``; ``index_len`` the bytes of its message index records. (A
    plain class: a named tuple cost ~0.1 ms to define.)"""

    __slots__ = ("errno", "written", "compressed", "crc", "by_thread", "t0", "t1",
                 "index_len")

    def __init__(self, errno: int, written: int = 0, compressed: int = 0, crc: int = 0,
                 by_thread: int = 0, t0: int = 0, t1: int = 0, index_len: int = 0) -> None:
        self.errno = errno
        self.written = written
        self.compressed = compressed
        self.crc = crc
        self.by_thread = bool(by_thread)
        self.t0 = t0
        self.t1 = t1
        self.index_len = index_len


@functools.cache
def _library() -> Any:
    """``libpendhil_loop`` with the writer's prototypes, or None (once per process)."""
    try:
        from ...clib import load

        lib = load()
        if lib.pcw_version() != VERSION:
            return None
    except Exception:  # noqa: BLE001 - no native library (not built, cannot build, old)
        return None
    lib.pcw_open.restype = ctypes.c_void_p
    lib.pcw_open.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int]
    lib.pcw_submit.restype = ctypes.c_int
    lib.pcw_submit.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_uint64,
                               ctypes.c_uint32, ctypes.c_int64, ctypes.c_uint64]
    lib.pcw_result.restype = ctypes.c_int
    lib.pcw_result.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.POINTER(ctypes.c_uint64)]
    lib.pcw_close.restype = None
    lib.pcw_close.argtypes = [ctypes.c_void_p]
    return lib


class ChunkThread:
    """One file's chunk writer thread (see the module docstring). Not thread-safe: the
    file's writer (which holds its lock) is its only user."""

    def __init__(self, lib: Any, handle: int) -> None:
        self._lib = lib
        self._pcw: int | None = handle
        self._out = (ctypes.c_uint64 * 8)()
        self._keep: bytes | None = None  # the job's records, kept alive
        self._pid = os.getpid()

    @classmethod
    def open(cls, fd: int, level: int, fsync: bool) -> ChunkThread | None:
        """A writer thread for file descriptor ``fd`` (zstd at ``level``, ``fsync`` after
        each chunk), or None where it cannot be had."""
        lib = _library()
        if lib is None:
            return None
        handle = lib.pcw_open(fd, level, int(fsync))
        return cls(lib, handle) if handle else None

    @property
    def busy(self) -> bool:
        """True while a submitted chunk's result is not collected."""
        return self._keep is not None

    def submit(self, records: bytes, crc: int, start_ns: int = 0,
               time_channels: int = 0) -> None:
        """Start writing one chunk of whole MCAP ``records`` (the thread builds the
        message index records of the Message records among them, per channel, sorted by
        log time) after the data section's CRC so far. The messages on the channels of
        the bit mask ``time_channels`` (channels below 64, cdr bodies that start with
        their float64 sample time ``t``) are written with log and publish time
        ``start_ns + round(t·1e9)`` as :func:`~pendhil.log.record.tickblock.log_times`
        gives them, whatever the records hold there (``records`` itself is not changed).
        RuntimeError if the last one was not collected (:meth:`result`); a job of records
        that are not whole MCAP records fails with EINVAL, nothing written."""
        if self._pcw is None or self._keep is not None or os.getpid() != self._pid:
            raise RuntimeError("the chunk writer thread is busy, closed or of another process")
        if self._lib.pcw_submit(self._pcw, records, len(records), crc, start_ns,
                                time_channels) != 0:  # pragma: no cover - checked above
            raise RuntimeError("the chunk writer thread is busy")
        self._keep = records

    def result(self, block: bool = True) -> ChunkResult | None:
        """The submitted chunk's result once written (with ``block`` waiting for it, the GIL
        released, or writing it here if the thread has not begun it); None while it is not
        (or when nothing was submitted)."""
        if self._keep is None or self._pcw is None:
            return None
        if os.getpid() != self._pid:  # a forked child: the thread is the parent's
            self._keep = None
            return ChunkResult(5)  # EIO
        got = self._lib.pcw_result(self._pcw, int(block), self._out)
        if got != 1:
            return None
        self._keep = None
        return ChunkResult(*(int(v) for v in self._out))

    def close(self) -> None:
        """Wait for a chunk in flight (its result is dropped: collect it first) and end the
        thread; the file descriptor stays open."""
        pcw, self._pcw = self._pcw, None
        if pcw is not None and os.getpid() == self._pid:
            self._lib.pcw_close(pcw)
        self._keep = None
