"""Damaged but complete session files: bits flipped after the file was written.

The CRCs the writer stores (each chunk's, the data section's) find the damage;
``log info``/``log list``/``analyze`` report it (which chunks, how many messages lost), and
``log recover`` copies every intact chunk. The independent answer for what is intact: the
mcap library's own reader, chunk by chunk, with its CRC validation.
"""

from __future__ import annotations

import random
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.records import Chunk, Message
from mcap.stream_reader import CRCValidationError, StreamReader, breakup_chunk

from pendhil import cli
from pendhil.log import LogError, Recorder, open_session, recover
from pendhil.log.analysis.summary import session_metrics
from pendhil.log.mcap.scan import scan


def _session(tmp_path: Path) -> Path:
    """A 3 s virtual-clock session at 1 kHz (a chunk per 0.25 s): plant and controller
    carry the tick number, so every message is known."""
    with Recorder.create(tmp_path, scenario="damage", clock="virtual") as rec:
        tick = rec.tick_writer("plant", "controller")
        for k in range(3000):
            t = k * 1e-3
            tick(t, (float(k), 0.0, 0.01 * np.sin(t), 0.0, 0.0, 0.0, 1e5, 1e5, 0.0),
                 0.1 * k, 0.1 * k, 0.0, 0)
        rec.event(1.5, "info", "mark", "half way")
    (path,) = tmp_path.glob("*.mcap")
    return path


def _flip(path: Path, out: Path, positions: list[int], rnd: random.Random) -> None:
    data = bytearray(path.read_bytes())
    for i in positions:
        data[i] ^= 1 << rnd.randrange(8)
    out.write_bytes(bytes(data))


def _mcap_intact_messages(path: Path) -> list[tuple[int, int, bytes]]:
    """(channel, log_time, data) of every message in a chunk whose CRC the mcap library
    validates, in file order — up to where its stream reader gives up (a damaged record
    header: it cannot find the records after it)."""
    out = []
    with open(path, "rb") as fh:
        try:
            for rec in StreamReader(fh, emit_chunks=True).records:
                if isinstance(rec, Chunk):
                    try:
                        inner = breakup_chunk(rec, validate_crc=True)
                    except (CRCValidationError, Exception):  # noqa: BLE001 - damaged
                        continue
                    out.extend((m.channel_id, m.log_time, m.data) for m in inner
                               if isinstance(m, Message))
        except (McapError, ValueError, struct.error):
            pass
    return out


def _pendhil_messages(path: Path) -> list[tuple[int, int, bytes]]:
    out = []
    with open(path, "rb") as fh:
        for rec in StreamReader(fh, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                out.extend((m.channel_id, m.log_time, m.data)
                           for m in breakup_chunk(rec, validate_crc=True)
                           if isinstance(m, Message))
    return out


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_flipped_bits_in_two_chunks_are_reported_and_the_rest_recovered(tmp_path, seed,
                                                                         capsys):
    rnd = random.Random(seed)
    path = _session(tmp_path)
    sr, _ = scan(path)
    assert len(sr.chunks) >= 10
    hit = sorted(rnd.sample(range(2, len(sr.chunks) - 2), 2))
    positions = []
    for j in hit:  # 10 bits in the compressed data of each of the two chunks
        c = sr.chunks[j]
        positions += rnd.sample(range(c.data_offset, c.data_offset + c.data_length), 10)
    lost = sum(len(lt) for j in hit for lt, _o in sr.chunks[j].index.values())
    bad = tmp_path / "bad" / "damaged.mcap"
    bad.parent.mkdir()
    _flip(path, bad, positions, rnd)

    s = open_session(bad)
    assert s.complete and s.damaged
    assert [d["offset"] for d in s.damage] == [sr.chunks[j].offset for j in hit]
    assert sum(sum(d["lost"].values()) for d in s.damage) == lost
    assert s.message_count == open_session(path).message_count - lost

    assert cli.main(["log", "info", str(bad)]) == 1
    out = capsys.readouterr().out
    assert f"{len(hit)} chunk(s) unreadable, {lost} messages lost" in out
    assert cli.main(["log", "list", "--dir", str(bad.parent)]) == 0
    assert f"damaged (ok, {lost} lost)" in capsys.readouterr().out
    m = session_metrics(s)
    assert m["session"]["status"] == "damaged (ok)"
    assert m["response"] is not None and m["response"]["balanced"] is not None
    assert cli.main(["analyze", str(bad)]) == 1  # measured from the intact chunks: a failed check
    err = capsys.readouterr().err
    for j in hit:
        n = sum(len(lt) for lt, _o in sr.chunks[j].index.values())
        assert f"damaged chunk at byte {sr.chunks[j].offset} " in err
        assert f"{n} messages lost" in err

    final, _ = recover(bad)
    assert final.name == "damaged-recovered.mcap"
    r = open_session(final)
    assert r.complete and not r.damaged and r.meta("recovery", "messages_lost") == lost
    assert _pendhil_messages(final) == _mcap_intact_messages(bad)
    # the plant messages kept are exactly the intact chunks' ticks
    x = r.topic("plant")["x"]
    assert len(x) == 3000 - sum(len(sr.chunks[j].index.get(1, ((),))[0]) for j in hit)
    assert np.all(np.diff(x) > 0)


@pytest.mark.parametrize("seed", range(4))
def test_twenty_bits_anywhere_mid_file_never_pass_as_intact(tmp_path, seed):
    """20 bits flipped anywhere in the middle third (chunks, message indexes, metadata):
    the data section CRC catches it; recover either salvages a verified file or refuses
    with a LogError, never a traceback."""
    rnd = random.Random(100 + seed)
    path = _session(tmp_path)
    n = path.stat().st_size
    bad = tmp_path / "bad.mcap"
    _flip(path, bad, rnd.sample(range(n // 3, 2 * n // 3), 20), rnd)
    s = open_session(bad)
    assert s.damaged
    assert s.problems
    try:
        final, _ = recover(bad)
    except LogError:
        return
    r = open_session(final)
    assert r.complete and not r.damaged
    salvaged = _pendhil_messages(final)
    by_mcap = _mcap_intact_messages(bad)
    assert salvaged[:len(by_mcap)] == by_mcap  # all that mcap's reader finds intact …
    assert set(salvaged) <= set(_pendhil_messages(path))  # … and nothing invented


def test_intact_file_is_not_recovered_again(tmp_path):
    path = _session(tmp_path)
    assert not open_session(path).damaged
    with pytest.raises(LogError, match="already a complete, intact"):
        recover(path)


def _mcap_messages_per_chunk(path: Path) -> list[list[tuple[int, int, bytes]]]:
    with open(path, "rb") as fh:
        return [[(m.channel_id, m.log_time, m.data)
                 for m in breakup_chunk(rec, validate_crc=True) if isinstance(m, Message)]
                for rec in StreamReader(fh, emit_chunks=True).records
                if isinstance(rec, Chunk)]


@pytest.mark.parametrize("field", ["length", "compression"])
def test_a_damaged_chunk_header_skips_that_chunk_only(tmp_path, field):
    """A flipped bit in a chunk's record length (or its compression name) used to end the
    scan there: every chunk after it was lost. Now the scan finds the next chunk (from the
    summary's chunk index) and recovery keeps all the others — exactly the messages the
    mcap library reads from the intact file's other chunks."""
    path = _session(tmp_path)
    sr, _ = scan(path)
    j = len(sr.chunks) // 2
    c = sr.chunks[j]
    data = bytearray(path.read_bytes())
    if field == "length":
        data[c.offset + 1 + 3] ^= 0x40  # the record length, 2^30 bytes more
    else:
        data[c.offset + 9 + 32] ^= 0x01  # "zstd" → "{std"
    bad = tmp_path / "bad" / "hdr.mcap"
    bad.parent.mkdir()
    bad.write_bytes(bytes(data))
    s = open_session(bad)
    assert s.damaged or s.problems
    final, _ = recover(bad)
    per_chunk = _mcap_messages_per_chunk(path)
    expected = [m for k, msgs in enumerate(per_chunk) if k != j for m in msgs]
    assert _pendhil_messages(final) == expected
