"""Pieces of the MCAP file format that the session writer and the recovery share.

Records are built with the mcap library's record classes (``mcap.records``), except the
two that are written in bulk and must be fast: message records of fixed-size topics
(built with numpy, see :func:`message_records`) and message index records
(:func:`message_index_bytes`). :func:`summary_bytes` writes the summary section, the
footer and the closing magic from the indexes the caller collected.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
    ChunkIndex,
    Footer,
    McapRecord,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
#: opcode(1) length(8) channel(2) sequence(4) log_time(8) publish_time(8)
MESSAGE_HEAD = 31


def record_bytes(rec: McapRecord) -> bytes:
    """The bytes of one record (opcode, length, body)."""
    rb = RecordBuilder()
    rec.write(rb)
    return _end(rb)


def _end(rb: RecordBuilder) -> bytes:
    """The builder's bytes (mcap's ``RecordBuilder.end`` is unannotated)."""
    out: bytes = rb.end()  # type: ignore[no-untyped-call]
    return out


def message_dtype(payload_size: int) -> np.dtype:
    """Packed numpy dtype of a whole message record whose payload is ``payload_size``."""
    return np.dtype([("op", "u1"), ("len", "<u8"), ("ch", "<u2"), ("seq", "<u4"),
                     ("lt", "<u8"), ("pt", "<u8"), ("payload", f"V{payload_size}")])


def message_records(channel: int, log_time: np.ndarray, payload: np.ndarray) -> bytes:
    """Message records, one per row of ``payload`` (an (n, size) uint8 array), as bytes.

    ``publish_time`` = ``log_time``; sequence 0.
    """
    n, size = payload.shape
    recs = np.empty(n, dtype=message_dtype(size))
    recs["op"] = Opcode.MESSAGE
    recs["len"] = MESSAGE_HEAD - 9 + size
    recs["ch"] = channel
    recs["seq"] = 0
    recs["lt"] = log_time
    recs["pt"] = log_time
    recs["payload"] = np.ascontiguousarray(payload).view(f"V{size}").reshape(n)
    return recs.tobytes()


def message_index_bytes(index: dict[int, tuple[np.ndarray, np.ndarray]]) -> bytes:
    """MessageIndex records (sorted by channel) for one chunk: {ch: (log_times, offsets)}."""
    out = []
    for ch in sorted(index):
        lt, offs = index[ch]
        pairs = np.empty((len(lt), 2), dtype="<u8")
        pairs[:, 0] = lt
        pairs[:, 1] = offs
        body = pairs.tobytes()
        out.append(struct.pack("<BQHI", Opcode.MESSAGE_INDEX, 6 + len(body), ch, len(body)))
        out.append(body)
    return b"".join(out)


def message_index_lengths(index: dict[int, tuple[np.ndarray, np.ndarray]]) -> list[int]:
    """Byte length of each record :func:`message_index_bytes` writes (same order)."""
    return [15 + 16 * len(index[ch][0]) for ch in sorted(index)]


@dataclass
class SummaryParts:
    """What a summary section lists, collected while the data section was written."""

    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    attachment_indexes: list[AttachmentIndex] = field(default_factory=list)
    counts: dict[int, int] = field(default_factory=dict)
    t_min: int | None = None
    t_max: int | None = None

    def add_messages(self, channel: int, log_times: np.ndarray) -> None:
        if len(log_times) == 0:
            return
        self.counts[channel] = self.counts.get(channel, 0) + len(log_times)
        lo, hi = int(np.min(log_times)), int(np.max(log_times))
        self.t_min = lo if self.t_min is None else min(self.t_min, lo)
        self.t_max = hi if self.t_max is None else max(self.t_max, hi)


def summary_bytes(summary_start: int, parts: SummaryParts) -> bytes:
    """Summary section + footer + magic for a file whose DataEnd ends at ``summary_start``."""
    sb = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: int, records: Sequence[McapRecord]) -> None:
        g0 = sb.count
        for r in records:
            r.write(sb)
        if sb.count > g0:
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0,
                                         group_length=sb.count - g0))

    group(Opcode.SCHEMA, [parts.schemas[k] for k in sorted(parts.schemas)])
    group(Opcode.CHANNEL, [parts.channels[k] for k in sorted(parts.channels)])
    stats = Statistics(
        attachment_count=len(parts.attachment_indexes), channel_count=len(parts.channels),
        channel_message_counts=dict(sorted(parts.counts.items())),
        chunk_count=len(parts.chunk_indexes), message_count=sum(parts.counts.values()),
        metadata_count=len(parts.metadata_indexes),
        message_start_time=parts.t_min or 0, message_end_time=parts.t_max or 0,
        schema_count=len(parts.schemas))
    group(Opcode.STATISTICS, [stats])
    group(Opcode.CHUNK_INDEX, parts.chunk_indexes)
    group(Opcode.ATTACHMENT_INDEX, parts.attachment_indexes)
    group(Opcode.METADATA_INDEX, parts.metadata_indexes)
    summary_offset_start = summary_start + sb.count
    for so in offsets:
        so.write(sb)
    summary = _end(sb)
    crc = zlib.crc32(summary)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start,
                                 summary_offset_start), crc)
    footer = record_bytes(Footer(summary_start=summary_start,
                                 summary_offset_start=summary_offset_start, summary_crc=crc))
    return summary + footer + MAGIC


def chunk_record(records: bytes, index: dict[int, tuple[np.ndarray, np.ndarray]],
                compress: Callable[[bytes], tuple[str, bytes]], at: int
                ) -> tuple[bytes, ChunkIndex]:
    """A chunk record of the message ``records`` (with their CRC) followed by its message
    index records, to be written at file offset ``at``; and its chunk index.

    ``index``: per channel, (log times, offsets in ``records``) sorted by log time;
    ``compress(records)`` gives (compression name, compressed bytes).
    """
    t0 = min(int(v[0][0]) for v in index.values())
    t1 = max(int(v[0][-1]) for v in index.values())
    compression, data = compress(records)
    comp = compression.encode()
    body = (struct.pack("<QQQI", t0, t1, len(records), zlib.crc32(records))
            + struct.pack("<I", len(comp)) + comp + struct.pack("<Q", len(data)))
    chunk = struct.pack("<BQ", Opcode.CHUNK, len(body) + len(data)) + body + data
    idx_start = at + len(chunk)
    offsets, pos = {}, idx_start
    for ch, ln in zip(sorted(index), message_index_lengths(index), strict=True):
        offsets[ch] = pos
        pos += ln
    indexes = message_index_bytes(index)
    return chunk + indexes, ChunkIndex(
        message_start_time=t0, message_end_time=t1, chunk_start_offset=at,
        chunk_length=len(chunk), message_index_offsets=offsets,
        message_index_length=len(indexes), compression=compression,
        compressed_size=len(data), uncompressed_size=len(records))


def zstd_compressor() -> Callable[[bytes], tuple[str, bytes]]:
    """A function: chunk records → (compression name, compressed bytes); zstd level 3, or
    uncompressed (name "") without the zstandard package."""
    try:
        import zstandard
    except ImportError:  # pragma: no cover - zstandard comes with mcap
        return lambda data: ("", data)
    z = zstandard.ZstdCompressor(level=3)
    return lambda data: ("zstd", z.compress(data))
