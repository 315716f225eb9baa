"""Rebuild a complete MCAP file from a ``.part`` (or any truncated or damaged MCAP file).

The data section is copied record by record, byte for byte (chunks stay compressed as
they were, nothing is re-encoded); the cut-off tail — at most the last flush interval of a
killed session — is dropped; message indexes are rewritten from the scan (the crash may
have cut the last chunk's); then an ``end`` metadata record (status ``"recovered"``),
``DataEnd``, a full summary (schemas, channels, statistics, chunk / metadata / attachment
indexes, summary offsets) and the footer are appended. The result opens with the mcap library's
``make_reader``, in Foxglove, and with :func:`pendhil.log.open_session`.
"""

from __future__ import annotations

import json
import os
import struct
import time
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from mcap.opcode import Opcode

from ..errors import CorruptLogError, LogError
from ..naming import os_error_text, place_unique
from ..record.livelock import lock_for_reading
from .records import (
    MAGIC,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Metadata,
    MetadataIndex,
    Schema,
    SummaryParts,
    message_index_bytes,
    message_index_lengths,
    record_bytes,
    summary_bytes,
)
from .scan import ScanResult, map_fd, open_regular, scan


def rebuild(sr: ScanResult, buf: Any, status: str = "recovered") -> bytes:
    """The bytes of a complete MCAP file holding everything readable in ``sr``.

    Every complete data-section record is copied verbatim, except message indexes, which
    are written afresh after each chunk from the scan's index (the cut may have taken the
    last chunk's; rebuilding all of them is one code path and cheap).
    """
    out = bytearray(MAGIC)
    parts = SummaryParts(
        schemas={k: Schema(s.id, s.name, s.encoding, s.data) for k, s in sr.schemas.items()},
        channels={k: Channel(c.id, c.topic, c.message_encoding, c.schema_id, c.metadata)
                  for k, c in sr.channels.items()})
    chunk_by_offset = {c.offset: c for c in sr.chunks}
    att_iter = iter(sr.attachments)
    meta_iter = iter(sr.metadata)
    for op, start, end in sr.records:
        if op in (Opcode.DATA_END, Opcode.FOOTER):
            break
        if op == Opcode.MESSAGE_INDEX:
            continue  # rebuilt after its chunk
        if op == Opcode.CHUNK:
            info = chunk_by_offset[start]
            if not info.indexed:
                continue  # does not decompress: nothing in it is readable
            pos = len(out)
            out += buf[start:end]
            idx_pos = len(out)
            out += message_index_bytes(info.index)
            offsets, at = {}, idx_pos
            for ch, ln in zip(sorted(info.index), message_index_lengths(info.index),
                              strict=True):
                offsets[ch] = at
                at += ln
            parts.chunk_indexes.append(ChunkIndex(
                message_start_time=info.start_time, message_end_time=info.end_time,
                chunk_start_offset=pos, chunk_length=end - start,
                message_index_offsets=offsets, message_index_length=len(out) - idx_pos,
                compression=info.compression, compressed_size=info.data_length,
                uncompressed_size=info.uncompressed_size))
            for ch, (lt, _o) in info.index.items():
                parts.add_messages(ch, lt)
            continue
        pos = len(out)
        out += buf[start:end]
        if op == Opcode.METADATA:
            m = next(meta_iter)
            parts.metadata_indexes.append(MetadataIndex(offset=pos, length=end - start,
                                                        name=m.name))
        elif op == Opcode.ATTACHMENT:
            a = next(att_iter)
            parts.attachment_indexes.append(AttachmentIndex(
                offset=pos, length=end - start, create_time=a.create_time,
                log_time=a.log_time, data_size=len(a.data), name=a.name,
                media_type=a.media_type))
        elif op == Opcode.MESSAGE:
            ch, _seq, lt = struct.unpack_from("<HIQ", buf, start + 9)
            parts.add_messages(ch, np.array([lt], dtype=np.uint64))

    if sr.damaged or sr.data_crc_ok is False:
        _append_metadata(out, parts, "recovery", {
            "recovered_from": sr.path.name,
            "damaged_chunks": str(len(sr.damaged)),
            "messages_lost": str(sr.messages_lost),
            "problems": json.dumps(sr.problems),
        })
    if not any(m.name == "end" for m in sr.metadata):
        start_ns = _session_start(sr) or parts.t_min or 0
        last_t = (parts.t_max - start_ns) / 1e9 if parts.t_max is not None else 0.0
        _append_metadata(out, parts, "end", {
            "status": status,
            "counts": "{}",
            "messages": json.dumps(_topic_counts(sr, parts.counts)),
            "dropped": "",
            "last_t": repr(last_t),
            "end_ns": str(time.time_ns()),
            "recovered_from": sr.path.name,
            "recovered_problems": json.dumps(sr.problems),
        })
    out += record_bytes(DataEnd(data_section_crc=zlib.crc32(out)))
    out += summary_bytes(len(out), parts)
    return bytes(out)


def _append_metadata(out: bytearray, parts: SummaryParts, name: str,
                     record: dict[str, str]) -> None:
    """Append a metadata record to ``out`` and index it in ``parts``."""
    data = record_bytes(Metadata(name=name, metadata=record))
    parts.metadata_indexes.append(MetadataIndex(offset=len(out), length=len(data), name=name))
    out += data


def _session_start(sr: ScanResult) -> int | None:
    for m in sr.metadata:
        if m.name == "session" and "start_ns" in m.metadata:
            try:
                return int(m.metadata["start_ns"])
            except ValueError:
                return None
    return None


def _topic_counts(sr: ScanResult, counts: dict[int, int]) -> dict[str, int]:
    out: dict[str, int] = {}
    for ch, n in counts.items():
        c = sr.channels.get(ch)
        if c is not None:
            out[c.topic] = out.get(c.topic, 0) + n
    return out


def recovered_name(path: Path) -> Path:
    """``X.mcap.part`` → ``X.mcap``; any other ``X.mcap`` (cut or damaged) →
    ``X-recovered.mcap``."""
    if path.name.endswith(".mcap.part"):
        return path.with_name(path.name[: -len(".part")])
    stem = path.name[: -len(".mcap")] if path.name.endswith(".mcap") else path.name
    return path.with_name(f"{stem}-recovered.mcap")


class NothingRecoveredError(CorruptLogError):
    """The truncated file holds no readable message: there is nothing to recover."""


def recover(path: str | Path, out: str | Path | None = None, *,
            keep: bool = True) -> tuple[Path, ScanResult]:
    """Write a complete, readable copy of the truncated or damaged MCAP file ``path``: every
    intact chunk (a damaged one — CRC mismatch, no decompression — is left out, and a
    ``recovery`` metadata record says what was lost).

    The output is ``out`` or :func:`recovered_name` (never overwriting: ``-n`` is added if
    taken). With ``keep=False`` a ``.part`` input is deleted once the copy verified (it
    reopens and holds every message that was readable in the input). Only a regular
    file is read, and a session still being recorded is refused
    (:class:`~pendhil.log.record.livelock.LiveSessionError`: its writer holds the
    ``.part``'s lock), with or without ``keep``. Returns the output
    path and the scan of the input (its ``problems`` say what was cut).

    Raises :class:`NothingRecoveredError` (a :class:`CorruptLogError`), writing nothing,
    when no message is readable (no complete chunk): the CLI exits non-zero then.
    """
    src = Path(path)
    if not src.exists():
        raise LogError(f"no such file: {src}")
    fd = open_regular(src)  # a FIFO or a device is refused here, never waited on
    try:
        lock_for_reading(fd, src)  # a session still being recorded is refused
        return _recover_locked(src, out, keep, map_fd(fd, src))
    finally:
        os.close(fd)  # releases the shared lock (after any deletion)


def _recover_locked(src: Path, out: str | Path | None, keep: bool,
                    buf: Any) -> tuple[Path, ScanResult]:
    sr, buf = scan(src, buf)
    if sr.complete and not sr.damaged and sr.data_crc_ok is not False:
        raise LogError(f"{src} is already a complete, intact MCAP file: nothing to recover")
    if sr.header is None:
        raise CorruptLogError(f"{src} has no complete MCAP header: nothing is recoverable")
    n_in = sum(len(c.index[ch][0]) for c in sr.chunks if c.indexed for ch in c.index)
    if n_in == 0:
        raise NothingRecoveredError(
            f"{src}: no complete chunk, 0 messages are recoverable (the header, metadata "
            "and attachments alone are not a session); nothing written")
    data = rebuild(sr, buf)
    dest = Path(out) if out is not None else recovered_name(src)
    tmp = dest.with_name(dest.name + f".tmp{os.getpid()}")
    try:
        _write_new(tmp, data)
        check, _ = scan(tmp)
        n_out = sum(len(c.index[ch][0]) for c in check.chunks for ch in c.index)
        if not check.complete or n_out != n_in:
            raise CorruptLogError(f"recovery of {src} did not verify ({n_out} of {n_in} "
                                  "messages); the input is left untouched")
        final = place_unique(tmp, dest)
    except OSError as exc:
        raise LogError(f"cannot write {exc.filename or tmp}: {os_error_text(exc)}; "
                       f"{src} is left untouched (recover it where there is room: "
                       f"--out DIR/NAME.mcap, {len(data)} bytes)") from None
    finally:
        _remove(tmp)
    if not keep and src.name.endswith(".part"):
        src.unlink()
    return final, sr


def _write_new(path: Path, data: bytes) -> None:
    """Write ``data`` to a new file ``path``, flushed (a full disk fails here, not later)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fsync(fd)
    except OSError as exc:
        exc.filename = str(path)
        raise
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    """Delete ``path`` if it is still there (nothing half-written is left behind)."""
    try:
        path.unlink()
    except FileNotFoundError:
        pass
    except OSError:  # pragma: no cover - a read-only directory never had it
        pass
