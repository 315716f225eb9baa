"""The MCAP side of the recorder: drains the ring and writes the session file.

It runs off the control thread, normally as its own process
(``python -m pendhil.log.writer_process``, fed through the shared-memory ring of
:mod:`pendhil.log.ring`): the pure-Python mcap writer costs ~9 µs per message and stalls
20–26 ms when it closes a chunk, and in a thread of the control process it would hold
the GIL for up to the 5 ms switch interval. In its own process it costs the control
thread nothing but the ring write. A thread host (``writer="thread"``) runs the same code
in-process for environments that cannot start a process.

File life cycle: the file is ``NAME.mcap.part`` while recording; every
``flush_interval`` seconds (default 0.5 s) the open chunk is closed and written with its
message indexes and the stream flushed (``os.fsync`` too with ``fsync=True``), so a
crash loses at most that much; :meth:`SessionWriter.finish` writes the ``end`` metadata
record, the summary, and renames the file to ``NAME.mcap`` (never over an existing file).
If the recording process disappears without closing (SIGKILL, crash) the writer process
notices (its parent changes), drains what was recorded, and finishes the file with status
``"aborted"``; if both die, the ``.part`` remains for ``pendhil log recover``.
"""

from __future__ import annotations

import json
import os
import struct
import time
from collections import Counter
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from .ring import LONG_CLOSE, LONG_EVENT, Consumer
from .schemas import (
    CDR_HEADER,
    EVENTS_TOPIC,
    LOG_LEVELS,
    LOG_SCHEMA_BYTES,
    LOG_SCHEMA_NAME,
    TOPICS,
)

PROFILE = "pendhil"
LIBRARY = "pendhil-recorder"
_T = struct.Struct("<d")


def place_unique(src: Path, dest: Path) -> Path:
    """Move file ``src`` to ``dest``, or ``<stem>-n.mcap`` if taken; never overwrites."""
    stem = dest.name[: -len(".mcap")] if dest.name.endswith(".mcap") else dest.name
    n = 0
    while True:
        target = dest if n == 0 else dest.with_name(f"{stem}-{n}.mcap")
        try:
            os.link(src, target)  # fails if target exists: no overwrite, no race
        except FileExistsError:
            n += 1
            continue
        except OSError:  # filesystem without hard links
            if target.exists():
                n += 1
                continue
            os.rename(src, target)
            return target
        os.unlink(src)
        return target


def finalize_name(part: Path) -> Path:
    """Move ``NAME.mcap.part`` to ``NAME.mcap`` (``NAME-n.mcap`` if taken)."""
    base = part.name[: -len(".part")] if part.name.endswith(".part") else part.name + ".mcap"
    return place_unique(part, part.with_name(base))


class SessionWriter:
    """Owns the MCAP writer of one session; fed by :class:`~pendhil.log.ring.Consumer`."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        self.cfg = cfg
        self.part = Path(cfg["part_path"])
        self.start_ns: int = cfg["start_ns"]
        self.fsync: bool = cfg.get("fsync", False)
        self.stream = open(self.part, "r+b")  # noqa: SIM115 (reserved by the recorder)
        self.stream.truncate(0)
        comp = CompressionType.ZSTD
        try:
            import zstandard  # noqa: F401
        except ImportError:
            comp = CompressionType.NONE
        self.mcap = Writer(self.stream, chunk_size=cfg.get("chunk_size", 1 << 26),
                           compression=comp)
        self.mcap.start(profile=PROFILE, library=LIBRARY)
        for name, record in cfg["metadata"].items():
            self.mcap.add_metadata(name, record)
        for name, (media_type, data) in cfg["attachments"].items():
            self.mcap.add_attachment(self.start_ns, self.start_ns, name, media_type, data)
        self.channels: list[int] = []
        for spec in TOPICS:
            sid = self.mcap.register_schema(spec.schema_name, "ros2msg", spec.ros2msg.encode())
            self.channels.append(self.mcap.register_channel(spec.topic, "cdr", sid))
        sid = self.mcap.register_schema(LOG_SCHEMA_NAME, "jsonschema", LOG_SCHEMA_BYTES)
        self.events_channel = self.mcap.register_channel(EVENTS_TOPIC, "json", sid)
        self.counts: Counter[str] = Counter()
        self.last_t = 0.0
        self.close_request: dict[str, Any] | None = None
        self.flush()

    def _log_time(self, t: float) -> int:
        try:
            return self.start_ns + round(t * 1e9)
        except (ValueError, OverflowError):  # NaN/inf sample time: keep the message
            return self.start_ns

    def on_message(self, index: int, body: bytes) -> None:
        t = _T.unpack_from(body, 0)[0]
        lt = self._log_time(t)
        if t > self.last_t:
            self.last_t = t
        self.mcap.add_message(self.channels[index], lt, CDR_HEADER + body, lt)
        self.counts[TOPICS[index].topic] += 1

    def on_long(self, sub: int, data: bytes) -> None:
        if sub == LONG_EVENT:
            ev = json.loads(data)
            lt = self._log_time(ev["t"])
            msg = {"timestamp": {"sec": lt // 1_000_000_000, "nsec": lt % 1_000_000_000},
                   "level": LOG_LEVELS.get(ev["level"], 0), "message": ev["message"],
                   "name": ev["name"], "file": ev.get("file", ""), "line": ev.get("line", 0)}
            self.mcap.add_message(self.events_channel, lt, json.dumps(msg).encode(), lt)
            self.counts[EVENTS_TOPIC] += 1
        elif sub == LONG_CLOSE:
            self.close_request = json.loads(data)

    def flush(self) -> None:
        """Close the open chunk and push everything to the OS (and the disk with fsync)."""
        self.mcap.flush()
        if self.fsync:
            os.fsync(self.stream.fileno())

    def finish(self, status: str, counts: dict[str, Any], dropped: int) -> Path:
        """Write the ``end`` record and the summary, rename to ``.mcap``; the final path."""
        end = {
            "status": status,
            "counts": json.dumps(counts, default=str),
            "messages": json.dumps(dict(self.counts)),
            "dropped": str(dropped),
            "last_t": repr(self.last_t),
            "end_ns": str(time.time_ns()),
        }
        self.mcap.flush()  # the last chunk first, so the end record follows all data
        self.mcap.add_metadata("end", end)
        self.mcap.finish()
        self.stream.flush()
        if self.fsync:
            os.fsync(self.stream.fileno())
        self.stream.close()
        return finalize_name(self.part)


def run_consumer(writer: SessionWriter, consumer: Consumer, flush_interval: float,
                 alive: Any = None, poll: float = 0.01) -> tuple[str, dict[str, Any], int]:
    """Drain until a close record arrives (or ``alive()`` turns False); flush on schedule.

    Returns (status, counts, dropped) from the close record, or ``("aborted", {}, 0)`` when
    the recording side vanished.
    """
    last_flush = time.monotonic()
    while True:
        n = consumer.drain()
        if writer.close_request is not None:
            req = writer.close_request
            return req.get("status", "ok"), req.get("counts", {}), int(req.get("dropped", 0))
        now = time.monotonic()
        if now - last_flush >= flush_interval:
            writer.flush()
            last_flush = now
        if alive is not None and not alive():
            consumer.drain(limit=consumer.nslots)  # what is there now, once (bounded)
            if writer.close_request is not None:  # it did close, just before going
                continue
            return "aborted", {"reason": "the recording process ended without close()"}, 0
        if n == 0:
            time.sleep(poll)
