"""Tick rows → MCAP message records, built in place: the inline writer's bulk path.

:meth:`Recorder.tick_rows <pendhil.log.Recorder.tick_rows>` (the native co-simulation
loop) hands over its ticks as columns. A :class:`TickBlock` holds, per tick topic, one
preallocated numpy record array laid out as whole MCAP message records (opcode, length,
channel, sequence 0, log time, publish time = log time, the CDR header, the fields): the
constant bytes are written once, and each call fills only its rows' times and values,
one array operation per column, straight into the chunk's buffer — no payload matrix, no
ring slot and no per-message Python in between. The messages are byte for byte those the
writer builds for the ring's tick records of the same values
(:func:`~pendhil.log.record.batch.topic_payloads` then
:func:`~pendhil.log.mcap.records.message_records`; ``tests/log/test_inline_writer.py``).

The rows filled since the chunk's records were last taken (:meth:`TickBlock.seal`) are
added to the open chunk as one record block per topic (its message index entries with
it), before any other record that goes into the chunk, so each topic's messages keep
their recording order; :meth:`TickBlock.reset` starts over once the chunk is written. A
block holds at most ``CHUNK_BYTES`` of records (:attr:`TickBlock.capacity` ticks).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping, Sequence
from functools import cache
from typing import Any

import numpy as np

from ..mcap.records import MESSAGE_HEAD, OP_MESSAGE
from ..topics import CDR_HEADER, RECORDED, TOPIC_BY_KEY
from .ring import RING_TICK_TOPICS, TICK_OFFSETS, TICK_OWN_TIME

#: byte offset of the log time in a message record (publish time follows at + 8)
_LOG_TIME_AT = 15


def log_times(start_ns: int, t: np.ndarray) -> np.ndarray:
    """MCAP log times (uint64 ns) of sample times ``t`` (s): ``start_ns + round(t·1e9)``
    (half to even); a NaN/inf sample time keeps its message at the session start, none
    before 0."""
    return _times(start_ns, t)[0]


def _times(start_ns: int, t: np.ndarray) -> tuple[np.ndarray, float]:
    """:func:`log_times` of ``t`` (not empty) and its newest finite value (−inf if none)."""
    lo, hi = float(t.min()), float(t.max())
    plain = -9e9 < lo and hi < 9e9  # finite, and in ns within int64
    ns = np.multiply(t, 1e9)
    np.rint(ns, out=ns)
    if not plain:
        ns[~np.isfinite(ns)] = 0.0
        np.clip(ns, -9e18, 9e18, out=ns)
        hi = float(np.max(t, initial=-np.inf, where=np.isfinite(t)))
    out = ns.astype(np.int64)
    out += start_ns
    if not (plain and lo * 1e9 + start_ns > 1e9):  # else none can be before 0
        np.maximum(out, 0, out=out)
    ns_u64: np.ndarray = out.view(np.uint64)
    return ns_u64, hi


def check_tick_keys(keys: Sequence[str]) -> None:
    """ValueError unless ``keys`` is a non-empty subset of the tick topics."""
    unknown = [k for k in keys if k not in TICK_OFFSETS]
    if unknown or not keys:
        raise ValueError(f"tick topics must be a non-empty subset of {RING_TICK_TOPICS}, "
                         f"not {tuple(keys)!r}")


@cache
def record_layout(key: str) -> tuple[int, int, bytes, tuple[tuple[str, np.dtype[Any], int], ...]]:
    """Tick topic ``key``'s message record: its topic index, its size, its constant bytes
    (the 31-byte message head with log times 0, the CDR header, zero fields) and its
    fields (name, numpy dtype, byte offset in the record; ``t`` first)."""
    spec = TOPIC_BY_KEY[key]
    k = RECORDED.index(spec)
    body = spec.dtype
    assert body.names is not None and body.fields is not None
    at = MESSAGE_HEAD + len(CDR_HEADER)
    size = at + body.itemsize
    head = struct.pack("<BQHIQQ", OP_MESSAGE, size - 9, k + 1, 0, 0, 0)
    fields = tuple((n, body.fields[n][0], at + int(body.fields[n][1])) for n in body.names)
    return k, size, head + CDR_HEADER + bytes(body.itemsize), fields


class _Topic:
    """One tick topic's records in a block and views of their fields."""

    def __init__(self, key: str, capacity: int) -> None:
        k, size, template, fields = record_layout(key)
        self.key = key
        self.channel = k + 1
        self.own = key in TICK_OWN_TIME  # its first column is its own sample time
        self.raw = np.empty((capacity, size), dtype=np.uint8)
        self.raw[:] = np.frombuffer(template, dtype=np.uint8)

        def view(j: int, width: int = 0) -> np.ndarray:
            _name, dtype, off = fields[j]
            if not width:
                return np.ndarray((capacity,), dtype=dtype, buffer=self.raw, offset=off,
                                  strides=(size,))
            return np.ndarray((capacity, width), dtype=dtype, buffer=self.raw, offset=off,
                              strides=(size, dtype.itemsize))

        self._view = view
        self.fields = fields
        self.t = view(0)
        #: log time and publish time: (capacity, 2) uint64
        self.times = np.ndarray((capacity, 2), dtype="<u8", buffer=self.raw,
                                offset=_LOG_TIME_AT, strides=(size, 8))
        #: the field views (first field, width → view), made as columns ask for them
        self._views: dict[tuple[int, int], np.ndarray] = {}

    def field_view(self, j: int, width: int) -> np.ndarray | None:
        """A view of fields ``j … j+width−1`` (width 0: field ``j`` alone, 1-D) when they
        are one dtype and packed one after the other; None if not."""
        got = self._views.get((j, width))
        if got is None:
            if width:
                run = self.fields[j:j + width]
                if len(run) < width or len({f[1] for f in run}) > 1 or any(
                        f[2] != run[0][2] + i * run[0][1].itemsize for i, f in enumerate(run)):
                    return None
            got = self._views[(j, width)] = self._view(j, width)
        return got


class TickBlock:
    """The open chunk's messages of one set of tick topics (see the module docstring)."""

    def __init__(self, keys: Sequence[str], start_ns: int, capacity_bytes: int,
                 times: bool = True) -> None:
        """Record arrays for the tick topics ``keys`` (ValueError for others), holding at
        most ``capacity_bytes`` of records (at least one tick). ``times`` False: the log
        times are left to the chunk writer thread, which sets them from ``t``
        (:mod:`pendhil.log.record.chunkthread`), and :meth:`seal` does not."""
        check_tick_keys(keys)
        self.keys = tuple(keys)
        self.start_ns = start_ns
        self.times = times
        chosen = [k for k in RING_TICK_TOPICS if k in keys]
        #: bytes of records per tick
        self.tick_bytes = sum(record_layout(k)[1] for k in chosen)
        #: ticks the block holds
        self.capacity = max(1, capacity_bytes // self.tick_bytes)
        self.topics = [_Topic(key, self.capacity) for key in chosen]
        #: a topic whose t is the tick's (None: all have their own)
        self._tick_t = next((tp.t for tp in self.topics if not tp.own), None)
        self.rows = 0  # ticks filled
        self.sealed = 0  # ticks already handed to the chunk (:meth:`seal`)

    @property
    def pending_bytes(self) -> int:
        """Bytes of records filled and not yet handed to the chunk."""
        return (self.rows - self.sealed) * self.tick_bytes

    def fill(self, t: np.ndarray, parts: Mapping[str, Sequence[Any]], a: int, b: int
             ) -> None:
        """Ticks ``a … b−1`` of ``t`` and the columns ``parts`` (as
        :meth:`Recorder.tick_rows <pendhil.log.Recorder.tick_rows>` takes them: per topic
        its values after ``t`` in field order, a 2-D column standing for that many
        fields) into the next rows. Numbers are converted as the ring's ``struct``
        converts them (float64, uint32, bool = nonzero). ValueError for a topic given
        another number of values than its fields or a column of another length than
        ``t``; the rows count only once all are filled (an exception half-way leaves
        nothing). Their log times are set by :meth:`seal`."""
        n = b - a
        r0, r1 = self.rows, self.rows + n
        if r1 > self.capacity:
            raise ValueError(f"{n} ticks do not fit the block's {self.capacity - r0}")
        for tp in self.topics:
            j = 0
            if not tp.own:
                tp.t[r0:r1] = t[a:b]
                j = 1
            for col in parts[tp.key]:
                arr = np.asarray(col)
                if len(arr) != len(t):
                    raise ValueError(f"{tp.key}: a column of {len(arr)} rows, not "
                                     f"{len(t)}")
                arr = arr[a:b]
                if arr.ndim != 1:
                    arr = arr.reshape(n, -1)
                w = 0 if arr.ndim == 1 else arr.shape[1]
                view = tp.field_view(j, w) if j + max(w, 1) <= len(tp.fields) else None
                if view is not None:
                    view[r0:r1] = arr
                elif j + max(w, 1) <= len(tp.fields):
                    for c in range(w):
                        tp.field_view(j + c, 0)[r0:r1] = arr[:, c]  # type: ignore[index]
                j += max(w, 1)
            if j != len(tp.fields):
                skip = 0 if tp.own else 1
                raise ValueError(f"{tp.key}: {j - skip} values per tick, not its "
                                 f"{len(tp.fields) - skip} fields")
        self.rows = r1

    def seal(self) -> tuple[list[tuple[int, np.ndarray, memoryview, int]], float]:
        """The rows filled since the last call, their log times set: per topic (channel,
        log times, the records' bytes — a view of the block, valid until :meth:`reset` —,
        record size); and their newest finite sample time (−inf if none)."""
        s, r = self.sealed, self.rows
        self.sealed = r
        if r == s:
            return [], -np.inf
        if not self.times:  # (the "log times": their sample times, as many)
            return self._seal_untimed(s, r)
        lt, newest = (None, -np.inf) if self._tick_t is None else \
            _times(self.start_ns, self._tick_t[s:r])
        out = []
        for tp in self.topics:
            mine = lt
            if tp.own or mine is None:  # its own sample time: its own log time
                mine, own_newest = _times(self.start_ns, tp.t[s:r])
                newest = max(newest, own_newest)
            tp.times[s:r] = mine[:, None]
            out.append((tp.channel, mine, tp.raw[s:r].data.cast("B"), tp.raw.shape[1]))
        return out, newest

    def _seal_untimed(self, s: int, r: int
                      ) -> tuple[list[tuple[int, np.ndarray, memoryview, int]], float]:
        """:meth:`seal` without log times: per topic its sample times stand for them."""
        out, newest = [], -np.inf
        for tp in self.topics:
            t = tp.t[s:r]
            if tp.own or tp.t is self._tick_t:
                hi = float(t.max())
                if not -np.inf < hi < np.inf:
                    hi = float(np.max(t, initial=-np.inf, where=np.isfinite(t)))
                newest = max(newest, hi)
            out.append((tp.channel, t, tp.raw[s:r].data.cast("B"), tp.raw.shape[1]))
        return out, newest

    def reset(self) -> None:
        """Start over (the chunk holding the sealed rows is written or dropped)."""
        self.rows = self.sealed = 0

