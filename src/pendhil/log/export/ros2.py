"""A session as a ROS 2 bag (rosbag2, MCAP storage) that ROS 2 tools read.

pendhil's own files use profile ``pendhil`` and events as JSON (``foxglove.Log``,
``jsonschema``): right for Foxglove and our reader, refused by ROS 2 readers (``rosbags``:
"Profile is not ros2"; a json channel has no ROS 2 message type). ``export_ros2`` writes
the same session as a rosbag2 bag *directory* through rosbags' own writer
(``rosbags.rosbag2.Writer``, storage ``mcap``, bag version 9): ``BAG/metadata.yaml``
(topics, types, their RIHS01 type hashes, message counts, start and duration, QoS) and
``BAG/BAG.mcap``, which ``ros2 bag info|play BAG`` and ``rosbags`` open. In it:

- every numeric topic unchanged (already CDR with ``ros2msg`` schemas, written from the
  arrays the reader gathers), with the schema text as the session stores it (units in
  comments, the enum constants right before their field); the types are the
  ``pendhil_msgs`` interface package (``ros2/pendhil_msgs``, :mod:`pendhil.log.export.ros2pkg`);
- ``/events`` as ``rcl_interfaces/msg/Log`` (CDR; levels DEBUG 10 … FATAL 50;
  ``function`` empty);
- the bus also as ``can_msgs/msg/Frame`` (ros2_socketcan's topics: ``/from_can_bus`` the
  frames the controller received, ``/to_can_bus`` those it sent; ``header.stamp`` the
  frame's log time, ``header.frame_id`` ``can0``), for tools that know that message;
- the session's metadata records and attachments in ``metadata.yaml``'s ``custom_data``
  (rosbag2's only place for them): ``pendhil.<record>`` = the record as JSON,
  ``attachment:<name>`` = a text attachment (the scenario TOML, the DBC) verbatim,
  ``attachment-base64:<name>`` = any other one in base64.

Why no ``std_msgs/Header`` in pendhil's own types: it holds a string (``frame_id``), so
the messages would no longer have one fixed size, which the reader's array gathering and
the ring's fixed slots rely on; the sample time is ``t`` (s, session clock) and the log
time the stamp (Unix ns), which ``header.stamp`` would only repeat.
"""

from __future__ import annotations

import base64
import json
import shutil
import struct
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import LogError
from ..mcap.reader import Session
from ..naming import os_error_text
from ..topics import CDR_HEADER, EVENTS_TOPIC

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
    """Write ``s`` as a rosbag2 bag directory at ``path`` (which must not exist); returns
    the messages written. A failure to write removes what was half written."""
    out = Path(path)
    if out.exists():
        raise LogError(f"{out} exists: a ROS 2 bag is a new directory (give another --out)")
    try:
        return _write_ros2(s, out)
    except OSError as exc:
        shutil.rmtree(out, ignore_errors=True)
        raise LogError(f"cannot write {out}: {os_error_text(exc)}; nothing written "
                       "(the session is untouched)") from None


def _typestore() -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)  # std_msgs, builtin_interfaces, rcl_interfaces
    ts.register(get_types_from_msg(CAN_FRAME_MSGDEF, CAN_FRAME_TYPE))
    return ts


def _write_ros2(s: Session, path: Path) -> int:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import get_types_from_msg

    ts = _typestore()
    n = 0
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    w.open()
    try:
        for name, record in s.metadata.items():
            w.set_custom_data(f"pendhil.{name}", json.dumps(record))
        for name, data in s.attachments.items():
            try:
                w.set_custom_data(f"attachment:{name}", data.decode("utf-8"))
            except UnicodeDecodeError:
                w.set_custom_data(f"attachment-base64:{name}",
                                  base64.b64encode(data).decode())
        for topic, info in s.topics.items():
            if not info.fixed_size or info.count == 0:
                continue
            text = s.schema_text(topic)
            ts.register(get_types_from_msg(text, info.schema_name))
            conn = w.add_connection(topic, info.schema_name, msgdef=text,
                                    rihs01=ts.hash_rihs01(info.schema_name))
            td = s.topic(topic)
            body = np.ascontiguousarray(td.data).view(np.uint8).reshape(len(td), -1)
            for k in range(len(td)):
                w.write(conn, int(td.log_time[k]), CDR_HEADER + body[k].tobytes())
            n += len(td)
        events = s.events()
        if events:
            conn = w.add_connection(EVENTS_TOPIC, LOG_TYPE, typestore=ts)
            for ev in events:
                lt = s.start_ns + round(ev["t"] * 1e9)
                w.write(conn, lt, log_cdr(lt, ev["level"], ev["name"], ev["message"],
                                          ev["file"], ev["line"]))
            n += len(events)
        if s.has("can"):
            n += _write_can_frames(s, w, ts)
    finally:
        w.close()
    return n


#: can_msgs/msg/Frame (ros2_socketcan's message)
CAN_FRAME_TYPE = "can_msgs/msg/Frame"
CAN_FRAME_MSGDEF = """std_msgs/Header header
uint32 id
bool is_rtr
bool is_extended
bool is_error
uint8 dlc
uint8[8] data
"""
#: ros2_socketcan's topics: received from the bus / to be sent to it (controller's view)
CAN_RX_TOPIC, CAN_TX_TOPIC = "/from_can_bus", "/to_can_bus"


def _write_can_frames(s: Session, w: Any, ts: Any) -> int:
    f = s.topic("can")
    Frame = ts.types[CAN_FRAME_TYPE]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    conns = {True: w.add_connection(CAN_RX_TOPIC, CAN_FRAME_TYPE, typestore=ts),
             False: w.add_connection(CAN_TX_TOPIC, CAN_FRAME_TYPE, typestore=ts)}
    for k in range(len(f)):
        lt = int(f.log_time[k])
        cid = int(f["can_id"][k])
        msg = Frame(header=Header(stamp=Time(sec=lt // 1_000_000_000,
                                             nanosec=lt % 1_000_000_000), frame_id="can0"),
                    id=cid, is_rtr=False, is_extended=cid > 0x7FF, is_error=False,
                    dlc=int(f["dlc"][k]), data=np.array(f["data"][k], dtype=np.uint8))
        w.write(conns[bool(f["rx"][k])], lt, ts.serialize_cdr(msg, CAN_FRAME_TYPE))
    return len(f)
