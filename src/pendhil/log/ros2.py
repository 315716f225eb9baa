"""A session as a ROS 2 bag (MCAP, profile ``ros2``) that ROS 2 tools read.

pendhil's own files use profile ``pendhil`` and events as JSON (``foxglove.Log``,
``jsonschema``): right for Foxglove and our reader, refused by ROS 2 readers (``rosbags``:
"Profile is not ros2"; a json channel has no ROS 2 message type). ``export_ros2`` writes
the same session as a bag those tools accept: header profile ``ros2``; every numeric
topic unchanged (already CDR with ``ros2msg`` schemas, written from the arrays the reader
gathers); ``/events`` as ``rcl_interfaces/msg/Log`` (CDR; levels DEBUG 10 … FATAL 50;
``function`` empty); each channel with the ``offered_qos_profiles`` metadata rosbag2
writes (reliable, volatile, keep-last 10); the metadata records copied. Written with
mcap's own writer (zstd chunks).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer

from .export import written
from .reader import Session
from .schemas import CDR_HEADER, EVENTS_TOPIC

LOG_TYPE = "rcl_interfaces/msg/Log"
LOG_MSGDEF = """byte DEBUG=10
byte INFO=20
byte WARN=30
byte ERROR=40
byte FATAL=50
builtin_interfaces/Time stamp
uint8 level
string name
string msg
string file
string function
uint32 line
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
"""
#: pendhil's level names → rcl_interfaces/msg/Log levels
RCL_LEVELS = {"unknown": 0, "debug": 10, "info": 20, "warning": 30, "error": 40, "fatal": 50}
QOS = ("- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
       "  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n"
       "  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n"
       "  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n"
       "  avoid_ros_namespace_conventions: false\n")


def _cdr_string(out: bytearray, text: str) -> None:
    data = text.encode() + b"\x00"
    out += b"\x00" * (-(len(out) - 4) % 4)  # align to 4 (relative to the body)
    out += struct.pack("<I", len(data)) + data


def log_cdr(lt: int, level: str, name: str, message: str, file: str, line: int) -> bytes:
    """One ``rcl_interfaces/msg/Log`` message in little-endian CDR (with its header)."""
    out = bytearray(CDR_HEADER)
    out += struct.pack("<iIB", lt // 1_000_000_000, lt % 1_000_000_000,
                       RCL_LEVELS.get(level, 0))
    for text in (name, message, file, ""):
        _cdr_string(out, text)
    out += b"\x00" * (-(len(out) - 4) % 4)
    out += struct.pack("<I", max(0, int(line)))
    return bytes(out)


def export_ros2(s: Session, path: str | Path) -> int:
    """Write ``s`` as a ros2-profile MCAP at ``path``; returns the messages written."""
    with written(path):
        return _write_ros2(s, path)


def _write_ros2(s: Session, path: str | Path) -> int:
    n = 0
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="pendhil log export")
        for name, record in s.metadata.items():
            w.add_metadata(name, dict(record))
        for topic, info in s.topics.items():
            if not info.fixed_size or info.count == 0:
                continue
            sid = w.register_schema(info.schema_name, "ros2msg", s.schema_text(topic).encode())
            cid = w.register_channel(topic, "cdr", sid, {"offered_qos_profiles": QOS})
            td = s.topic(topic)
            body = np.ascontiguousarray(td.data).view(np.uint8).reshape(len(td), -1)
            for k in range(len(td)):
                lt = int(td.log_time[k])
                w.add_message(cid, lt, CDR_HEADER + body[k].tobytes(), lt)
            n += len(td)
        events = s.events()
        if events:
            sid = w.register_schema(LOG_TYPE, "ros2msg", LOG_MSGDEF.encode())
            cid = w.register_channel(EVENTS_TOPIC, "cdr", sid, {"offered_qos_profiles": QOS})
            for ev in events:
                lt = s.start_ns + round(ev["t"] * 1e9)
                w.add_message(cid, lt, log_cdr(lt, ev["level"], ev["name"], ev["message"],
                                               ev["file"], ev["line"]), lt)
            n += len(events)
        w.finish()
    return n
