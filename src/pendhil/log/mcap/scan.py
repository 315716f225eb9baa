"""Walk an MCAP file's data section record by record — complete, truncated or ``.part``.

The mcap library's reader needs the summary at the end of the file, which a crashed
session never wrote. This module reads the data section from the start instead: every
complete top-level record (header, metadata, attachments, chunks with their message
indexes, un-chunked schemas/channels/messages) up to the first truncated one or the
``DataEnd`` record. Records are parsed with the mcap library's own record classes. What
it returns (:class:`ScanResult`) is everything the reader and the recovery need: schemas,
channels, and per chunk its location and per-channel message index (rebuilt by walking the
chunk when the file lacks it, e.g. the last chunk of a crash).
"""

from __future__ import annotations

import io
import mmap
import os
import stat
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Header,
    Metadata,
    Schema,
)

from ..errors import CorruptLogError, NotMcapError
from .records import MAGIC, MESSAGE_HEAD

_REC = struct.Struct("<BQ")


def _stream(data: bytes | memoryview) -> ReadDataStream:
    return ReadDataStream(io.BytesIO(bytes(data)))


@dataclass
class ChunkInfo:
    """One chunk: where it is and, per channel id, its messages' (log_time, offset) arrays.

    ``offsets`` are byte offsets of the message records inside the *uncompressed* chunk.
    """

    offset: int  # of the chunk record in the file
    length: int  # of the whole record
    compression: str
    start_time: int
    end_time: int
    uncompressed_size: int
    data_offset: int  # where the (compressed) records start in the file
    data_length: int
    index: dict[int, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    indexed: bool = False
    crc: int = 0  # CRC-32 of the uncompressed records (0: not stored)
    #: why the chunk is unreadable ("" if it is fine): its CRC does not match, it does not
    #: decompress; then ``index`` is empty and ``lost`` counts its messages per channel
    #: (from the file's message index records; empty when those are gone too)
    damaged: str = ""
    lost: dict[int, int] = field(default_factory=dict)


@dataclass
class ScanResult:
    """What a scan of the data section found."""

    path: Path
    size: int
    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    chunks: list[ChunkInfo] = field(default_factory=list)
    unchunked: list[tuple[int, int, int]] = field(default_factory=list)  # (ch, time, off)
    records: list[tuple[int, int, int]] = field(default_factory=list)  # (op, start, end)
    data_end: int = 0  # offset just past the last complete data-section record
    complete: bool = False  # DataEnd and footer present
    truncated: bool = False  # the file ends inside a record
    problems: list[str] = field(default_factory=list)
    #: the data section CRC matched (True), did not (False), or is not stored (None)
    data_crc_ok: bool | None = None

    @property
    def damaged(self) -> list[ChunkInfo]:
        """The chunks whose contents are unreadable (CRC mismatch, no decompression)."""
        return [c for c in self.chunks if c.damaged]

    @property
    def messages_lost(self) -> int:
        """Messages in damaged chunks, as their message indexes count them."""
        return sum(sum(c.lost.values()) for c in self.damaged)


def decompress(compression: str, data: bytes, size: int) -> bytes:
    """The uncompressed records of a chunk."""
    if compression == "":
        return data
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == "lz4":
        import lz4.frame

        return bytes(lz4.frame.decompress(data))
    raise CorruptLogError(f"unsupported chunk compression {compression!r}")


def chunk_bytes(buf: bytes | memoryview, info: ChunkInfo) -> bytes:
    """Decompressed records of chunk ``info`` from the file contents ``buf``."""
    raw = bytes(buf[info.data_offset:info.data_offset + info.data_length])
    return decompress(info.compression, raw, info.uncompressed_size)


def walk_chunk(records: bytes, sr: ScanResult | None = None
               ) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Message index of an uncompressed chunk by walking its records (schemas and channels
    found on the way go into ``sr``)."""
    times: dict[int, list[int]] = {}
    offs: dict[int, list[int]] = {}
    n = len(records)
    off = 0
    while off + 9 <= n:
        op, length = _REC.unpack_from(records, off)
        end = off + 9 + length
        if end > n:
            break
        if op == Opcode.MESSAGE and length >= MESSAGE_HEAD - 9:
            ch, _seq, lt = struct.unpack_from("<HIQ", records, off + 9)
            times.setdefault(ch, []).append(lt)
            offs.setdefault(ch, []).append(off)
        elif sr is not None and op == Opcode.SCHEMA:
            s = Schema.read(_stream(records[off + 9:end]))
            sr.schemas[s.id] = s
        elif sr is not None and op == Opcode.CHANNEL:
            c = Channel.read(_stream(records[off + 9:end]))
            sr.channels[c.id] = c
        off = end
    return {ch: (np.asarray(times[ch], dtype=np.uint64), np.asarray(offs[ch], dtype=np.int64))
            for ch in times}


def _chunk_gaps(records: bytes, info: ChunkInfo, sr: ScanResult) -> None:
    """Parse the schema/channel records of an indexed chunk (the gaps between messages)."""
    buf = np.frombuffer(records, dtype=np.uint8)
    if info.index:
        offs = np.sort(np.concatenate([o for _, o in info.index.values()]))
    else:
        offs = np.zeros(0, dtype=np.int64)
    if len(offs):
        lens = buf[(offs[:, None] + np.arange(1, 9)).reshape(-1)].view("<u8")
        ends = offs + 9 + lens.astype(np.int64)
        starts = np.concatenate([[0], ends])
        stops = np.concatenate([offs, [len(records)]])
    else:
        starts, stops = np.array([0]), np.array([len(records)])
    for a, b in zip(starts[starts < stops], stops[starts < stops], strict=True):
        off = int(a)
        while off + 9 <= b:
            op, length = _REC.unpack_from(records, off)
            body = records[off + 9:off + 9 + length]
            if op == Opcode.SCHEMA:
                s = Schema.read(_stream(body))
                sr.schemas[s.id] = s
            elif op == Opcode.CHANNEL:
                c = Channel.read(_stream(body))
                sr.channels[c.id] = c
            off += 9 + length


def open_regular(p: Path) -> int:
    """A read-only descriptor of ``p`` if it is a regular file, else :class:`NotMcapError`
    naming what it is. Opened non-blocking (a FIFO would block the open until a writer
    came; a device would stream for ever), then checked with ``fstat`` on the descriptor
    itself, so what is checked is what is read."""
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise NotMcapError(f"cannot read {p}: {exc}") from exc
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        raise NotMcapError(f"{p} is not a regular file ({file_kind(mode)}): not a session")
    os.set_blocking(fd, True)
    return fd


def file_kind(mode: int) -> str:
    """``a directory``, ``a FIFO (named pipe)``, ``a socket``, ``a character device`` …"""
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISSOCK, "a socket"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device")):
        if test(mode):
            return name
    return "not a regular file"


def map_file(p: Path) -> Any:
    """The contents of regular file ``p``, memory-mapped read-only (pages are read only
    when touched), or bytes for an empty file; :class:`NotMcapError` for anything else."""
    fd = open_regular(p)
    try:
        return map_fd(fd, p)
    finally:
        os.close(fd)


def map_fd(fd: int, p: Path) -> Any:
    """The contents of the regular file open at ``fd`` (see :func:`map_file`); the map
    stays valid after ``fd`` is closed."""
    try:
        if os.fstat(fd).st_size == 0:
            return b""
        return mmap.mmap(fd, 0, access=mmap.ACCESS_READ)
    except (OSError, ValueError) as exc:
        raise NotMcapError(f"cannot read {p}: {exc}") from exc


def scan(path: str | Path, buf: Any = None) -> tuple[ScanResult, Any]:
    """Scan ``path`` (or its contents ``buf``); returns the result and the file contents
    (memory-mapped: opening a long session reads only its record headers).

    Raises :class:`NotMcapError` if it does not start with the MCAP magic. A truncated file
    is not an error: ``truncated`` is set and everything complete before the cut is there.
    """
    p = Path(path)
    if buf is None:
        buf = map_file(p)
    sr = ScanResult(path=p, size=len(buf))
    if len(buf) < 8 or buf[:8] != MAGIC:
        raise NotMcapError(f"{p} is not an MCAP file (no MCAP magic at the start)")
    off = 8
    n = len(buf)
    last_chunk: ChunkInfo | None = None
    while True:
        if off + 9 > n:
            sr.truncated = off != n
            break
        op, length = _REC.unpack_from(buf, off)
        end = off + 9 + length
        if end > n:
            nxt = resync(buf, off)
            if nxt is not None:
                sr.problems.append(f"damaged record header at byte {off} (its length runs "
                                   f"past the file): bytes {off}…{nxt} skipped")
                off = nxt
                continue
            sr.truncated = True
            sr.problems.append(f"the file ends inside a record (opcode 0x{op:02x}) at byte "
                               f"{off}: cut by a crash or a copy")
            break
        body = memoryview(buf)[off + 9:end]
        sr.records.append((op, off, end))
        try:
            if op == Opcode.HEADER:
                sr.header = Header.read(_stream(body))
            elif op == Opcode.SCHEMA:
                s = Schema.read(_stream(body))
                sr.schemas[s.id] = s
            elif op == Opcode.CHANNEL:
                c = Channel.read(_stream(body))
                sr.channels[c.id] = c
            elif op == Opcode.METADATA:
                sr.metadata.append(Metadata.read(_stream(body)))
            elif op == Opcode.ATTACHMENT:
                sr.attachments.append(Attachment.read(_stream(body)))
            elif op == Opcode.CHUNK:
                st, et, usize, crc = struct.unpack_from("<QQQI", buf, off + 9)
                clen = struct.unpack_from("<I", buf, off + 9 + 28)[0]
                comp = bytes(buf[off + 9 + 32:off + 9 + 32 + clen]).decode()
                dlen = struct.unpack_from("<Q", buf, off + 9 + 32 + clen)[0]
                if off + 9 + 32 + clen + 8 + dlen > end:
                    raise CorruptLogError("chunk data runs past its record")
                last_chunk = ChunkInfo(off, end - off, comp, st, et, usize,
                                       off + 9 + 32 + clen + 8, dlen, crc=crc)
                sr.chunks.append(last_chunk)
            elif op == Opcode.MESSAGE_INDEX and last_chunk is not None:
                ch = struct.unpack_from("<H", buf, off + 9)[0]
                nbytes = struct.unpack_from("<I", buf, off + 11)[0]
                pairs = np.frombuffer(buf, dtype="<u8", count=nbytes // 8, offset=off + 15)
                last_chunk.index[ch] = (pairs[0::2].copy(), pairs[1::2].astype(np.int64))
            elif op == Opcode.MESSAGE:
                ch, _seq, lt = struct.unpack_from("<HIQ", buf, off + 9)
                sr.unchunked.append((ch, lt, off))
            elif op == Opcode.DATA_END:
                sr.data_end = end
                sr.complete = n >= end + 8 and buf[-8:] == MAGIC
                stored = struct.unpack_from("<I", buf, off + 9)[0] if length >= 4 else 0
                if stored:  # CRC-32 of every byte before the DataEnd record
                    sr.data_crc_ok = zlib.crc32(memoryview(buf)[:off]) == stored
                    if not sr.data_crc_ok:
                        sr.problems.append("the data section CRC does not match: the file "
                                           "was damaged after it was written")
                if sr.complete:
                    _summary_definitions(sr, buf, end)
                break
        except Exception as exc:  # a record that does not parse: keep what came before
            sr.records.pop()
            sr.problems.append(f"record 0x{op:02x} at byte {off} does not parse: {exc}")
            nxt = resync(buf, off)
            if nxt is None:
                break
            sr.problems.append(f"bytes {off}…{nxt} skipped to the next chunk")
            off = nxt
            continue
        off = end
        sr.data_end = end
    _finish_indexes(sr, buf)
    return sr, buf


_NEXT_OPS = {Opcode.CHUNK, Opcode.MESSAGE_INDEX, Opcode.METADATA, Opcode.ATTACHMENT,
             Opcode.DATA_END, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.MESSAGE}


def plausible_chunk(buf: Any, pos: int) -> bool:
    """True if a well-formed chunk record starts at ``pos``: its fields agree with its
    length, its compression is one MCAP names, and a record follows it. (Its contents
    are checked later, by CRC.)"""
    n = len(buf)
    if pos + 9 + 40 > n or buf[pos] != Opcode.CHUNK:
        return False
    _op, length = _REC.unpack_from(buf, pos)
    end = pos + 9 + length
    if end > n:
        return False
    st, et, _usize, _crc, clen = struct.unpack_from("<QQQII", buf, pos + 9)
    if clen > 4 or st > et or pos + 9 + 32 + clen + 8 > end:
        return False
    if bytes(buf[pos + 41:pos + 41 + clen]) not in (b"", b"zstd", b"lz4"):
        return False
    dlen = struct.unpack_from("<Q", buf, pos + 41 + clen)[0]
    return pos + 41 + clen + 8 + dlen == end and (end == n or buf[end] in _NEXT_OPS)


def resync(buf: Any, off: int) -> int | None:
    """The offset of the first chunk after the damaged record at ``off``: from the summary's
    chunk indexes when the file has an intact summary, else the first plausible chunk
    record (:func:`plausible_chunk`) in the bytes after ``off``; None if there is none."""
    for start in _summary_chunk_offsets(buf):
        if start > off and plausible_chunk(buf, start):
            return start
    data = bytes(buf[off + 1:])
    at = data.find(bytes([Opcode.CHUNK]))
    while at >= 0:
        if plausible_chunk(buf, off + 1 + at):
            return off + 1 + at
        at = data.find(bytes([Opcode.CHUNK]), at + 1)
    return None


def _summary_chunk_offsets(buf: Any) -> list[int]:
    """Chunk offsets listed in the summary section (empty if there is no readable one)."""
    n = len(buf)
    foot = n - 8 - 29  # footer record: opcode, length, two u64 and a u32; then the magic
    if foot < 8 or buf[-8:] != MAGIC or buf[foot] != Opcode.FOOTER:
        return []
    start = struct.unpack_from("<Q", buf, foot + 9)[0]
    out, off = [], start
    if not 8 <= start < foot:
        return []
    while off + 9 <= foot:
        op, length = _REC.unpack_from(buf, off)
        if off + 9 + length > foot:
            break
        if op == Opcode.CHUNK_INDEX and length >= 32:
            out.append(struct.unpack_from("<Q", buf, off + 9 + 16)[0])
        off += 9 + length
    return sorted(out)


def _summary_definitions(sr: ScanResult, buf: bytes, off: int) -> None:
    """Schemas and channels repeated in the summary section of a complete file."""
    n = len(buf) - 8
    while off + 9 <= n:
        op, length = _REC.unpack_from(buf, off)
        end = off + 9 + length
        if end > n or op == Opcode.FOOTER:
            break
        if op == Opcode.SCHEMA:
            s = Schema.read(_stream(buf[off + 9:end]))
            sr.schemas.setdefault(s.id, s)
        elif op == Opcode.CHANNEL:
            c = Channel.read(_stream(buf[off + 9:end]))
            sr.channels.setdefault(c.id, c)
        off = end


def _finish_indexes(sr: ScanResult, buf: bytes) -> None:
    """Make sure every chunk has a full message index and its schemas/channels are known,
    and find the damaged chunks.

    When the data section CRC matched, a chunk is decompressed here only when it must be:
    its message indexes are missing, or its index names channels defined nowhere outside
    the chunks (then the schema and channel records inside it are parsed). Otherwise (no
    CRC stored, a mismatch, a file that did not finish) every chunk is decompressed and its
    CRC checked; a chunk that fails is marked ``damaged`` (its messages counted as lost),
    and after a mismatch the others are indexed by walking them (the damage may be in a
    message index record).
    """
    check = sr.data_crc_ok is not True
    last = sr.chunks[-1] if sr.chunks else None
    for info in sr.chunks:
        needs_walk = not info.index or (info is last and not sr.complete) or \
            sr.data_crc_ok is False
        needs_defs = not set(info.index) <= set(sr.channels)
        if not (needs_walk or needs_defs or check):
            info.indexed = True
            continue
        try:
            records = chunk_bytes(buf, info)
            if len(records) != info.uncompressed_size:
                raise CorruptLogError(f"{len(records)} bytes instead of "
                                      f"{info.uncompressed_size}")
        except Exception as exc:  # noqa: BLE001 - any decompression failure is damage
            _mark_damaged(sr, info, f"does not decompress ({exc})")
            continue
        if info.crc and zlib.crc32(records) != info.crc:
            _mark_damaged(sr, info, "CRC mismatch")
            continue
        if needs_walk:
            info.index = walk_chunk(records, sr)
        elif needs_defs:
            _chunk_gaps(records, info, sr)
        info.indexed = True


def _mark_damaged(sr: ScanResult, info: ChunkInfo, why: str) -> None:
    info.damaged = why
    info.lost = {ch: len(lt) for ch, (lt, _o) in info.index.items()}
    info.index = {}
    info.indexed = False
    lost = sum(info.lost.values())
    sr.problems.append(f"damaged chunk at byte {info.offset} ({info.length} bytes): {why}; "
                       + (f"{lost} messages lost" if info.lost else
                          "its messages are lost (their number is unknown)"))
