"""The MCAP side of the recorder: writes the session file from the drained ring.

It runs off the control thread, normally in its own process
(:mod:`pendhil.log.record.writer_process`, fed through the shared-memory ring of
:mod:`pendhil.log.record.ring`): compressing and writing a chunk stalls for milliseconds, and in
a thread of the control process it would hold the GIL for up to the 5 ms switch interval.
The mcap library's ``Writer`` costs ~9 µs a message, slower than a co-simulation produces
them; this writer builds the message records of a whole batch with numpy
(:mod:`pendhil.log.record.batch`), ~1 M messages/s. A co-simulation feeds the same writer
from its own thread (:mod:`pendhil.log.record.inline`; :meth:`SessionWriter.put_ticks`
builds its ticks' message records in place, :mod:`pendhil.log.record.tickblock`: no ring
slots, no payloads in between). The file itself — records, chunks, what a
write failure keeps — is :class:`~pendhil.log.record.chunkfile.ChunkFile`.

File life cycle: ``NAME.mcap.part`` while recording. A chunk (zstd, with its CRC and its
message indexes) is written every ``flush_interval`` s of wall time, every
``SESSION_CHUNK_S`` (0.25 s) of session time and every ``CHUNK_BYTES`` (256 KiB) of
records, and at once for a producer waiting on the lag bound; each goes to the OS as one
``write`` (``os.fsync`` too with ``fsync``), so what is on disk is everything but the open
chunk. :meth:`SessionWriter.finish` writes the ``end`` metadata record, ``DataEnd`` with
the data section CRC, the summary, and renames the file to ``NAME.mcap`` (never over an
existing file). If the recording process disappears without closing, the writer process
notices, drains what was recorded and finishes the file as ``"aborted"``; if both die, the
``.part`` remains for ``pendhil log recover``.

A write failure (disk full, read-only, I/O error) never raises out of the writer: the file
is cut back to its last complete chunk, later records are counted as lost, the producers
are told (a virtual-clock recording then stops with :class:`SessionWriteError`) and
:meth:`SessionWriter.finish` still closes the file with status ``error``.
"""

from __future__ import annotations

import json
import os
import struct
import time
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import SessionWriteError
from ..mcap.records import (
    MAGIC,
    MESSAGE_HEAD,
    OP_MESSAGE,
    Attachment,
    AttachmentIndex,
    Channel,
    DataEnd,
    Header,
    Schema,
    message_records,
    record_bytes,
    summary_bytes,
)
from ..naming import finalize_name, os_error_text
from ..topics import (
    DERIVED,
    EVENTS_TOPIC,
    LOG_LEVELS,
    LOG_SCHEMA_BYTES,
    LOG_SCHEMA_NAME,
    RECORDED,
    TOPIC_BY_KEY,
    TopicSpec,
)
from .batch import topic_payloads
from .chunkfile import CHUNK_BYTES, SESSION_CHUNK_S, ZSTD_LEVEL, ChunkFile
from .config import WriterConfig
from .ring import LONG_CLOSE, LONG_EVENT, SLOT
from .steps import StepHold
from .tickblock import TickBlock, log_times

if TYPE_CHECKING:
    from ..analysis import TopicDecoder
    from ..export.canlog import CanLogFile

PROFILE = "pendhil"
_CAN_INDEX = RECORDED.index(TOPIC_BY_KEY["can"])
#: topic index → its step hold (piecewise-constant topics, :mod:`pendhil.log.record.steps`)
_STEP_INDEXES = tuple(k for k, spec in enumerate(RECORDED) if spec.steps)
LIBRARY = "pendhil-recorder"


class SessionWriter(ChunkFile):
    """Writes one session file; fed by :class:`~pendhil.log.record.consumer.Consumer`.

    A streaming MCAP writer built for throughput (the mcap library's ``Writer`` costs ~9 µs
    a message, slower than a co-simulation produces them): the fixed-size messages of a
    drained batch become MCAP message records in bulk with numpy
    (:func:`~pendhil.log.mcap.records.message_records`), one array operation per topic, and
    their message index entries are collected as arrays. Header, metadata, attachments,
    schemas and channels are top-level records at the start of the data section (so a cut
    file still has them); each flush writes one zstd chunk and its message indexes; the
    summary (shared with the recovery, :func:`~pendhil.log.mcap.records.summary_bytes`) is
    written at :meth:`finish`.
    """

    def __init__(self, cfg: WriterConfig, zstd_level: int = ZSTD_LEVEL,
                 background: bool = False) -> None:
        """Open the reserved ``.part`` and write header, metadata, attachments, schemas and
        channels (chunks: zstd at ``zstd_level``, on the chunk writer thread with
        ``background``, :class:`~pendhil.log.record.chunkfile.ChunkFile`). Raises
        :class:`SessionWriteError` (path and errno) if that fails; the file is then left
        empty for the recorder to remove."""
        self.cfg = cfg
        self._can_log: CanLogFile | None = None
        #: the tick blocks by topic set (:meth:`put_ticks`), the one in use
        self._blocks: dict[tuple[str, ...], TickBlock] = {}
        self._block: TickBlock | None = None
        self._tick_cut = False  # the open chunk's crossing tick is in its block
        try:
            super().__init__(Path(cfg.part_path), cfg.start_ns, cfg.fsync, zstd_level,
                             background)
            self._head(cfg)
        except OSError as exc:
            raise SessionWriteError(f"cannot write {cfg.part_path}: {os_error_text(exc)}") \
                from None

    def _head(self, cfg: WriterConfig) -> None:
        self._hold()  # the head's records in one write
        self._write(MAGIC + record_bytes(Header(profile=PROFILE, library=LIBRARY)))
        for name, record in cfg.metadata.items():
            self._metadata(name, dict(record))
        for name, (media_type, data) in cfg.attachments.items():
            off = self.pos
            self._write(record_bytes(Attachment(
                log_time=self.start_ns, create_time=self.start_ns, name=name,
                media_type=media_type, data=data)))
            self.summary.attachment_indexes.append(AttachmentIndex(
                offset=off, length=self.pos - off, log_time=self.start_ns,
                create_time=self.start_ns, data_size=len(data), name=name,
                media_type=media_type))
        # channels: the recorded topics (id = ring record kind), /events, the derived ones
        defs = [(spec.schema_name, "ros2msg", spec.ros2msg.encode(), spec.topic, "cdr")
                for spec in RECORDED]
        defs.append((LOG_SCHEMA_NAME, "jsonschema", LOG_SCHEMA_BYTES, EVENTS_TOPIC, "json"))
        defs += [(spec.schema_name, "ros2msg", spec.ros2msg.encode(), spec.topic, "cdr")
                 for spec in DERIVED]
        for k, (sname, senc, sdata, topic, menc) in enumerate(defs, start=1):
            schema = Schema(id=k, name=sname, encoding=senc, data=sdata)
            channel = Channel(id=k, topic=topic, message_encoding=menc, schema_id=k,
                              metadata={})
            self.summary.schemas[k] = schema
            self.summary.channels[k] = channel
            self._write(record_bytes(schema) + record_bytes(channel))
        self.events_channel = len(RECORDED) + 1
        #: source topic index → [(derived topic, its channel, its decoder)]: the derived
        #: topics this session has (``TopicSpec.derived_when`` in its metadata)
        self._derived: dict[int, list[tuple[TopicSpec, int, TopicDecoder]]] = {}
        for j, spec in enumerate(DERIVED):
            if not spec.derived_when or spec.derived_when in cfg.metadata:
                from ..analysis import DECODERS  # only for a session that has one

                src = RECORDED.index(TOPIC_BY_KEY[spec.derived_from])
                self._derived.setdefault(src, []).append(
                    (spec, self.events_channel + 1 + j, DECODERS[spec.key]()))
        if cfg.can_log:
            # python-can (and asammdf, pandas under it) only for a session that writes a
            # CAN log: importing it took 2.5 s of the writer process's 3 s start
            from ..export.canlog import CanLogFile, bus_channel

            self._can_log = CanLogFile(cfg.can_log, bus_channel(cfg.metadata), cfg.start_ns)
        self._steps = {k: StepHold() for k in _STEP_INDEXES}
        self.counts: Counter[str] = Counter()
        self.close_request: dict[str, Any] | None = None
        if self.background:  # the thread sets the log times of every cdr message
            self.time_channels = sum(1 << ch for ch, c in self.summary.channels.items()
                                     if c.message_encoding == "cdr" and ch < 64)
        self._release()
        self._flush_chunk()
        self._good = self.pos

    def _log_times(self, t: np.ndarray) -> np.ndarray:
        return log_times(self.start_ns, t)

    # ------------------------------------------------------------------ feeding
    def on_batch(self, kinds: np.ndarray, rows: np.ndarray) -> None:
        """Fixed records in ticket order: ``kinds`` the slot kinds (topic index + 1, or
        ``KIND_TICK``), ``rows`` their ring slots.

        A tick record becomes one message on each topic its mask names, with exactly the
        CDR body a topic record of the same values gives (t from the tick — the topic's own
        for those of ``TICK_OWN_TIME`` — the fields from the topic's region); a topic's
        messages keep their ticket order.

        The chunk bounds hold whatever the batch size: a writer that fell behind drains
        many seconds of session at once, so the batch is cut where its sample time
        reaches ``SESSION_CHUNK_S`` past the open chunk's start and into pieces of at most
        ``CHUNK_BYTES`` of slots, and the chunk is closed between the pieces.
        """
        start = 0
        n = len(kinds)
        while start < n:
            stop = min(n, start + _CHUNK_ROWS)
            t = rows[start:stop, 8:16].copy().view("<f8").reshape(stop - start)
            over = np.flatnonzero(t >= self._chunk_t0 + SESSION_CHUNK_S)
            if len(over):
                stop = start + int(over[0]) + 1  # the crossing record closes the chunk
            self._on_piece(kinds[start:stop], rows[start:stop])
            start = stop

    def put_ticks(self, keys: tuple[str, ...], t: np.ndarray,
                  parts: Mapping[str, Sequence[Any]], a: int = 0) -> int:
        """Ticks ``a …`` of a :meth:`Recorder.tick_rows <pendhil.log.Recorder.tick_rows>`
        call (``keys`` tick topics without steps, at times ``t``, columns ``parts``) into
        the open chunk, built in place (:class:`~.tickblock.TickBlock`): the messages
        :meth:`on_batch` writes for the ring's tick records of the same values. Stops
        after the tick that closes the open chunk (the first at or past its end in
        session time, or the one that fills :data:`CHUNK_BYTES`); returns where. The
        caller writes the chunk (:meth:`flush`) once :attr:`chunk_due`."""
        n = len(t)
        if self.error is not None:  # nothing more goes to a file that cannot be written
            self.lost += n - a
            return n
        blk = self._block
        if blk is None or blk.keys != keys:
            self._seal_ticks()
            blk = self._blocks.get(keys)
            if blk is None:
                blk = self._blocks[keys] = TickBlock(keys, self.start_ns, CHUNK_BYTES,
                                                     times=not self.time_channels)
            self._block = blk
        if blk.rows >= blk.capacity:  # pragma: no cover - the caller flushes when due
            self.flush()
        b = min(n, a + blk.capacity - blk.rows)
        over = np.flatnonzero(t[a:b] >= self._chunk_t0 + SESSION_CHUNK_S)
        if len(over):
            b = a + int(over[0]) + 1  # the crossing tick closes the chunk
            self._tick_cut = True
        blk.fill(t, parts, a, b)
        return b

    @property
    def chunk_due(self) -> bool:
        """True once the open chunk spans ``SESSION_CHUNK_S`` of session (its crossing
        tick is in) or holds ``CHUNK_BYTES`` of records (or its tick block is full)."""
        blk = self._block
        extra = blk.pending_bytes if blk is not None else 0
        if not (extra or self._parts):
            return False
        return (self._tick_cut or self._chunk_len + extra >= CHUNK_BYTES
                or self.last_t - self._chunk_t0 >= SESSION_CHUNK_S
                or (blk is not None and blk.rows >= blk.capacity))

    def _seal_ticks(self) -> None:
        """The tick block's rows filled since into the open chunk (before any other
        record goes there: each topic keeps its recording order)."""
        blk = self._block
        if blk is not None and blk.rows > blk.sealed:
            pieces, newest = blk.seal()
            for ch, lt, data, size in pieces:
                super()._append(ch, lt, data, size)
                self.counts[RECORDED[ch - 1].topic] += len(lt)
            if newest > self.last_t:
                self.last_t = newest

    def _append(self, channel: int, log_time: np.ndarray, records: bytes | memoryview,
                size: int) -> None:
        self._seal_ticks()
        super()._append(channel, log_time, records, size)

    def _flush_chunk(self) -> None:
        self._seal_ticks()
        try:
            super()._flush_chunk()
        finally:  # written or dropped: the blocks' buffers are free again
            self._tick_cut = False
            for blk in self._blocks.values():
                blk.reset()

    @property
    def pending(self) -> bool:
        """True if records are waiting in the open chunk or being written."""
        blk = self._block
        return super().pending or (blk is not None and blk.rows > blk.sealed)

    def _on_piece(self, kinds: np.ndarray, rows: np.ndarray) -> None:
        if len(kinds):
            self._on_payloads(topic_payloads(kinds, rows), len(kinds))

    def _on_payloads(self, payloads: Iterable[tuple[int, np.ndarray]], records: int) -> None:
        """Each topic's payloads (in ticket order) of ``records`` ring records."""
        if self.error is not None:  # nothing more goes to a file that cannot be written
            self.lost += records
            return
        for k, payload in payloads:
            hold = self._steps.get(k)
            if hold is not None:
                payload = hold.expand(payload)
            n = len(payload)
            size = payload.shape[1] - 4
            t = payload[:, 4:12].copy().view("<f8").reshape(n)
            lt = self._log_times(t)
            tmax = float(np.nanmax(t)) if np.isfinite(t).any() else self.last_t
            if tmax > self.last_t:
                self.last_t = tmax
            self._append(k + 1, lt, message_records(k + 1, lt, payload),
                         MESSAGE_HEAD + 4 + size)
            self.counts[RECORDED[k].topic] += n
            for spec, channel, decoder in self._derived.get(k, ()):
                self._derive(spec, channel, decoder, payload)
            if k == _CAN_INDEX and self._can_log is not None:
                self._can_log.write(payload, lt)
        if self.chunk_due:
            self.flush()

    def _hold_steps(self) -> None:
        """The step topics' last values at the session's last sample time."""
        if self.error is not None:
            return
        for k, hold in self._steps.items():
            row = hold.final(self.last_t)
            if row is not None:
                lt = self._log_times(np.array([self.last_t]))
                self._append(k + 1, lt, message_records(k + 1, lt, row),
                             MESSAGE_HEAD + row.shape[1])
                self.counts[RECORDED[k].topic] += 1

    def _derive(self, spec: TopicSpec, channel: int, decoder: TopicDecoder,
                payload: np.ndarray) -> None:
        got = decoder.records(payload, self._log_times, channel)
        if got is not None:
            self._append(channel, *got)
            self.counts[spec.topic] += len(got[0])

    def on_long(self, sub: int, data: bytes) -> None:
        """An event (``foxglove.Log`` message) or the close record."""
        if sub == LONG_EVENT and self.error is not None:
            self.lost += 1
        elif sub == LONG_EVENT:
            ev = json.loads(data)
            lt = int(self._log_times(np.array([float(ev["t"])]))[0])
            msg = {"timestamp": {"sec": lt // 1_000_000_000, "nsec": lt % 1_000_000_000},
                   "level": LOG_LEVELS.get(ev["level"], 0), "message": ev["message"],
                   "name": ev["name"], "file": ev.get("file", ""), "line": ev.get("line", 0)}
            payload = json.dumps(msg).encode()
            rec = struct.pack("<BQHIQQ", OP_MESSAGE, MESSAGE_HEAD - 9 + len(payload),
                              self.events_channel, 0, lt, lt) + payload
            self._append(self.events_channel, np.array([lt], dtype=np.uint64), rec, len(rec))
            self.counts[EVENTS_TOPIC] += 1
        elif sub == LONG_CLOSE:
            self.close_request = json.loads(data)

    # ------------------------------------------------------------------ the end
    def _saved_per_topic(self) -> dict[str, int]:
        """Messages per topic in complete chunks (after a write failure: what was saved),
        in channel order."""
        channels = [self.summary.channels[ch].topic for ch in sorted(self.summary.channels)]
        if self.error is None:
            return {topic: self.counts[topic] for topic in channels if topic in self.counts}
        return {self.summary.channels[ch].topic: self.summary.counts[ch]
                for ch in sorted(self.summary.counts)}

    def finish(self, status: str, counts: dict[str, Any], dropped: int) -> dict[str, Any]:
        """Write the ``end`` record and the summary, rename to ``.mcap``; the report.

        The report (JSON-ready, see :class:`pendhil.log.record.config.WriterReport`): ``path``,
        ``complete``, ``error`` (the write failure naming the file and errno, "" if none),
        ``last_t`` and ``messages`` saved, ``lost``. After a write failure the status is
        ``error`` with the failure as reason, and the end is still written: if even that
        does not fit, the newest chunks are cut off (0.25 s of session each) until it does.
        Only a file that cannot take its end at all stays a ``.part``, cut to its last
        complete chunk (``pendhil log recover`` on a disk with room).
        """
        self._hold_steps()
        self.flush()  # the last chunk first, so the end record follows all data
        self.settle()
        if self._can_log is not None:
            self._can_log.close()
        end_at = len(self.summary.metadata_indexes)
        while True:
            try:
                self._write_end(status, counts, dropped)
                break
            except OSError as exc:
                if self.error is None:
                    self.error = exc
                del self.summary.metadata_indexes[end_at:]
                if not self._drop_last_chunk():
                    self._cut(self._good)
                    self.close_stream()
                    return self._report(False)
        try:  # renamed while still open: the lock covers the file until it is a .mcap
            return self._report(True, str(finalize_name(self.part)))
        except OSError as exc:
            report = self._report(False)
            report["error"] = report["error"] or (
                f"cannot rename {self.part}: {os_error_text(exc)}")
            return report
        finally:
            self.close_stream()

    def _write_end(self, status: str, counts: dict[str, Any], dropped: int) -> None:
        self._hold()  # the end, DataEnd and the summary in one write
        if self.error is not None:
            status = "error"
            counts = {**counts, "reason": self._error_text(), "records_lost": self.lost}
        elif self._can_log is not None and self._can_log.error:
            counts = {**counts, "can_log_error": self._can_log.error}
        self._metadata("end", {
            "status": status,
            "counts": json.dumps(counts, default=str),
            "messages": json.dumps(self._saved_per_topic()),
            "dropped": str(dropped),
            "last_t": repr(self._persisted_t),
            "end_ns": str(time.time_ns()),
        })
        crc = self._crc
        self._write(record_bytes(DataEnd(data_section_crc=crc)))
        self._write(summary_bytes(self.pos, self.summary))
        self._release()
        if self.fsync:
            os.fsync(self.stream.fileno())

    def _error_text(self) -> str:
        can_error = self._can_log.error if self._can_log is not None else ""
        if self.error is None:
            return can_error
        text = f"cannot write {self.part}: {os_error_text(self.error)}"
        return f"{text}; {can_error}" if can_error else text

    def _report(self, complete: bool, path: str | None = None) -> dict[str, Any]:
        return {"complete": complete, "error": self._error_text(),
                "last_t": self._persisted_t, "messages": sum(self.summary.counts.values()),
                "lost": self.lost, "path": path or str(self.part)}



#: ring slots per piece of a batch (a slot becomes about its SLOT bytes of messages, so a
#: piece holds about CHUNK_BYTES)
_CHUNK_ROWS = CHUNK_BYTES // SLOT

__all__ = ["CHUNK_BYTES", "SESSION_CHUNK_S", "SessionWriter"]
