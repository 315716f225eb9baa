"""Rebuild a complete MCAP file from a ``.part`` (or any truncated MCAP file).

The data section is copied record by record, byte for byte (chunks stay compressed as
they were, nothing is re-encoded); the cut-off tail — at most the last flush interval of a
killed session — is dropped; the message indexes of the last chunk are rebuilt if the crash
cut them; then an ``end`` metadata record (status ``"recovered"``), ``DataEnd``, a full
summary (schemas, channels, statistics, chunk / metadata / attachment indexes, summary
offsets) and the footer are appended. The result opens with the mcap library's
``make_reader``, in Foxglove, and with :func:`pendhil.log.open_session`.
"""

from __future__ import annotations

import json
import os
import struct
import time
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import AttachmentIndex, ChunkIndex, DataEnd, Metadata, MetadataIndex

from .errors import CorruptLogError, LogError
from .mcapfile import MAGIC, SummaryParts, message_index_bytes, record_bytes, summary_bytes
from .scan import ChunkInfo, ScanResult, scan
from .writer import place_unique


def rebuild(sr: ScanResult, buf: bytes, status: str = "recovered") -> bytes:
    """The bytes of a complete MCAP file holding everything readable in ``sr``."""
    out = bytearray(MAGIC)
    chunk_indexes: list[ChunkIndex] = []
    meta_indexes: list[MetadataIndex] = []
    att_indexes: list[AttachmentIndex] = []
    chunk_by_offset = {c.offset: c for c in sr.chunks}
    att_iter = iter(sr.attachments)
    meta_names = iter(sr.metadata)
    has_end = any(m.name == "end" for m in sr.metadata)
    counts: dict[int, int] = {}
    t_min, t_max = None, None
    n_msgs = 0
    skip_index = False
    for op, start, end in sr.records:
        if op in (Opcode.DATA_END, Opcode.FOOTER):
            break
        if op == Opcode.MESSAGE_INDEX:
            if skip_index:
                continue  # regenerated after its chunk
            out += buf[start:end]
            continue
        if op == Opcode.CHUNK:
            info = chunk_by_offset[start]
            if not info.indexed:
                skip_index = True  # undecodable chunk: drop it and its indexes
                continue
            pos = len(out)
            out += buf[start:end]
            walked_or_missing = info is sr.chunks[-1] and not sr.complete
            ci = ChunkIndex(message_start_time=info.start_time, message_end_time=info.end_time,
                            chunk_start_offset=pos, chunk_length=end - start,
                            message_index_offsets={}, message_index_length=0,
                            compression=info.compression,
                            compressed_size=info.data_length,
                            uncompressed_size=info.uncompressed_size)
            if walked_or_missing or not _has_index_records(sr, start):
                idx_pos = len(out)
                out += message_index_bytes(info.index)
                skip_index = True
            else:
                idx_pos = len(out)
                skip_index = False
            # offsets of the message index records (ours or the copied ones)
            ci.message_index_offsets = _index_offsets(info, idx_pos, sr, start, skip_index,
                                                      buf)
            ci.message_index_length = _index_length(sr, start, skip_index, info)
            chunk_indexes.append(ci)
            for ch, (lt, _o) in info.index.items():
                counts[ch] = counts.get(ch, 0) + len(lt)
                n_msgs += len(lt)
                if len(lt):
                    lo, hi = int(lt.min()), int(lt.max())
                    t_min = lo if t_min is None else min(t_min, lo)
                    t_max = hi if t_max is None else max(t_max, hi)
            continue
        skip_index = False
        pos = len(out)
        out += buf[start:end]
        if op == Opcode.METADATA:
            m = next(meta_names)
            meta_indexes.append(MetadataIndex(offset=pos, length=end - start, name=m.name))
        elif op == Opcode.ATTACHMENT:
            a = next(att_iter)
            att_indexes.append(AttachmentIndex(
                offset=pos, length=end - start, create_time=a.create_time,
                log_time=a.log_time, data_size=len(a.data), name=a.name,
                media_type=a.media_type))
        elif op == Opcode.MESSAGE:
            ch, _seq, lt = struct.unpack_from("<HIQ", buf, start + 9)
            counts[ch] = counts.get(ch, 0) + 1
            n_msgs += 1
            t_min = lt if t_min is None else min(t_min, lt)
            t_max = lt if t_max is None else max(t_max, lt)

    if not has_end:
        last_t = (t_max - int(_session_start(sr) or t_min or 0)) / 1e9 if t_max else 0.0
        data = record_bytes(Metadata(name="end", metadata={
            "status": status,
            "counts": "{}",
            "messages": json.dumps(_topic_counts(sr, counts)),
            "dropped": "",
            "last_t": repr(last_t),
            "end_ns": str(time.time_ns()),
            "recovered_from": sr.path.name,
            "recovered_problems": json.dumps(sr.problems),
        }))
        meta_indexes.append(MetadataIndex(offset=len(out), length=len(data), name="end"))
        out += data

    out += record_bytes(DataEnd(data_section_crc=0))
    parts = SummaryParts(schemas=dict(sr.schemas), channels=dict(sr.channels),
                         chunk_indexes=chunk_indexes, metadata_indexes=meta_indexes,
                         attachment_indexes=att_indexes, counts=counts, t_min=t_min,
                         t_max=t_max)
    out += summary_bytes(len(out), parts)
    return bytes(out)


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


def _following_index_records(sr: ScanResult, chunk_start: int) -> list[tuple[int, int, int]]:
    """The MessageIndex records that directly follow the chunk at ``chunk_start``."""
    k = next(i for i, r in enumerate(sr.records) if r[1] == chunk_start)
    out = []
    for r in sr.records[k + 1:]:
        if r[0] != Opcode.MESSAGE_INDEX:
            break
        out.append(r)
    return out


def _has_index_records(sr: ScanResult, chunk_start: int) -> bool:
    return bool(_following_index_records(sr, chunk_start))


def _index_offsets(info: ChunkInfo, idx_pos: int, sr: ScanResult, chunk_start: int,
                   regenerated: bool, buf: bytes) -> dict[int, int]:
    if regenerated:
        offs, pos = {}, idx_pos
        for ch in sorted(info.index):
            offs[ch] = pos
            pos += 15 + 16 * len(info.index[ch][0])
        return offs
    offs, pos = {}, idx_pos
    for _op, s, e in _following_index_records(sr, chunk_start):
        ch = struct.unpack_from("<H", buf, s + 9)[0]
        offs[ch] = pos
        pos += e - s
    return offs


def _index_length(sr: ScanResult, chunk_start: int, regenerated: bool,
                  info: ChunkInfo) -> int:
    if regenerated:
        return sum(15 + 16 * len(info.index[ch][0]) for ch in info.index)
    return sum(e - s for _op, s, e in _following_index_records(sr, chunk_start))


def recovered_name(path: Path) -> Path:
    """``X.mcap.part`` → ``X.mcap``; any other ``X.mcap`` → ``X-recovered.mcap``."""
    if path.name.endswith(".mcap.part"):
        return path.with_name(path.name[: -len(".part")])
    stem = path.name[: -len(".mcap")] if path.name.endswith(".mcap") else path.name
    return path.with_name(f"{stem}-recovered.mcap")


def recover(path: str | Path, out: str | Path | None = None, *,
            keep: bool = True) -> tuple[Path, ScanResult]:
    """Write a complete, readable copy of the truncated MCAP file ``path``.

    The output is ``out`` or :func:`recovered_name` (never overwriting: ``-n`` is added if
    taken). With ``keep=False`` a ``.part`` input is deleted once the copy verified (it
    reopens and holds every message that was readable in the input). Returns the output
    path and the scan of the input (its ``problems`` say what was cut).
    """
    src = Path(path)
    if not src.exists():
        raise LogError(f"no such file: {src}")
    sr, buf = scan(src)
    if sr.complete:
        raise LogError(f"{src} is already a complete MCAP file: nothing to recover")
    if sr.header is None:
        raise CorruptLogError(f"{src} has no complete MCAP header: nothing is recoverable")
    data = rebuild(sr, buf)
    dest = Path(out) if out is not None else recovered_name(src)
    tmp = dest.with_name(dest.name + f".tmp{os.getpid()}")
    tmp.write_bytes(data)
    check, _ = scan(tmp)
    n_in = sum(len(c.index[ch][0]) for c in sr.chunks if c.indexed for ch in c.index)
    n_out = sum(len(c.index[ch][0]) for c in check.chunks for ch in c.index)
    if not check.complete or n_out != n_in:
        tmp.unlink()
        raise CorruptLogError(f"recovery of {src} did not verify ({n_out} of {n_in} "
                              "messages); the input is left untouched")
    final = place_unique(tmp, dest)
    if not keep and src.name.endswith(".part"):
        src.unlink()
    return final, sr
