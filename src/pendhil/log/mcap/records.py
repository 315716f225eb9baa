"""Pieces of the MCAP file format that the session writer and the recovery share.

The records they write are built here with ``struct`` (:class:`Header` … :class:`DataEnd`,
named and laid out as the MCAP specification and the mcap library's ``mcap.records``
name them; ``tests/log/test_mcap_records.py`` checks every one against that library's
bytes): the library's record classes are dataclasses whose import took 10–14 ms, a tenth
of what a recorded co-simulation may cost (``benchmarks/log_cost.py --sim``). They are
plain classes with ``__slots__``, not named tuples or dataclasses, for the same reason:
defining twelve named tuples and a dataclass took ~0.8 ms of every recorder's import.
The two
written in bulk are built with numpy: message records of fixed-size topics
(:func:`message_records`) and message index records (:func:`message_index_bytes`).
:func:`summary_bytes` writes the summary section, the footer and the closing magic from the
indexes the caller collected.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Mapping, Sequence

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
#: opcode(1) length(8) channel(2) sequence(4) log_time(8) publish_time(8)
MESSAGE_HEAD = 31

# opcodes (MCAP specification; mcap.opcode.Opcode)
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_ATTACHMENT = 0x06, 0x07, 0x08, 0x09
OP_ATTACHMENT_INDEX, OP_STATISTICS, OP_METADATA = 0x0A, 0x0B, 0x0C
OP_METADATA_INDEX, OP_SUMMARY_OFFSET, OP_DATA_END = 0x0D, 0x0E, 0x0F


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _str(value: str) -> bytes:
    b = value.encode()
    return struct.pack("<I", len(b)) + b


def _str_map(m: Mapping[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in m.items())
    return struct.pack("<I", len(body)) + body


def _u16_u64_map(m: Mapping[int, int]) -> bytes:
    return struct.pack("<I", 10 * len(m)) + b"".join(struct.pack("<HQ", k, v)
                                                      for k, v in m.items())


class Header:
    __slots__ = ("profile", "library")

    def __init__(self, profile: str, library: str) -> None:
        self.profile = profile
        self.library = library

    def encode(self) -> bytes:
        return _record(OP_HEADER, _str(self.profile) + _str(self.library))


class Footer:
    __slots__ = ("summary_start", "summary_offset_start", "summary_crc")

    def __init__(self, summary_start: int, summary_offset_start: int,
                 summary_crc: int) -> None:
        self.summary_start = summary_start
        self.summary_offset_start = summary_offset_start
        self.summary_crc = summary_crc

    def encode(self) -> bytes:
        return _record(OP_FOOTER, struct.pack("<QQI", self.summary_start,
                                              self.summary_offset_start, self.summary_crc))


class Schema:
    __slots__ = ("id", "name", "encoding", "data")

    def __init__(self, id: int, name: str, encoding: str, data: bytes) -> None:
        self.id = id
        self.name = name
        self.encoding = encoding
        self.data = data

    def encode(self) -> bytes:
        return _record(OP_SCHEMA, struct.pack("<H", self.id) + _str(self.name)
                       + _str(self.encoding) + struct.pack("<I", len(self.data)) + self.data)


class Channel:
    __slots__ = ("id", "topic", "message_encoding", "schema_id", "metadata")

    def __init__(self, id: int, topic: str, message_encoding: str, schema_id: int,
                 metadata: Mapping[str, str]) -> None:
        self.id = id
        self.topic = topic
        self.message_encoding = message_encoding
        self.schema_id = schema_id
        self.metadata = metadata

    def encode(self) -> bytes:
        return _record(OP_CHANNEL, struct.pack("<HH", self.id, self.schema_id)
                       + _str(self.topic) + _str(self.message_encoding)
                       + _str_map(self.metadata))


class ChunkIndex:
    __slots__ = ("message_start_time", "message_end_time", "chunk_start_offset",
                 "chunk_length", "message_index_offsets", "message_index_length",
                 "compression", "compressed_size", "uncompressed_size")

    def __init__(self, message_start_time: int, message_end_time: int,
                 chunk_start_offset: int, chunk_length: int,
                 message_index_offsets: Mapping[int, int], message_index_length: int,
                 compression: str, compressed_size: int, uncompressed_size: int) -> None:
        self.message_start_time = message_start_time
        self.message_end_time = message_end_time
        self.chunk_start_offset = chunk_start_offset
        self.chunk_length = chunk_length
        self.message_index_offsets = message_index_offsets
        self.message_index_length = message_index_length
        self.compression = compression
        self.compressed_size = compressed_size
        self.uncompressed_size = uncompressed_size

    def encode(self) -> bytes:
        return _record(OP_CHUNK_INDEX, struct.pack(
            "<QQQQ", self.message_start_time, self.message_end_time,
            self.chunk_start_offset, self.chunk_length)
            + _u16_u64_map(self.message_index_offsets)
            + struct.pack("<Q", self.message_index_length) + _str(self.compression)
            + struct.pack("<QQ", self.compressed_size, self.uncompressed_size))


class Attachment:
    __slots__ = ("log_time", "create_time", "name", "media_type", "data")

    def __init__(self, log_time: int, create_time: int, name: str, media_type: str,
                 data: bytes) -> None:
        self.log_time = log_time
        self.create_time = create_time
        self.name = name
        self.media_type = media_type
        self.data = data

    def encode(self) -> bytes:
        body = (struct.pack("<QQ", self.log_time, self.create_time) + _str(self.name)
                + _str(self.media_type) + struct.pack("<Q", len(self.data)) + self.data)
        return _record(OP_ATTACHMENT, body + struct.pack("<I", zlib.crc32(body)))


class AttachmentIndex:
    __slots__ = ("offset", "length", "log_time", "create_time", "data_size", "name",
                 "media_type")

    def __init__(self, offset: int, length: int, log_time: int, create_time: int,
                 data_size: int, name: str, media_type: str) -> None:
        self.offset = offset
        self.length = length
        self.log_time = log_time
        self.create_time = create_time
        self.data_size = data_size
        self.name = name
        self.media_type = media_type

    def encode(self) -> bytes:
        return _record(OP_ATTACHMENT_INDEX, struct.pack(
            "<QQQQQ", self.offset, self.length, self.log_time, self.create_time,
            self.data_size) + _str(self.name) + _str(self.media_type))


class Statistics:
    __slots__ = ("message_count", "schema_count", "channel_count", "attachment_count",
                 "metadata_count", "chunk_count", "message_start_time", "message_end_time",
                 "channel_message_counts")

    def __init__(self, message_count: int, schema_count: int, channel_count: int,
                 attachment_count: int, metadata_count: int, chunk_count: int,
                 message_start_time: int, message_end_time: int,
                 channel_message_counts: Mapping[int, int]) -> None:
        self.message_count = message_count
        self.schema_count = schema_count
        self.channel_count = channel_count
        self.attachment_count = attachment_count
        self.metadata_count = metadata_count
        self.chunk_count = chunk_count
        self.message_start_time = message_start_time
        self.message_end_time = message_end_time
        self.channel_message_counts = channel_message_counts

    def encode(self) -> bytes:
        return _record(OP_STATISTICS, struct.pack(
            "<QHIIIIQQ", self.message_count, self.schema_count, self.channel_count,
            self.attachment_count, self.metadata_count, self.chunk_count,
            self.message_start_time, self.message_end_time)
            + _u16_u64_map(self.channel_message_counts))


class Metadata:
    __slots__ = ("name", "metadata")

    def __init__(self, name: str, metadata: Mapping[str, str]) -> None:
        self.name = name
        self.metadata = metadata

    def encode(self) -> bytes:
        return _record(OP_METADATA, _str(self.name) + _str_map(self.metadata))


class MetadataIndex:
    __slots__ = ("offset", "length", "name")

    def __init__(self, offset: int, length: int, name: str) -> None:
        self.offset = offset
        self.length = length
        self.name = name

    def encode(self) -> bytes:
        return _record(OP_METADATA_INDEX, struct.pack("<QQ", self.offset, self.length)
                       + _str(self.name))


class SummaryOffset:
    __slots__ = ("group_opcode", "group_start", "group_length")

    def __init__(self, group_opcode: int, group_start: int, group_length: int) -> None:
        self.group_opcode = group_opcode
        self.group_start = group_start
        self.group_length = group_length

    def encode(self) -> bytes:
        return _record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", self.group_opcode,
                                                      self.group_start, self.group_length))


class DataEnd:
    __slots__ = ("data_section_crc",)

    def __init__(self, data_section_crc: int) -> None:
        self.data_section_crc = data_section_crc

    def encode(self) -> bytes:
        return _record(OP_DATA_END, struct.pack("<I", self.data_section_crc))


Record = (Header | Footer | Schema | Channel | ChunkIndex | Attachment | AttachmentIndex
          | Statistics | Metadata | MetadataIndex | SummaryOffset | DataEnd)


def record_bytes(rec: Record) -> bytes:
    """The bytes of one record (opcode, length, body)."""
    return rec.encode()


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
    recs["op"] = OP_MESSAGE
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
        out.append(struct.pack("<BQHI", OP_MESSAGE_INDEX, 6 + len(body), ch, len(body)))
        out.append(body)
    return b"".join(out)


def message_index_size(n: int) -> int:
    """Byte length of a MessageIndex record of ``n`` messages."""
    return 15 + 16 * n


def message_index_lengths(index: dict[int, tuple[np.ndarray, np.ndarray]]) -> list[int]:
    """Byte length of each record :func:`message_index_bytes` writes (same order)."""
    return [message_index_size(len(index[ch][0])) for ch in sorted(index)]


class SummaryParts:
    """What a summary section lists, collected while the data section was written."""

    def __init__(self, schemas: dict[int, Schema] | None = None,
                 channels: dict[int, Channel] | None = None) -> None:
        self.schemas: dict[int, Schema] = {} if schemas is None else schemas
        self.channels: dict[int, Channel] = {} if channels is None else channels
        self.chunk_indexes: list[ChunkIndex] = []
        self.metadata_indexes: list[MetadataIndex] = []
        self.attachment_indexes: list[AttachmentIndex] = []
        self.counts: dict[int, int] = {}
        self.t_min: int | None = None
        self.t_max: int | None = None

    def add_messages(self, channel: int, log_times: np.ndarray) -> None:
        if len(log_times):
            self.add_sorted(channel, len(log_times), int(np.min(log_times)),
                            int(np.max(log_times)))

    def add_sorted(self, channel: int, n: int, lo: int, hi: int) -> None:
        """``n`` messages on ``channel`` with log times from ``lo`` to ``hi``."""
        self.counts[channel] = self.counts.get(channel, 0) + n
        self.t_min = lo if self.t_min is None else min(self.t_min, lo)
        self.t_max = hi if self.t_max is None else max(self.t_max, hi)


def summary_bytes(summary_start: int, parts: SummaryParts) -> bytes:
    """Summary section + footer + magic for a file whose DataEnd ends at ``summary_start``."""
    out: list[bytes] = []
    offsets: list[SummaryOffset] = []
    at = 0

    def group(opcode: int, records: Sequence[Record]) -> None:
        nonlocal at
        data = b"".join(r.encode() for r in records)
        if data:
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + at,
                                         group_length=len(data)))
            out.append(data)
            at += len(data)

    group(OP_SCHEMA, [parts.schemas[k] for k in sorted(parts.schemas)])
    group(OP_CHANNEL, [parts.channels[k] for k in sorted(parts.channels)])
    stats = Statistics(
        attachment_count=len(parts.attachment_indexes), channel_count=len(parts.channels),
        channel_message_counts=dict(sorted(parts.counts.items())),
        chunk_count=len(parts.chunk_indexes), message_count=sum(parts.counts.values()),
        metadata_count=len(parts.metadata_indexes),
        message_start_time=parts.t_min or 0, message_end_time=parts.t_max or 0,
        schema_count=len(parts.schemas))
    group(OP_STATISTICS, [stats])
    group(OP_CHUNK_INDEX, parts.chunk_indexes)
    group(OP_ATTACHMENT_INDEX, parts.attachment_indexes)
    group(OP_METADATA_INDEX, parts.metadata_indexes)
    summary_offset_start = summary_start + at
    summary = b"".join(out) + b"".join(so.encode() for so in offsets)
    crc = zlib.crc32(summary)
    crc = zlib.crc32(struct.pack("<BQQQ", OP_FOOTER, 20, summary_start,
                                 summary_offset_start), crc)
    footer = Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
                    summary_crc=crc).encode()
    return summary + footer + MAGIC


def chunk_record(records: bytes, index: dict[int, tuple[np.ndarray, np.ndarray]],
                compress: Callable[[bytes], tuple[str, bytes]], at: int
                ) -> tuple[tuple[bytes, bytes, bytes], ChunkIndex]:
    """A chunk record of the message ``records`` (with their CRC) followed by its message
    index records, to be written at file offset ``at`` — as three pieces written in order
    (the chunk record's head, its compressed records, the message indexes: no copy of
    the compressed bytes to join them) —; and its chunk index.

    ``index``: per channel, (log times, offsets in ``records``) sorted by log time;
    ``compress(records)`` gives (compression name, compressed bytes).
    """
    t0 = min(int(v[0][0]) for v in index.values())
    t1 = max(int(v[0][-1]) for v in index.values())
    compression, data = compress(records)
    comp = compression.encode()
    body = (struct.pack("<QQQI", t0, t1, len(records), zlib.crc32(records))
            + struct.pack("<I", len(comp)) + comp + struct.pack("<Q", len(data)))
    head = struct.pack("<BQ", OP_CHUNK, len(body) + len(data)) + body
    chunk_length = len(head) + len(data)
    offsets, pos = {}, at + chunk_length
    for ch, ln in zip(sorted(index), message_index_lengths(index), strict=True):
        offsets[ch] = pos
        pos += ln
    indexes = message_index_bytes(index)
    return (head, data, indexes), ChunkIndex(
        message_start_time=t0, message_end_time=t1, chunk_start_offset=at,
        chunk_length=chunk_length, message_index_offsets=offsets,
        message_index_length=len(indexes), compression=compression,
        compressed_size=len(data), uncompressed_size=len(records))


def zstd_compressor(level: int = 1) -> Callable[[bytes], tuple[str, bytes]]:
    """A function: chunk records → (compression name, compressed bytes); zstd at
    ``level`` (negative levels are zstd's fast ones: any zstd reader reads them), or
    uncompressed (name "") without the zstandard package.

    The 33 chunks of the default scenario's 8 s (2.76 MB of records), measured on this
    project's 2-core machine: level 3 (zstd's default) 5.5 ms for 1.43 MB, level 1
    4.2 ms for 1.49 MB, level −1 3.2 ms for 1.54 MB, level −3 2.4 ms for 1.62 MB,
    level −5 2.1 ms for 1.78 MB (lz4: 2.4 ms, 1.78 MB)."""
    try:
        import zstandard
    except ImportError:  # pragma: no cover - zstandard comes with mcap
        return lambda data: ("", data)
    z = zstandard.ZstdCompressor(level=level)
    return lambda data: ("zstd", z.compress(data))
