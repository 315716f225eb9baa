"""The MCAP records the writer and the recovery build themselves (``pendhil.log.mcap.records``,
with ``struct``) are byte for byte what the mcap library's record classes write (the
oracle), and a summary built from them is what its reader reads."""

from __future__ import annotations

import io

import mcap.records as lib
import pytest
from mcap.data_stream import RecordBuilder
from mcap.reader import make_reader

from pendhil.log.mcap import records as ours

#: one record of every kind the writer and the recovery write, non-ASCII text, maps with
#: several entries and empty ones, large numbers
CASES: list[tuple[str, dict]] = [
    ("Header", {"profile": "pendhil", "library": "pendhil-recorder ü"}),
    ("Footer", {"summary_start": 2**40 + 3, "summary_offset_start": 2**40 + 999,
                "summary_crc": 0xDEADBEEF}),
    ("Schema", {"id": 7, "name": "pendhil_msgs/msg/PlantState", "encoding": "ros2msg",
                "data": b"float64 t\nfloat64 x  # m\n"}),
    ("Schema", {"id": 1, "name": "", "encoding": "", "data": b""}),
    ("Channel", {"id": 3, "topic": "/plant/state", "message_encoding": "cdr",
                 "schema_id": 3, "metadata": {}}),
    ("Channel", {"id": 65535, "topic": "/θ", "message_encoding": "json", "schema_id": 2,
                 "metadata": {"a": "1", "größe": "ß" * 3}}),
    ("ChunkIndex", {"message_start_time": 1, "message_end_time": 2**63, "chunk_start_offset": 4096,
                    "chunk_length": 12345, "message_index_offsets": {1: 20000, 4: 20100},
                    "message_index_length": 215, "compression": "zstd",
                    "compressed_size": 9000, "uncompressed_size": 30000}),
    ("ChunkIndex", {"message_start_time": 0, "message_end_time": 0, "chunk_start_offset": 0,
                    "chunk_length": 0, "message_index_offsets": {}, "message_index_length": 0,
                    "compression": "", "compressed_size": 0, "uncompressed_size": 0}),
    ("Attachment", {"log_time": 17, "create_time": 18, "name": "scenario.toml",
                    "media_type": "application/toml", "data": b"duration = 8.0\n" * 40}),
    ("AttachmentIndex", {"offset": 99, "length": 700, "log_time": 17, "create_time": 18,
                         "data_size": 600, "name": "pendulum.dbc", "media_type": "text/plain"}),
    ("Statistics", {"message_count": 32013, "schema_count": 9, "channel_count": 9,
                    "attachment_count": 1, "metadata_count": 5, "chunk_count": 33,
                    "message_start_time": 10**18, "message_end_time": 10**18 + 8 * 10**9,
                    "channel_message_counts": {1: 8001, 2: 8001, 8: 3}}),
    ("Metadata", {"name": "session", "metadata": {"scenario": "default", "note": "ä\n"}}),
    ("Metadata", {"name": "end", "metadata": {}}),
    ("MetadataIndex", {"offset": 8, "length": 120, "name": "session"}),
    ("SummaryOffset", {"group_opcode": 0x08, "group_start": 123456, "group_length": 7890}),
    ("DataEnd", {"data_section_crc": 0x12345678}),
]


def _lib_bytes(rec: lib.McapRecord) -> bytes:
    rb = RecordBuilder()
    rec.write(rb)
    return rb.end()


@pytest.mark.parametrize(("kind", "fields"), CASES, ids=[c[0] for c in CASES])
def test_our_records_are_the_mcap_librarys_bytes(kind, fields):
    assert getattr(ours, kind)(**fields).encode() == _lib_bytes(getattr(lib, kind)(**fields))


def test_a_summary_of_our_records_reads_back_with_the_mcap_reader():
    """A minimal file: header, schema, channel, metadata, DataEnd, then summary_bytes (the
    statistics, chunk-less indexes, offsets, footer): mcap's reader gets it all back."""
    out = bytearray(ours.MAGIC + ours.Header("pendhil", "test").encode())
    parts = ours.SummaryParts()
    parts.schemas[1] = ours.Schema(1, "S", "ros2msg", b"float64 t\n")
    parts.channels[1] = ours.Channel(1, "/a", "cdr", 1, {})
    out += parts.schemas[1].encode() + parts.channels[1].encode()
    meta = ours.Metadata("session", {"k": "v"})
    parts.metadata_indexes.append(ours.MetadataIndex(len(out), len(meta.encode()), "session"))
    out += meta.encode()
    out += ours.DataEnd(0).encode()
    out += ours.summary_bytes(len(out), parts)
    r = make_reader(io.BytesIO(bytes(out)), validate_crcs=True)
    summary = r.get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.channels[1].topic == "/a" and summary.schemas[1].data == b"float64 t\n"
    assert summary.statistics.channel_count == 1 and summary.statistics.metadata_count == 1
    assert [(m.name, m.metadata) for m in r.iter_metadata()] == [("session", {"k": "v"})]
