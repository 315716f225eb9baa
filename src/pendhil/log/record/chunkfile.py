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
"""

from __future__ import annotations

import os
import zlib
from pathlib import Path

import numpy as np

from ..mcap.records import (
    Metadata,
    MetadataIndex,
    SummaryParts,
    chunk_record,
    record_bytes,
    zstd_compressor,
)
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
                 zstd_level: int = ZSTD_LEVEL) -> None:
        """Open the reserved ``part`` (empty) and lock it as the live session; raises
        OSError. Chunks are compressed with zstd at ``zstd_level``."""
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
        self._compressor = zstd_compressor(zstd_level)
        self._parts: list[bytes | memoryview] = []
        self._chunk_len = 0
        self._index: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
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

    def _write(self, data: bytes) -> None:
        if self._held is not None:  # (:meth:`_hold`)
            self._held.append(data)
            self.pos += len(data)
            self._crc = zlib.crc32(data, self._crc)
            return
        self._write_pieces((data,))

    def _hold(self) -> None:
        """Collect the records written from now on (their offsets as if written) until
        :meth:`_release` writes them in one system call: the file's head, its end."""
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
        if self.fsync:
            os.fsync(self.stream.fileno())
        self._persisted_t = self.last_t

    def _failed(self, exc: OSError) -> None:
        """Keep the first failure; cut the file back to what is complete (frees room)."""
        self.error = exc
        self.lost += sum(len(p[0]) for pieces in self._index.values() for p in pieces)
        self._parts, self._index, self._chunk_len = [], {}, 0
        self._cut(self._good)

    def _cut(self, length: int) -> None:
        """Truncate the file to ``length`` bytes (a record boundary) and go on from there."""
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
        record, chunk_index = chunk_record(b"".join(self._parts), index, self._compressor,
                                           self.pos)
        self._write_pieces(record)
        self.summary.chunk_indexes.append(chunk_index)
        for ch, (lt, _offs) in index.items():  # counted once the chunk is written
            self.summary.add_sorted(ch, len(lt), int(lt[0]), int(lt[-1]))
        self._chunk_counts.append({ch: len(lt) for ch, (lt, _o) in index.items()})
        self._parts = []
        self._index = {}
        self._chunk_len = 0
        self._chunk_t0 = self.last_t

    @property
    def persisted_t(self) -> float:
        """Session time (s) of the newest record written out (pushed to the OS: a SIGKILL
        of every process keeps it; a power cut needs ``fsync``)."""
        return self._persisted_t

    @property
    def chunk_end_t(self) -> float:
        """Session time (s) at which the open chunk is closed (a record at or past it
        closes it)."""
        return self._chunk_t0 + SESSION_CHUNK_S

    @property
    def pending(self) -> bool:
        """True if records are waiting in the open chunk."""
        return bool(self._parts)
