"""The session file as the writer builds it: records, chunks, and what a failure keeps.

:class:`ChunkFile` holds the ``.part`` being written (unbuffered: each write is one
system call) with the CRC of its data section, the open chunk (message records and their
index entries, collected per channel as arrays), the summary's parts, and what is on disk
(:attr:`~ChunkFile.persisted_t`). A chunk (zstd, with its CRC and its message indexes) goes
to the OS as one ``write`` (``os.fsync`` too with ``fsync``). A write failure never
raises out of :meth:`~ChunkFile.flush`: it is kept in :attr:`~ChunkFile.error`, the file
is cut back to its last complete chunk, and nothing more is written.
:class:`~pendhil.log.record.writer.SessionWriter` builds on it what goes into a session
(head, topics, events, the end).

With ``background`` (the inline writer of a co-simulation) a complete chunk is compressed
and written by a thread of pendhil's native library
(:class:`~pendhil.log.record.chunkthread.ChunkThread`) while the recording goes on: one
chunk at a time, its result collected before the next is submitted and before anything
else is written, read back or cut, so the file is the same; a failure of that write is
handled as one here is, at the flush or the poll that collects it.
"""

from __future__ import annotations

import os
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..mcap.records import (
    ChunkIndex,
    Metadata,
    MetadataIndex,
    SummaryParts,
    chunk_record,
    message_index_size,
    record_bytes,
    zstd_compressor,
)
from .chunkthread import ChunkThread
from .livelock import lock_for_writing

#: a chunk is closed once it spans this much session time (s) — half the producer's lag
#: bound (``pendhil.log.record.ring.MAX_LAG_S``), so a virtual-time producer rarely waits
#: (and, measured in a fresh ``pendhil sim``, the fastest for the inline writer: chunks
#: of 0.2, 0.3 and 0.4 s took 0.6, 0.9 and 1.6 ms more of the default run) …
SESSION_CHUNK_S = 0.25
#: … or holds this many bytes of records (before compression)
CHUNK_BYTES = 256 * 1024
#: the zstd level of the writer process's chunks (see
#: :func:`~pendhil.log.mcap.records.zstd_compressor`; the inline writer's is its own)
ZSTD_LEVEL = 1


class ChunkFile:
    """The ``.part`` being written (see the module docstring)."""

    def __init__(self, part: Path, start_ns: int, fsync: bool,
                 zstd_level: int = ZSTD_LEVEL, background: bool = False) -> None:
        """Open the reserved ``part`` (empty) and lock it as the live session; raises
        OSError. Chunks are compressed with zstd at ``zstd_level``; with ``background``
        by the chunk writer thread where it can be had (:attr:`background`)."""
        self.part = part
        self.start_ns = start_ns  # log_time = start_ns + t·1e9
        self.fsync = fsync
        #: the first write failure (then nothing more is written; see :meth:`_failed`)
        self.error: OSError | None = None
        self.lost = 0  # records received after a failure
        self.pos = 0
        self._crc = 0  # CRC-32 of the data section written so far (stored in DataEnd)
        self._good = 0  # file length up to the last complete chunk and its indexes
        self._chunk_counts: list[dict[int, int]] = []  # messages per channel, per chunk
        self.summary = SummaryParts()
        self._zstd_level = zstd_level
        #: made for the first chunk this thread compresses (none with the writer thread:
        #: zstandard's import and its context took ~0.5 ms of a session's start)
        self._compressor: Callable[[bytes], tuple[str, bytes]] | None = None
        self._parts: list[bytes | memoryview] = []
        self._chunk_len = 0
        self._index: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        #: with the writer thread, which indexes the chunk itself: messages per channel
        self._counts: dict[int, int] = {}
        #: channels (bit mask, < 64) whose messages the writer thread gives their log
        #: times from their sample time (cdr bodies starting with t; set by the session)
        self.time_channels = 0
        self.last_t = 0.0  # session time (s) of the newest record
        self._chunk_t0 = 0.0  # session time (s) when the open chunk began
        self._persisted_t = 0.0
        self._held: list[bytes] | None = None  # records collected by _hold
        # unbuffered: each write is one system call, and a failed one leaves nothing
        # queued in a buffer that a later flush would retry
        self.stream = open(self.part, "r+b", buffering=0)  # noqa: SIM115
        # the live session's lock, held until the stream closes (pendhil.log.record.livelock)
        lock_for_writing(self.stream.fileno())
        self.stream.truncate(0)
        self._thread = ChunkThread.open(self.stream.fileno(), zstd_level, fsync) \
            if background else None
        #: the chunk in flight: (its messages per channel, chunk index without the sizes,
        #: the session time it persists)
        self._job: tuple[dict[int, int], ChunkIndex, float] | None = None

    @property
    def background(self) -> bool:
        """True when chunks are written by the chunk writer thread."""
        return self._thread is not None

    def _write(self, data: bytes) -> None:
        self._collect(True)
        if self._held is not None:  # (:meth:`_hold`)
            self._held.append(data)
            self.pos += len(data)
            self._crc = zlib.crc32(data, self._crc)
            return
        self._write_pieces((data,))

    def _hold(self) -> None:
        """Collect the records written from now on (their offsets as if written) until
        :meth:`_release` writes them in one system call: the file's head, its end."""
        self._collect(True)
        self._held = []

    def _release(self) -> None:
        """Write what :meth:`_hold` collected (raises OSError as :meth:`_write` does; the
        caller cuts the file back, which also sets ``pos`` and the CRC)."""
        held, self._held = self._held, None
        if held:
            self._put(tuple(held))

    def _write_pieces(self, pieces: tuple[bytes, ...]) -> None:
        """``pieces`` one after the other, in one system call where the OS takes them
        whole (``os.writev``)."""
        self._collect(True)
        self._put(pieces)
        self.pos += sum(len(p) for p in pieces)
        for p in pieces:
            self._crc = zlib.crc32(p, self._crc)

    def _put(self, pieces: tuple[bytes, ...]) -> None:
        """Write ``pieces`` to the stream (nothing counted): ``os.writev``, what a partial
        write left as :meth:`_write` writes it; raises OSError."""
        writev = getattr(os, "writev", None)
        n = writev(self.stream.fileno(), pieces) if writev is not None else 0
        total = sum(len(p) for p in pieces)
        if n < total:  # a disk filling up (or no writev): the rest as it takes it
            view = memoryview(b"".join(pieces) if len(pieces) > 1 else pieces[0])[n:]
            while view:
                k = self.stream.write(view)
                if not k:
                    raise OSError(28, os.strerror(28))  # pragma: no cover - wrote nothing
                view = view[k:]

    def _metadata(self, name: str, record: dict[str, str]) -> None:
        off = self.pos
        self._write(record_bytes(Metadata(name=name, metadata=record)))
        self.summary.metadata_indexes.append(MetadataIndex(offset=off, length=self.pos - off,
                                                           name=name))

    def _append(self, channel: int, log_time: np.ndarray, records: bytes | memoryview,
                size: int) -> None:
        n = len(log_time)
        if self._thread is not None:
            self._counts[channel] = self._counts.get(channel, 0) + n
        else:
            offs = self._chunk_len + np.arange(n, dtype=np.int64) * size
            self._index.setdefault(channel, []).append((log_time, offs))
        self._parts.append(records)
        self._chunk_len += len(records)

    def flush(self) -> None:
        """Write the open chunk (if any) with its message indexes and push it to the OS (and
        the disk with fsync). A write failure does not raise: it is kept in :attr:`error`,
        the file is cut back to its last complete chunk, and nothing more is written."""
        if self.error is not None:
            return
        try:
            self._flush_chunk()
        except OSError as exc:
            self._failed(exc)
            return
        self._good = self.pos

    def _flush_chunk(self) -> None:
        if self._parts:
            self._write_chunk()
        if self._job is not None:  # on disk once the thread has written it
            self._job = (self._job[0], self._job[1], self.last_t)
            return
        if self.fsync:
            os.fsync(self.stream.fileno())
        self._persisted_t = self.last_t

    def _collect(self, block: bool) -> None:
        """The chunk in flight, once written (waiting for it with ``block``), counted as
        one written here is; raises OSError if its write failed (its messages then
        count as lost; the caller cuts the file back, see :meth:`_failed`)."""
        job = self._job
        if job is None or self._thread is None:
            return
        got = self._thread.result(block)
        if got is None:
            return
        self._job = None
        counts, ci, persist_t = job
        if got.errno:
            self.lost += sum(counts.values())
            raise OSError(got.errno, os.strerror(got.errno))
        if got.index_len != ci.message_index_length:  # pragma: no cover - a bug: say so
            raise OSError(5, f"the writer thread indexed {got.index_len} bytes of message "
                          f"indexes, not {ci.message_index_length}")
        ci.chunk_length = got.written - ci.message_index_length
        ci.compressed_size = got.compressed
        ci.message_start_time, ci.message_end_time = got.t0, got.t1
        pos = ci.chunk_start_offset + ci.chunk_length
        offsets = {}
        for ch, ln in ci.message_index_offsets.items():  # (by channel, as written)
            offsets[ch] = pos
            pos += ln
        ci.message_index_offsets = offsets
        self.pos, self._crc = pos, got.crc
        self._good = pos
        self._chunk_written(ci, {ch: (n, got.t0, got.t1) for ch, n in counts.items()})
        self._persisted_t = persist_t

    def _poll(self, block: bool = False) -> None:
        """Collect the chunk in flight if it is written, with ``block`` waiting for it (a
        failure: :meth:`_failed`, as in :meth:`flush`)."""
        if self._job is not None:
            try:
                self._collect(block)
            except OSError as exc:
                self._failed(exc)

    def settle(self) -> None:
        """Wait for the chunk in flight (a failure: :meth:`_failed`, as in :meth:`flush`)."""
        self._poll(True)

    @property
    def writing(self) -> bool:
        """True while a chunk is with the chunk writer thread (not collected: no poll)."""
        return self._job is not None

    def keep_lag(self, t: float, bound: float) -> None:
        """Collect the chunk in flight (waiting for it) unless records up to session time
        ``t`` leave less than ``bound`` s of session off disk: the lag bound, the chunk in
        flight counted as off disk until collected."""
        if self._job is not None and t - self._persisted_t >= bound:
            self.settle()

    def close_stream(self) -> None:
        """Close the file (after the chunk in flight, and the chunk writer thread)."""
        self.settle()
        if self._thread is not None:
            self._thread.close()
        self.stream.close()

    def _failed(self, exc: OSError) -> None:
        """Keep the first failure; cut the file back to what is complete (frees room)."""
        self.error = exc
        self.lost += sum(len(p[0]) for pieces in self._index.values() for p in pieces) \
            + sum(self._counts.values())
        self._parts, self._index, self._counts, self._chunk_len = [], {}, {}, 0
        self._cut(self._good)

    def _cut(self, length: int) -> None:
        """Truncate the file to ``length`` bytes (a record boundary) and go on from there."""
        if self._job is not None and self._thread is not None:  # cut off too: lost
            self._thread.result(True)
            self.lost += sum(self._job[0].values())
            self._job = None
        try:
            self.stream.truncate(length)
            self.stream.seek(0)
            crc = 0
            while (block := self.stream.read(min(1 << 20, length - self.stream.tell()))):
                crc = zlib.crc32(block, crc)
            self.stream.seek(length)
        except OSError:  # pragma: no cover - cannot even truncate: recover reads the rest
            crc = 0
        self._crc = crc
        self.pos = self._good = length

    def _drop_last_chunk(self) -> bool:
        """Cut the newest chunk off the file (room for the end after a write failure);
        False if there is none left."""
        self.settle()
        if not self.summary.chunk_indexes:
            return False
        ci = self.summary.chunk_indexes.pop()
        for ch, n in self._chunk_counts.pop().items():
            self.summary.counts[ch] -= n
            self.lost += n
        ends = [c.message_end_time for c in self.summary.chunk_indexes]
        self.summary.t_max = max(ends) if ends else None
        self._persisted_t = max(0.0, (max(ends) - self.start_ns) / 1e9) if ends else 0.0
        self._cut(ci.chunk_start_offset)
        return True

    def _write_chunk(self) -> None:
        if self._thread is not None:
            self._submit(b"".join(self._parts))
        else:
            index: dict[int, tuple[np.ndarray, np.ndarray]] = {}
            for ch, pieces in self._index.items():
                if len(pieces) == 1:
                    lt, offs = pieces[0]
                else:
                    lt = np.concatenate([p[0] for p in pieces])
                    offs = np.concatenate([p[1] for p in pieces])
                if len(lt) > 1 and not (lt[1:] >= lt[:-1]).all():
                    order = np.argsort(lt, kind="stable")
                    lt, offs = lt[order], offs[order]
                index[ch] = (lt, offs)
            records = b"".join(self._parts)
            if self._compressor is None:
                self._compressor = zstd_compressor(self._zstd_level)
            record, chunk_index = chunk_record(records, index, self._compressor, self.pos)
            self._write_pieces(record)
            self._chunk_written(chunk_index, {
                ch: (len(lt), int(lt[0]), int(lt[-1])) for ch, (lt, _o) in index.items()})
        self._parts = []
        self._index = {}
        self._counts = {}
        self._chunk_len = 0
        self._chunk_t0 = self.last_t

    def _submit(self, records: bytes) -> None:
        """The chunk of ``records`` to the chunk writer thread, which indexes it, after the
        one in flight (raises OSError if that one failed: nothing is submitted then)."""
        assert self._thread is not None
        self._collect(True)
        counts = dict(sorted(self._counts.items()))
        # times, sizes and offsets follow from the thread's answer (:meth:`_collect`)
        lengths = {ch: message_index_size(n) for ch, n in counts.items()}
        ci = ChunkIndex(
            message_start_time=0, message_end_time=0, chunk_start_offset=self.pos,
            chunk_length=0, message_index_offsets=lengths,
            message_index_length=sum(lengths.values()), compression="zstd", compressed_size=0,
            uncompressed_size=len(records))
        self._thread.submit(records, self._crc, self.start_ns, self.time_channels)
        self._job = (counts, ci, self._persisted_t)

    def _chunk_written(self, ci: ChunkIndex, counts: dict[int, tuple[int, int, int]]) -> None:
        """Count a chunk written: its index, its messages (n, first, last log time) per
        channel."""
        self.summary.chunk_indexes.append(ci)
        for ch, (n, t0, t1) in counts.items():
            self.summary.add_sorted(ch, n, t0, t1)
        self._chunk_counts.append({ch: c[0] for ch, c in counts.items()})

    @property
    def persisted_t(self) -> float:
        """Session time (s) of the newest record written out (pushed to the OS: a SIGKILL
        of every process keeps it; a power cut needs ``fsync``)."""
        self._poll()
        return self._persisted_t

    @property
    def chunk_end_t(self) -> float:
        """Session time (s) at which the open chunk is closed (a record at or past it
        closes it)."""
        return self._chunk_t0 + SESSION_CHUNK_S

    @property
    def pending(self) -> bool:
        """True if records are waiting in the open chunk or being written (a chunk not
        yet collected from the writer thread counts)."""
        return bool(self._parts) or self._job is not None
