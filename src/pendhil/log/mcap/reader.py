"""Open a session file and get its topics as numpy arrays (vectorised, no per-message loop).

::

    s = open_session("logs/20261212-120000-paper-fig6.mcap")
    s.topics                  # {"/plant/state": TopicInfo(...), ...}
    s.metadata["gains"]       # {"Kp": "[...]", ...} (strings, as stored)
    s.meta("gains", "Kp")     # parsed: [..]
    s.attachments             # {"scenario.toml": b"..."}
    p = s.topic("plant")      # or "/plant/state"; p["theta"], p["t"], p.log_time
    s.topic("plant", t0=1.0, t1=2.0)   # time window on the session clock [t0, t1]
    s.events()                # [{"t":…, "level": "warning", "name":…, "message":…}]

How fields are read: every fixed-size topic (cdr with a ros2msg schema of fixed-size
primitive fields — all of pendhil's numeric topics) is gathered per chunk with numpy from
the chunk's message index: offsets → an (n, size) byte matrix → a structured-array view.
The dtype comes from the schema stored *in the file*, so older files stay readable; fields
renamed since (``/estimate``'s x1 … x6, schema version 1) read under today's names.

A ``.part`` file, or a file cut by a crash, is read transparently: the data section is
scanned record by record (:mod:`pendhil.log.mcap.scan`), and everything complete before the cut
is available; ``complete`` is False and ``problems`` says what was wrong.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import CorruptLogError, LogError, MissingTopicError
from ..topics import (
    EVENTS_TOPIC,
    LEGACY_FIELDS,
    LOG_LEVEL_NAMES,
    TOPIC_BY_KEY,
    TOPIC_BY_NAME,
    topic_name,
)
from .records import MESSAGE_HEAD
from .ros2msg import renamed, ros2msg_dtype
from .scan import ScanResult, chunk_bytes, scan

log = logging.getLogger(__name__)


@dataclass
class TopicInfo:
    """A topic in a session: its schema, encoding and how many messages it holds."""

    name: str
    schema_name: str
    message_encoding: str
    count: int
    channel_ids: tuple[int, ...]
    fixed_size: bool


class TopicData:
    """All (or a window of) one topic's messages: field name → numpy array.

    Fields renamed since an older layout also answer to their old names
    (``/estimate``'s ``x1`` … ``x6``). ``data`` is the structured array, ``log_time`` the
    MCAP log times (int64 ns) and ``t`` the sample time (the ``t`` field when the schema
    has one, else log time relative to the session start).
    """

    def __init__(self, name: str, data: np.ndarray, log_time: np.ndarray, t: np.ndarray,
                 seq: np.ndarray | None = None):
        self.name = name
        self.data = data
        self.log_time = log_time
        self.t = t
        #: each message's position in the file (recording order: 0, 1, … for the first,
        #: second, … message recorded on the topic), whatever the log-time order
        self.seq = np.arange(len(data), dtype=np.int64) if seq is None else seq

    def columns(self) -> dict[str, np.ndarray]:
        """Column name → 1-D array: ``t`` (s), every field by name (a fixed array such as
        ``/can/frames``' ``data[8]`` split into ``data_0`` … ``data_7``) and ``log_time``
        (Unix ns): what pandas, polars and pyarrow take as a table."""
        cols: dict[str, np.ndarray] = {"t": np.asarray(self.t, dtype=np.float64)}
        for name in self.fields:
            if name == "t":
                continue
            a = np.asarray(self.data[name])
            if a.ndim == 2:
                for k in range(a.shape[1]):
                    cols[f"{name}_{k}"] = np.ascontiguousarray(a[:, k])
            else:
                cols[name] = np.ascontiguousarray(a)
        cols["log_time"] = np.asarray(self.log_time, dtype=np.int64)
        return cols

    def to_pandas(self) -> Any:
        """The topic as a ``pandas.DataFrame`` of :meth:`columns` (pandas imported here;
        it is not a dependency of pendhil)."""
        import pandas as pd

        return pd.DataFrame(self.columns())

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(self.data.dtype.names or ())

    def __getitem__(self, field: str) -> np.ndarray:
        if field == "t":
            return self.t
        try:
            return self.data[field]
        except (KeyError, ValueError):
            alias = LEGACY_FIELDS.get(self.name, {}).get(field)  # x1 … x6 of /estimate
            if alias is not None and alias in self.fields:
                return self.data[alias]
            raise MissingTopicError(f"topic {self.name} has no field {field!r} "
                                    f"(fields: {', '.join(self.fields)})") from None

    def __len__(self) -> int:
        return len(self.data)

    def __repr__(self) -> str:
        return f"TopicData({self.name}, {len(self)} messages, fields={self.fields})"


class Session:
    """A recorded session (see the module docstring). Build it with :func:`open_session`."""

    def __init__(self, sr: ScanResult, buf: bytes) -> None:
        self._sr = sr
        self._buf = buf
        self.path = sr.path
        self.complete = sr.complete
        self.problems = list(sr.problems)
        if not sr.complete:
            self.problems.insert(0, "incomplete file (no summary: the session did not close "
                                    "cleanly); read from its data section")
        self.metadata: dict[str, dict[str, str]] = {}
        for m in sr.metadata:
            self.metadata.setdefault(m.name, {}).update(m.metadata)
        self.attachments: dict[str, bytes] = {a.name: a.data for a in sr.attachments}
        self.attachment_media: dict[str, str] = {a.name: a.media_type for a in sr.attachments}
        counts: dict[int, int] = {}
        for info in sr.chunks:
            for ch, (lt, _o) in info.index.items():
                counts[ch] = counts.get(ch, 0) + len(lt)
        for ch, _lt, _off in sr.unchunked:
            counts[ch] = counts.get(ch, 0) + 1
        self.topics: dict[str, TopicInfo] = {}
        self._dtypes: dict[str, np.dtype | None] = {}
        for chan in sr.channels.values():
            schema = sr.schemas.get(chan.schema_id)
            sname = schema.name if schema else ""
            dt = None
            if schema is not None and schema.encoding == "ros2msg" and \
                    chan.message_encoding == "cdr":
                dt = ros2msg_dtype(schema.data.decode(errors="replace"))
                if dt is not None and chan.topic in LEGACY_FIELDS:
                    dt = renamed(dt, LEGACY_FIELDS[chan.topic])
            prev = self.topics.get(chan.topic)
            ids = (prev.channel_ids if prev else ()) + (chan.id,)
            n = (prev.count if prev else 0) + counts.get(chan.id, 0)
            self.topics[chan.topic] = TopicInfo(chan.topic, sname, chan.message_encoding, n,
                                                ids, dt is not None)
            self._dtypes[chan.topic] = dt
        self._cache: dict[str, TopicData] = {}
        sess = self.metadata.get("session", {})
        try:
            self.start_ns = int(sess["start_ns"])
        except (KeyError, ValueError):
            times = [c.start_time for c in sr.chunks] + [lt for _c, lt, _o in sr.unchunked]
            self.start_ns = min(times) if times else 0

    # ----------------------------------------------------------------- descriptive
    @property
    def scenario(self) -> str:
        return self.metadata.get("session", {}).get("scenario", "")

    @property
    def schema_version(self) -> int:
        """The layout version the file was written with (1 for files before the key)."""
        try:
            return int(self.metadata.get("session", {}).get("schema_version", "1"))
        except ValueError:
            return 1

    @property
    def status(self) -> str:
        """The end record's status, or "incomplete" when the session never closed."""
        return self.metadata.get("end", {}).get("status", "incomplete")

    @property
    def end(self) -> dict[str, Any]:
        """The end record, values parsed (status, counts, messages, dropped, last_t)."""
        return {k: self.meta("end", k) for k in self.metadata.get("end", {})}

    @property
    def duration(self) -> float:
        """Seconds of session time covered by messages (first to last log time)."""
        times = [(c.start_time, c.end_time) for c in self._sr.chunks if c.index]
        if not times:
            return 0.0
        return (max(e for _s, e in times) - min(s for s, _e in times)) / 1e9

    @property
    def damage(self) -> list[dict[str, Any]]:
        """The damaged chunks (CRC mismatch, no decompression), each as ``offset`` and
        ``length`` (bytes), ``why``, ``t0``/``t1`` (the session time it covered, s) and
        ``lost`` (messages per topic, empty when unknown). Empty for an intact file."""
        out = []
        for c in self._sr.damaged:
            lost: dict[str, int] = {}
            for ch, n in c.lost.items():
                chan = self._sr.channels.get(ch)
                name = chan.topic if chan else f"channel {ch}"
                lost[name] = lost.get(name, 0) + n
            out.append({"offset": c.offset, "length": c.length, "why": c.damaged,
                        "t0": (c.start_time - self.start_ns) / 1e9,
                        "t1": (c.end_time - self.start_ns) / 1e9, "lost": lost})
        return out

    @property
    def damaged(self) -> bool:
        """True if part of the file is unreadable (damaged chunks, or the data section CRC
        does not match)."""
        return bool(self._sr.damaged) or self._sr.data_crc_ok is False

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def meta(self, record: str, key: str, default: Any = None) -> Any:
        """A metadata value parsed as JSON when it is JSON, else the string itself."""
        raw = self.metadata.get(record, {}).get(key)
        if raw is None:
            return default
        try:
            return json.loads(raw)
        except ValueError:
            return raw

    def schema_text(self, topic: str) -> str:
        """The schema of ``topic`` as stored in the file ("" when it has none)."""
        info = self.topics.get(topic_name(topic))
        if info is None:
            return ""
        chan = self._sr.channels[info.channel_ids[0]]
        schema = self._sr.schemas.get(chan.schema_id)
        return schema.data.decode(errors="replace") if schema else ""

    def fields(self, topic: str) -> tuple[str, ...]:
        """The field names of ``topic``'s schema as stored in the file (also for a topic
        without messages); empty for a topic without a fixed-size numeric schema."""
        dt = self._dtypes.get(topic_name(topic))
        return tuple(dt.names or ()) if dt is not None else ()

    def has(self, topic: str) -> bool:
        """True if the session has at least one message on ``topic`` (name or key)."""
        info = self.topics.get(topic_name(topic))
        return info is not None and info.count > 0

    # ----------------------------------------------------------------- data
    def load(self, topics: list[str] | None = None) -> None:
        """Read every fixed-size topic in ``topics`` (default all) in one pass over chunks."""
        names = [topic_name(t) for t in (topics or list(self.topics))]
        want = [n for n in names if n not in self._cache and self._dtypes.get(n) is not None]
        if not want:
            return
        by_ch: dict[int, str] = {}
        for n in want:
            for ch in self.topics[n].channel_ids:
                by_ch[ch] = n
        parts: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {n: [] for n in want}
        for info in self._sr.chunks:
            chans = [ch for ch in info.index if ch in by_ch]
            if not chans:
                continue
            records = np.frombuffer(chunk_bytes(self._buf, info), dtype=np.uint8)
            for ch in chans:
                lt, offs = info.index[ch]
                name = by_ch[ch]
                parts[name].append((lt, self._gather(records, offs, name)))
        if self._sr.unchunked:
            filebuf = np.frombuffer(self._buf, dtype=np.uint8)
            for name in want:
                sel = [(lt, off) for ch, lt, off in self._sr.unchunked
                       if by_ch.get(ch) == name]
                if sel:
                    lt = np.array([s[0] for s in sel], dtype=np.uint64)
                    offs = np.array([s[1] for s in sel], dtype=np.int64)
                    parts[name].append((lt, self._gather(filebuf, offs, name)))
        for name in want:
            dt = self._dtypes[name]
            assert dt is not None
            if parts[name]:
                lt = np.concatenate([p[0] for p in parts[name]]).astype(np.int64)
                data = np.concatenate([p[1] for p in parts[name]])
            else:
                lt = np.zeros(0, dtype=np.int64)
                data = np.zeros(0, dtype=dt)
            order = np.argsort(lt, kind="stable")
            seq = None
            if len(order) and np.any(order != np.arange(len(order))):
                lt, data, seq = lt[order], data[order], order.astype(np.int64)
            if dt.names and "t" in dt.names and dt["t"] == np.dtype("<f8"):
                t = np.ascontiguousarray(data["t"])
            else:
                t = (lt - self.start_ns) / 1e9
            self._cache[name] = TopicData(name, data, lt, t, seq)

    def _gather(self, records: np.ndarray, offs: np.ndarray, name: str) -> np.ndarray:
        dt = self._dtypes[name]
        assert dt is not None
        size = dt.itemsize
        offs = np.asarray(offs, dtype=np.int64)
        if len(offs) == 0:
            return np.zeros(0, dtype=dt)
        if int(offs.max()) + MESSAGE_HEAD + 4 + size > len(records):
            raise CorruptLogError(f"{self.path}: messages of {name} run past their chunk")
        lens = records[(offs[:, None] + np.arange(1, 9)).reshape(-1)].view("<u8")
        if np.any(lens < MESSAGE_HEAD - 9 + 4 + size):
            raise CorruptLogError(f"{self.path}: messages of {name} are shorter than their "
                                  f"schema ({size} bytes after the CDR header)")
        enc = records[offs + MESSAGE_HEAD + 1]
        if np.any(enc != 1):
            raise CorruptLogError(f"{self.path}: {name} is not little-endian CDR")
        idx = (offs[:, None] + (MESSAGE_HEAD + 4)) + np.arange(size)
        out: np.ndarray = records[idx].reshape(-1).view(dt)
        return out

    def topic(self, topic: str, t0: float | None = None, t1: float | None = None) -> TopicData:
        """The messages of ``topic`` (name like "/plant/state" or Recorder key "plant"),
        optionally only those with sample time t0 ≤ t ≤ t1 (session clock, s).

        Raises :class:`MissingTopicError` naming the topics that exist when it has none.
        """
        name = topic_name(topic)
        info = self.topics.get(name)
        if info is None or info.count == 0:
            raise MissingTopicError(self._missing(name, info is None))
        if not info.fixed_size:
            raise LogError(f"{name} has no fixed-size cdr schema ({info.schema_name}, "
                           f"{info.message_encoding}): no array view")
        self.load([name])
        td = self._cache[name]
        if t0 is None and t1 is None:
            return td
        lo = -math.inf if t0 is None else t0
        hi = math.inf if t1 is None else t1
        sel = (td.t >= lo) & (td.t <= hi)
        return TopicData(name, td.data[sel], td.log_time[sel], td.t[sel], td.seq[sel])

    __getitem__ = topic

    def _missing(self, name: str, unknown: bool) -> str:
        """The error text for a topic that is not in the file or has no messages: the
        topics the session has (with their message counts and the Recorder keys that name
        them), and the closest names."""
        import difflib

        keys = {spec.topic: key for key, spec in TOPIC_BY_KEY.items()}
        have = ", ".join(f"{n} ({i.count}{', key ' + keys[n] if n in keys else ''})"
                         for n, i in self.topics.items())
        if not unknown:
            return (f"{self.path.name} has no messages on {name} (its topics: "
                    f"{have or 'none'})")
        names = list(self.topics) + list(keys.values())
        close = [n for n in self.topics if name.strip("/") and name.strip("/") in n]
        close += [n for n in difflib.get_close_matches(name, names, n=3) if n not in close]
        hint = f"; did you mean {' or '.join(close)}?" if close else ""
        return f"{self.path.name} has no topic {name!r}{hint} (its topics: {have or 'none'})"

    def events(self, t0: float | None = None, t1: float | None = None) -> list[dict[str, Any]]:
        """The ``foxglove.Log`` events: dicts with t (s), level (name), name, message,
        file and line (the source line that recorded it; "" and 0 when not known)."""
        info = self.topics.get(EVENTS_TOPIC)
        if info is None:
            return []
        out: list[dict[str, Any]] = []
        chans = set(info.channel_ids)
        for c in self._sr.chunks:
            hits = [ch for ch in c.index if ch in chans]
            if not hits:
                continue
            records = chunk_bytes(self._buf, c)
            for ch in hits:
                for lt, off in zip(*c.index[ch], strict=True):
                    off = int(off)
                    length = int.from_bytes(records[off + 1:off + 9], "little")
                    payload = records[off + MESSAGE_HEAD:off + 9 + length]
                    try:
                        m = json.loads(payload)
                    except ValueError:
                        continue
                    t = (int(lt) - self.start_ns) / 1e9
                    if (t0 is not None and t < t0) or (t1 is not None and t > t1):
                        continue
                    out.append({"t": t, "level": LOG_LEVEL_NAMES.get(m.get("level"),
                                                                      "unknown"),
                                "name": m.get("name", ""), "message": m.get("message", ""),
                                "file": m.get("file", ""), "line": m.get("line", 0)})
        out.sort(key=lambda e: e["t"])
        return out

    def __repr__(self) -> str:
        return (f"Session({self.path.name}, scenario={self.scenario!r}, status={self.status}, "
                f"{self.message_count} messages)")


def open_session(path: str | Path) -> Session:
    """Open a session file (``.mcap``, or a ``.mcap.part`` left by a crash).

    Raises :class:`~pendhil.log.errors.NotMcapError` for a file that is not MCAP; a
    truncated file opens with ``complete`` False and the cause in ``problems``.
    """
    p = Path(path)
    if not p.exists():
        raise LogError(f"no such session file: {p}")
    if p.is_dir():
        raise LogError(f"{p} is a directory, not a session file")
    sr, buf = scan(p)
    s = Session(sr, buf)
    log.debug("opened %s: %d bytes, %d chunks, %d messages, %s, status %s", p, len(buf),
              len(sr.chunks), s.message_count, "complete" if s.complete else "incomplete",
              s.status)
    return s


__all__ = ["Session", "TopicData", "TopicInfo", "open_session", "ros2msg_dtype",
           "TOPIC_BY_NAME"]
