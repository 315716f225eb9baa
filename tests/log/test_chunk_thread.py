"""The chunk writer thread (``native/chunkwriter.c``, pendhil.log.record.chunkthread): an
inline session's chunks are compressed and written by it, and the file is the one the
recording thread writes alone — every message the same through the mcap library's reader
with its CRC checks, the same chunks, and a data-section CRC that zlib recomputes from the
file's bytes; a failed write comes back as its errno."""

from __future__ import annotations

import ctypes.util
import errno
import os
import struct
import time
import zlib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

from pendhil.log import Recorder
from pendhil.log.record.chunkthread import ChunkThread

pytestmark = pytest.mark.skipif(
    os.name != "posix" or not ctypes.util.find_library("zstd"),
    reason="the writer thread loads the system's libzstd (POSIX)")

TICK_KEYS = ("plant", "measurement", "estimate", "controller")


@contextmanager
def _thread(path: Path, flags: int = os.O_WRONLY) -> Iterator[ChunkThread]:
    """A writer thread for the file ``path`` (made empty, opened with ``flags``)."""
    path.write_bytes(b"")
    fd = os.open(path, flags)
    try:
        th = ChunkThread.open(fd, -3, False)
        assert th is not None
        yield th
        th.close()
    finally:
        os.close(fd)


def _ticks(n: int) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, ...]]]:
    rng = np.random.default_rng(3)
    t = np.arange(n) * 1e-3
    return t, {"plant": (rng.normal(size=(n, 9)),),
               "measurement": (t, rng.normal(size=(n, 3)), rng.random(n) > 0.1),
               "estimate": (rng.normal(size=(n, 6)),),
               "controller": (rng.normal(size=n), rng.normal(size=n), rng.normal(size=n),
                              rng.integers(0, 8, n).astype(np.uint32))}


def _record(out: Path, n: int = 2600, per_call: int = 250) -> Path:
    """n ticks handed over as the native loop hands them, a few events between."""
    rec = Recorder.create(out, scenario="thread", clock="virtual", writer="inline")
    t, parts = _ticks(n)
    for a in range(0, n, per_call):
        b = min(n, a + per_call)
        rec.tick_rows(TICK_KEYS, t[a:b], {k: tuple(c[a:b] for c in v)
                                          for k, v in parts.items()})
        rec.event(float(t[b - 1]), "info", "test", f"ticks up to {b}")
    return rec.close()


def _read(path: Path) -> dict[str, Any]:
    """What the mcap library reads (CRCs checked), times relative to the first chunk."""
    with open(path, "rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None
        t0 = min(c.message_start_time for c in summary.chunk_indexes)
        messages = [(ch.topic, m.log_time - t0, m.data if ch.topic != "/events" else b"")
                    for _s, ch, m in reader.iter_messages(log_time_order=False)]
        # (the events' JSON holds the wall-clock start: their size may differ by a digit)
        chunks = [(c.message_start_time - t0, c.message_end_time - t0, c.compression,
                   sorted(c.message_index_offsets)) for c in summary.chunk_indexes]
        sizes = [c.uncompressed_size for c in summary.chunk_indexes]
        counts = dict(summary.statistics.channel_message_counts)
    data = path.read_bytes()
    import zstandard

    indexes = []  # per MessageIndex record: channel, its log times − t0 (checked below)
    for c in summary.chunk_indexes:
        at = c.chunk_start_offset
        clen = struct.unpack_from("<Q", data, at + 45)[0]
        records = zstandard.ZstdDecompressor().decompress(data[at + 53:at + 53 + clen])
        for ch, at in sorted(c.message_index_offsets.items()):
            op, _length, got_ch, n = struct.unpack_from("<BQHI", data, at)
            assert (op, got_ch) == (0x07, ch)
            pairs = np.frombuffer(data, "<u8", n // 8, at + 15).reshape(-1, 2)
            assert (np.diff(pairs[:, 0].astype(np.int64)) >= 0).all()  # sorted by time
            for t, off in pairs.tolist():  # each entry is its message's
                assert struct.unpack_from("<BQHIQ", records, off)[::2] == (0x05, ch, t)
            indexes.append((ch, (pairs[:, 0] - t0).tolist()))
    return {"messages": messages, "chunks": chunks, "counts": counts, "sizes": sizes,
            "indexes": indexes}


def _data_section_crc(path: Path) -> tuple[int, int]:
    """(the DataEnd record's CRC, zlib's CRC-32 of every byte before DataEnd)."""
    data = path.read_bytes()
    summary_start = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)[0]
    data_end = data[summary_start - 13:summary_start]
    assert data_end[0] == 0x0F  # DataEnd: opcode, length 4, crc
    return struct.unpack_from("<I", data_end, 9)[0], zlib.crc32(data[:summary_start - 13])


def test_an_inline_session_is_written_by_the_chunk_thread(tmp_path, monkeypatch):
    submitted: list[int] = []
    real = ChunkThread.submit

    def submit(self: ChunkThread, records: bytes, *args: Any) -> None:
        submitted.append(len(records))
        real(self, records, *args)

    monkeypatch.setattr(ChunkThread, "submit", submit)
    path = _record(tmp_path)
    got = _read(path)
    assert len(submitted) == len(got["chunks"]) >= 10
    assert submitted == got["sizes"]  # every chunk, its records whole


def test_the_thread_writes_the_file_the_recording_thread_writes(tmp_path, monkeypatch):
    threaded = _record(tmp_path / "thread")
    monkeypatch.setattr(ChunkThread, "open", classmethod(lambda cls, *a: None))
    alone = _record(tmp_path / "alone")
    a, b = _read(threaded), _read(alone)
    assert a["messages"] == b["messages"] and len(a["messages"]) == 4 * 2600 + 11
    assert a["chunks"] == b["chunks"]
    assert a["counts"] == b["counts"]
    # the thread's message indexes (built in C) list what the recording thread's (numpy)
    # list, each entry its own message (checked in _read; the offsets themselves differ
    # behind an event: its JSON's length follows the wall-clock start)
    assert a["indexes"] == b["indexes"]
    for path in (threaded, alone):
        stored, recomputed = _data_section_crc(path)
        assert stored == recomputed != 0


def test_a_failed_write_comes_back_as_its_errno(tmp_path):
    part = tmp_path / "x.bin"
    with _thread(part, os.O_RDONLY) as th:  # writes fail with EBADF
        records, _index = _messages(np.random.default_rng(2), 50)
        th.submit(records, 0)
        with pytest.raises(RuntimeError, match="busy"):
            th.submit(records, 0)
        got = th.result(block=True)
        assert got is not None and got.errno == errno.EBADF
        assert th.result(block=True) is None  # collected: nothing in flight
        th.close()
        with pytest.raises(RuntimeError, match="closed"):
            th.submit(records, 0)
    assert part.read_bytes() == b""


def test_the_thread_writes_a_chunk_record_the_mcap_reader_takes(tmp_path):
    """One chunk written by the thread alone, after a file head: the mcap reader finds its
    records (decompressed, CRC checked) and the chunk's declared sizes."""
    path = _record(tmp_path, n=300, per_call=300)
    with open(path, "rb") as fh:
        summary = make_reader(fh, validate_crcs=True).get_summary()
    assert summary is not None
    data = path.read_bytes()
    for ci in summary.chunk_indexes:
        head = data[ci.chunk_start_offset:ci.chunk_start_offset + 9]
        assert head[0] == 0x06
        assert struct.unpack_from("<Q", head, 1)[0] + 9 == ci.chunk_length
        assert ci.compression == "zstd" and 0 < ci.compressed_size < ci.uncompressed_size


def _messages(rng: np.random.Generator, n: int) -> tuple[bytes, bytes]:
    """n MCAP Message records on channels 1-3 (log times partly out of order, some
    equal) and the MessageIndex records MCAP asks for: per channel in ascending order,
    (log time, offset) sorted by log time, equal times in record order."""
    out, at, by_ch = [], 0, {}
    for _ in range(n):
        ch = int(rng.integers(1, 4))
        t = int(rng.integers(0, 50)) * 1000
        data = rng.integers(0, 256, size=int(rng.integers(0, 40)), dtype=np.uint8).tobytes()
        rec = struct.pack("<BQHIQQ", 0x05, 22 + len(data), ch, 0, t, t) + data
        by_ch.setdefault(ch, []).append((t, at))
        out.append(rec)
        at += len(rec)
    index = b""
    for ch in sorted(by_ch):
        pairs = sorted(by_ch[ch], key=lambda p: p[0])  # stable: equal times keep order
        body = b"".join(struct.pack("<QQ", t, off) for t, off in pairs)
        index += struct.pack("<BQHI", 0x07, 6 + len(body), ch, len(body)) + body
    return b"".join(out), index


def test_every_chunk_is_written_once_whoever_writes_it(tmp_path):
    """Jobs collected at once (the caller then often writes them itself, the thread not
    having begun) and jobs left to the thread: each chunk is in the file once, in order,
    its records what zstd decompresses, its CRC zlib's, its message indexes those MCAP
    asks for (built here in Python); the data CRC carried on."""
    import zstandard

    rng = np.random.default_rng(7)
    path = tmp_path / "chunks.bin"
    jobs = [_messages(rng, int(rng.integers(1, 120))) for _ in range(300)]
    crc = 0
    with _thread(path) as th:
        for k, (records, index) in enumerate(jobs):
            th.submit(records, crc)
            got = None
            if k % 3 == 2:  # left to the thread (a poll never writes it here)
                end = time.monotonic() + 5.0
                while (got := th.result(block=False)) is None and time.monotonic() < end:
                    pass
                assert got is None or got.by_thread
            got = got or th.result(block=True)
            assert got.errno == 0 and got.index_len == len(index)
            crc = got.crc
    data = path.read_bytes()
    assert crc == zlib.crc32(data)
    pos = 0
    dctx = zstandard.ZstdDecompressor()
    for records, index in jobs:
        times = [struct.unpack_from("<Q", records, off + 15)[0]
                 for off in _record_offsets(records)]
        assert data[pos] == 0x06
        t0, t1, size, rcrc = struct.unpack_from("<QQQI", data, pos + 9)
        clen = struct.unpack_from("<Q", data, pos + 45)[0]
        assert (t0, t1, size, rcrc) == (min(times), max(times), len(records),
                                        zlib.crc32(records))
        assert dctx.decompress(data[pos + 53:pos + 53 + clen]) == records
        pos += 53 + clen
        assert data[pos:pos + len(index)] == index
        pos += len(index)
    assert pos == len(data)


def _record_offsets(records: bytes) -> list[int]:
    out, pos = [], 0
    while pos < len(records):
        out.append(pos)
        pos += 9 + struct.unpack_from("<Q", records, pos + 1)[0]
    return out


def test_records_that_are_not_whole_mcap_records_fail_the_chunk(tmp_path):
    path = tmp_path / "x.bin"
    with _thread(path) as th:
        good, _index = _messages(np.random.default_rng(1), 5)
        for bad in (good[:-1], good + b"\x05", b"\x05" + struct.pack("<Q", 3) + b"abc"):
            th.submit(bad, 0)
            got = th.result(block=True)
            assert got is not None and got.errno == errno.EINVAL
    assert path.read_bytes() == b""


@pytest.mark.parametrize("start_ns", [1_766_000_000_123_456_789, 0, 5])
def test_the_thread_sets_log_times_as_log_times_does(tmp_path, start_ns):
    """Messages on the named channels get log = publish time from their sample time t
    exactly as pendhil's log_times gives them (half to even, NaN and ±inf at the start,
    clipped, none before 0, numpy's int64 wrap past 2^63); other channels and the
    caller's buffer keep what they hold."""
    import zstandard

    from pendhil.log.record.tickblock import log_times

    ts = np.array([0.0, 1e-3, 1.5e-9, 2.5e-9, -2.5e-9, 0.25, 7.999, -1e-3, -7.0, np.nan,
                   np.inf, -np.inf, 1e10, -1e10, 9.2e9, 3e-10, 123456.789012345678])
    records = b"".join(
        struct.pack("<BQHIQQ", 0x05, 22 + 4 + 16, ch, 0, 77, 77) + b"\x00\x01\x00\x00"
        + struct.pack("<dd", t, 1.0)
        for t in ts for ch in (1, 2))  # channel 1 named, channel 2 not
    original = bytes(records)
    path = tmp_path / "t.bin"
    with _thread(path) as th:
        th.submit(records, 0, start_ns, 1 << 1)
        got = th.result(block=True)
        assert got is not None and got.errno == 0
    assert records == original
    data = path.read_bytes()
    clen = struct.unpack_from("<Q", data, 45)[0]
    out = zstandard.ZstdDecompressor().decompress(data[53:53 + clen])
    size = 9 + 22 + 4 + 16
    times = np.frombuffer(out, np.uint8).reshape(-1, size)[:, 15:31].copy().view("<u8")
    expect = log_times(start_ns, ts)
    assert np.array_equal(times[0::2, 0], expect) and np.array_equal(times[0::2, 1], expect)
    assert (times[1::2] == 77).all()
    assert (got.t0, got.t1) == (min(int(expect.min()), 77), max(int(expect.max()), 77))
