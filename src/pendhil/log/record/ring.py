"""A lock-free multi-producer / single-consumer ring of fixed slots in shared memory.

This is how a record leaves the control thread: one ``struct.pack_into`` of the message
(its exact CDR body) into the next slot — no lock, no allocation, no system call, never
blocking in real time. The consumer (the MCAP writer, normally a separate *process*,
so it never holds the control process's GIL) polls the ring every 10 ms and takes all
complete slots at once with numpy.

Two kinds of fixed records
    *Topic records* (:meth:`Producer.writers_for`): one message of one topic, its CDR body
    in the payload. *Tick records* (:meth:`Producer.tick_writer`): everything one control
    tick produces — any of plant state, measurement, estimate, controller output,
    disturbance and loop timing at one sample time ``t`` — in ONE slot with ONE
    ``pack_into``; the consumer demultiplexes it into the same topics, byte for byte the
    messages the topic records would have given. That is the control loop's path: one
    call per tick instead of one per topic (the per-call overhead — the Python call, the
    ticket, the slot's cache lines — is paid once; see ``benchmarks/log_cost.py``).

Layout (little-endian)::

    [0:8)    u64 consumed   count of slots the consumer has released (written by it only)
    [8:16)   f8 persisted_t session time (s) of the newest record on disk (consumer)
    [16:24)  u64 persisted  count of slots whose records are all on disk (consumer)
    [24:32)  u64 waiting    nonzero while a producer waits for the writer (producer)
    [32:40)  u64 failed     the errno of the writer's write failure, 0 if none (consumer)
    [64: )   NSLOTS slots of SLOT (256) bytes:
             [0:4) u32 kind   1..len(TOPICS): topic index + 1; TICK; LONG; PART
             [4:8) u32 aux    TICK: bit k set = topic TOPICS[k] present;
                              LONG: number of parts; PART: ticket of its LONG (low 32 bits)
             [8:248)          payload: a topic's CDR body; a tick (f8 t at [8:16), then
                              each tick topic's body without its t at TICK_OFFSETS[k]);
                              or LONG/PART bytes
             [248:256) u64 seq = ticket + 1, written LAST (``pack_into`` writes the fields
                          in order), so a slot is complete when its seq equals ticket + 1

Tickets come from ``itertools.count`` (atomic under the GIL), so several threads may record
(the control thread and a CAN receive thread). Each producer fills its own slot; the
consumer releases slots in ticket order. x86-64 keeps stores in program order (TSO), which
this relies on; the consumer also only takes a slot whose seq matches exactly.

A full ring (the consumer seconds behind: dead or stalled) drops the record and counts it,
so a real-time control thread is never blocked; in virtual time (``wait``) the producer
waits for the consumer instead, so a co-simulation running faster than the writer loses
nothing. In virtual time the producer is also held back in *session time*: a record whose
``t`` lies more than ``max_lag`` (0.5 s) past the newest record on disk (``persisted_t``)
waits until the writer has written more (it sets ``waiting``, so the writer flushes at once
instead of on its schedule). A co-simulation runs many times faster than real time, so a
ring sized in slots would hold tens of seconds of session that a SIGKILL of the whole
process group loses; with the lag bound it loses at most ``max_lag`` of session time (the
writer cuts a chunk every 0.25 s of session, ``pendhil.log.record.writer``, so it rarely waits).

Long records (events, the close record) are a LONG slot followed by PART slots tagged
with the LONG's ticket; the consumer reassembles them.
"""

from __future__ import annotations

import itertools
import math
import struct
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..topics import TICK_TOPICS, TOPIC_BY_KEY, TOPICS, tick_layout

SLOT = 256
SLOT_SHIFT = 8
HEADER = 64
PAYLOAD = 240  # bytes [8:248) of a slot
SEQ_OFFSET = 248
DEFAULT_NSLOTS = 1 << 15  # 8 MiB: ~8 s of real-time HIL (4 slots/ms) for a stalled writer
#: in virtual time a record waits while it is more than this (s of session time) past the
#: newest record on disk: what a SIGKILL of producer and writer together can lose
MAX_LAG_S = 0.5
MARGIN = 256  # slots kept free so racing producers never overrun the consumer
#: slots per piece of :meth:`Producer.tick_rows` (64 ticks: what a crash of the bulk path
#: can leave half-written is as small as the per-tick path's records, in session time)
TICK_ROWS_PIECE = 64

KIND_TICK = 100
KIND_LONG = 200
KIND_PART = 201
KIND_NOP = 202  # a ticket handed out but never written (see Producer.repair)
LONG_EVENT = 1
LONG_CLOSE = 2

#: Topics a tick record can carry (``TopicSpec.tick`` set in :data:`pendhil.log.topics.TOPICS`;
#: not the CAN frames, which come several per tick), in the order of their regions in the
#: slot and of a tick writer's arguments.
RING_TICK_TOPICS: tuple[str, ...] = tuple(s.key for s in TICK_TOPICS)
#: Tick topics passed to a tick writer as ONE sequence argument (their fields after ``t``).
TICK_VECTORS: frozenset[str] = frozenset(s.key for s in TICK_TOPICS if s.tick == "vector")
#: Tick topics that carry their OWN sample time in the tick (first argument of their part):
#: a HIL measurement was sampled by the rig before the tick that reads it.
TICK_OWN_TIME: frozenset[str] = frozenset(s.key for s in TICK_TOPICS if s.tick == "own_time")
#: Byte offset in the slot of each tick topic's body (without ``t``), checked to fit one
#: slot when the table is imported (the error names the topic that does not).
TICK_OFFSETS: dict[str, int] = tick_layout(TICK_TOPICS, PAYLOAD)

U64 = struct.Struct("<Q")
PERSISTED = struct.Struct("<dQ")  # persisted_t, persisted at [8:24)
PERSISTED_OFFSET = 8
WAITING_OFFSET = 24
FAILED_OFFSET = 32
_LONG_HEAD = struct.Struct("<II" + "II" + f"{PAYLOAD - 8}x" + "Q")  # kind aux | sub len | seq
_PART = struct.Struct("<II" + f"{PAYLOAD}s" + "Q")
_NOP = struct.Struct("<II" + f"{PAYLOAD}x" + "Q")


def ring_size(nslots: int) -> int:
    """Bytes of shared memory a ring of ``nslots`` slots needs."""
    if nslots & (nslots - 1) or nslots < 1024:
        raise ValueError("nslots must be a power of two ≥ 1024")
    return HEADER + nslots * SLOT


class Producer:
    """The writing end: builds one fast closure per topic (see :meth:`writers_for`)."""

    def __init__(self, buf: Any, nslots: int, *, wait: bool = False,
                 alive: Callable[[], bool] | None = None, max_wait: float = 30.0,
                 max_lag: float = MAX_LAG_S,
                 on_writer_failed: Callable[[int], None] | None = None) -> None:
        self.buf = buf
        self.nslots = nslots
        self.mask = nslots - 1
        self.tickets = itertools.count()
        #: [approximate next ticket, limit (consumed + nslots − MARGIN), dropped,
        #:  session-time limit (s; wait mode: newest t on disk + max_lag)]
        self.state: list[Any] = [0, nslots - MARGIN, 0, -math.inf if wait else math.inf]
        self.wait = wait
        self.alive = alive
        self.max_wait = max_wait
        self.max_lag = max_lag
        #: called (wait mode) with the errno when the writer reports a write failure;
        #: meant to raise, so a co-simulation stops instead of running on unrecorded
        self.on_writer_failed = on_writer_failed
        self._dtypes: dict[tuple[str, ...], tuple[np.dtype[np.void], int]] = {}

    def _refresh(self, t: float | None) -> bool:
        """Re-read the consumer's counts into the limits; True if a record at ``t`` (None:
        no session-time bound) fits in one free slot."""
        st = self.state
        st[1] = U64.unpack_from(self.buf, 0)[0] + self.nslots - MARGIN
        if self.wait:
            failed = U64.unpack_from(self.buf, FAILED_OFFSET)[0]
            if failed and self.on_writer_failed is not None:
                self.on_writer_failed(int(failed))
            pt, persisted = PERSISTED.unpack_from(self.buf, PERSISTED_OFFSET)
            # all recorded so far is on disk: nothing to lose but what comes now, so the
            # bound starts at this record (a jump in session time is no loss)
            base = max(pt, t) if persisted >= st[0] and t is not None else pt
            st[3] = base + self.max_lag
        return t is None or not t > st[3]

    def room(self, n: int = 1, t: float | None = None) -> bool:
        """Refresh the limits from the consumer's counts; True if ``n`` slots are free (and,
        in wait mode, a record at session time ``t`` is within ``max_lag`` of the disk).

        With ``wait`` (virtual time: no deadline to miss, nothing may be lost) the caller
        sleeps until the consumer frees room and has written enough to disk, unless the
        consumer is dead (``alive()`` False) or ``max_wait`` s pass; then the record is
        dropped. Without ``wait`` only free slots count and it never sleeps.
        """
        st = self.state
        if self.buf is None:  # closed
            st[1] = -1
            return False
        in_time = self._refresh(t)
        if st[0] + n <= st[1] and in_time:
            return True
        if not self.wait:
            return bool(st[0] + n <= st[1])
        deadline = time.monotonic() + self.max_wait
        U64.pack_into(self.buf, WAITING_OFFSET, 1)  # the writer flushes now
        try:
            while time.monotonic() < deadline and (self.alive is None or self.alive()):
                time.sleep(0.0002)
                if self.buf is None:
                    return False
                if self._refresh(t) and st[0] + n <= st[1]:
                    return True
        finally:
            if self.buf is not None:
                U64.pack_into(self.buf, WAITING_OFFSET, 0)
        return False

    def _full_test(self) -> str:
        """The generated closures' test for "drop this record" (``t`` its session time):
        in wait mode also a ``t`` too far past the disk; without, only a full ring (the
        real-time path: one comparison)."""
        if self.wait:
            return "(st[0] >= st[1] or t > st[3]) and not room(1, t)"
        return "st[0] >= st[1] and not room()"

    def writers_for(self, specs: Sequence[tuple[int, str | None, str | None]]
                    ) -> list[Callable[..., None]]:
        """Per ``(index, params, values)``: a function with signature ``(params)`` that
        records topic ``TOPICS[index]``, all generated with one ``compile`` (half the
        time of one each).

        ``params`` is the parameter list (default: the topic's field names) and ``values``
        the expression list packed into the CDR body, in field order (default: the same
        names). Each function is generated with exact arity (no ``*args`` tuple): its cost
        is one comparison, one ticket and one ``pack_into``. A record that finds the ring
        full is dropped and counted in ``state[2]``.
        """
        env: dict[str, Any] = {
            "buf": self.buf, "mask": self.mask, "tickets": self.tickets,
            "st": self.state, "room": self.room, "next": next, "len": len, "bytes": bytes,
        }
        src, docs = [], []
        for j, (index, params, values) in enumerate(specs):
            spec = TOPICS[index]
            names = ", ".join(n for n, _ in spec.fields)
            params = params or names
            values = values or names
            pad = PAYLOAD - spec.size
            env[f"pack{j}"] = struct.Struct("<II" + spec.struct_fmt + f"{pad}x" + "Q").pack_into
            src.append(
                f"def record{j}({params}):\n"
                f"    if {self._full_test()}:\n"
                f"        st[2] += 1\n"
                f"        return\n"
                f"    i = next(tickets)\n"
                f"    st[0] = i + 1\n"
                f"    pack{j}(buf, {HEADER} + ((i & mask) << {SLOT_SHIFT}), {index + 1}, 0, "
                f"{values}, i + 1)\n")
            docs.append(f"Record one {spec.schema_name} message ({params}).")
        keys = "+".join(TOPICS[index].key for index, _p, _v in specs)
        exec(compile("".join(src), f"<pendhil.log.record.ring:{keys}>", "exec"), env)
        for j, doc in enumerate(docs):
            env[f"record{j}"].__doc__ = doc
        return [env[f"record{j}"] for j in range(len(docs))]

    def tick_writer(self, keys: tuple[str, ...]) -> Callable[..., None]:
        """A function recording the topics ``keys`` of one tick into ONE slot.

        ``keys`` is a non-empty subset of :data:`RING_TICK_TOPICS` (any order; the function
        takes them in :data:`RING_TICK_TOPICS` order). Signature: ``(t, <part>, <part>, …)`` where
        the plant state and the estimate are each ONE sequence of their fields after ``t``
        (9 and 6 floats: the FMU output tuple, the estimator's list) and every other topic
        contributes its fields one by one (measurement: t_sample, x, theta, F, valid — its
        own sample time first, see :data:`TICK_OWN_TIME`; controller: u_req, u_applied, w,
        flags; disturbance: F_dist, tau_dist; timing: lateness, cycle, latency, overrun).
        Every other message gets the tick time ``t``. Cost: one comparison, one ticket, one
        ``pack_into``; a full ring drops and counts.
        """
        unknown = [k for k in keys if k not in TICK_OFFSETS]
        if unknown or not keys:
            raise ValueError(f"tick topics must be a non-empty subset of {RING_TICK_TOPICS}, "
                             f"not {keys!r}")
        chosen = [k for k in RING_TICK_TOPICS if k in keys]
        fmt, params, values = ["<II", "d"], ["t"], ["t"]
        at, mask = 16, 0
        for key in chosen:
            spec = TOPIC_BY_KEY[key]
            off = TICK_OFFSETS[key]
            if off > at:
                fmt.append(f"{off - at}x")
            own = key in TICK_OWN_TIME
            # every tick topic starts with its float64 t: dropped unless it is its own
            fmt.append(spec.struct_fmt if own else spec.struct_fmt[1:])
            at = off + spec.size - (0 if own else 8)
            mask |= 1 << TOPICS.index(spec)
            names = [n for n, _ in spec.fields[0 if own else 1:]]
            if key in TICK_VECTORS:
                params.append(key)
                values.extend(f"{key}[{j}]" for j in range(len(names)))
            else:
                fields = [f"{key}_{n}" for n in names]
                params.extend(fields)
                values.extend(fields)
        fmt.append(f"{SEQ_OFFSET - at}x" + "Q")
        env = {
            "pack": struct.Struct("".join(fmt)).pack_into,
            "buf": self.buf, "mask": self.mask, "tickets": self.tickets,
            "st": self.state, "room": self.room, "next": next,
        }
        src = (
            f"def record_tick({', '.join(params)}):\n"
            f"    if {self._full_test()}:\n"
            f"        st[2] += 1\n"
            f"        return\n"
            f"    i = next(tickets)\n"
            f"    st[0] = i + 1\n"
            f"    pack(buf, {HEADER} + ((i & mask) << {SLOT_SHIFT}), {KIND_TICK}, {mask}, "
            f"{', '.join(values)}, i + 1)\n"
        )
        exec(compile(src, f"<pendhil.log.record.ring:tick:{'+'.join(chosen)}>", "exec"), env)
        fn: Callable[..., None] = env["record_tick"]
        fn.__doc__ = f"Record one tick of {', '.join(chosen)} ({', '.join(params)})."
        return fn

    def tick_rows(self, keys: tuple[str, ...], t: np.ndarray,
                  parts: Mapping[str, Sequence[np.ndarray]]) -> None:
        """Record ``len(t)`` ticks of the topics ``keys`` at once: the slots
        :meth:`tick_writer` would pack for the same values, byte for byte, built with numpy.

        ``parts[key]`` holds the topic's values after ``t`` (its own sample time first for
        ``own_time`` topics) as columns of ``len(t)`` rows, in field order; a 2-D column
        ``(n, k)`` stands for ``k`` consecutive fields (the plant's output block). Numbers
        are converted as ``struct`` converts them (float64, uint32, bool = nonzero).
        Written in pieces (:meth:`put_slots`) of ≤ :data:`TICK_ROWS_PIECE` slots and
        ≤ ``max_lag`` / 2 of session time, each one checked for room like one record
        (wait mode waits; otherwise a full ring drops the piece and counts it); each
        slot's seq is written after all its other bytes.
        """
        n = len(t)
        if n == 0:
            return
        dtype, mask = self._dtypes.get(keys) or self._dtypes.setdefault(
            keys, self._tick_dtype(keys))
        rows = np.zeros(n, dtype=dtype)
        rows["kind"] = KIND_TICK
        rows["aux"] = mask
        rows["t"] = t
        for key in RING_TICK_TOPICS:
            if key not in keys:
                continue
            spec = TOPIC_BY_KEY[key]
            names = [nm for nm, _ in spec.fields[0 if key in TICK_OWN_TIME else 1:]]
            j = 0
            for col in parts[key]:
                block = col.reshape(n, -1)
                for c in range(block.shape[1]):
                    rows[f"{key}.{names[j]}"] = block[:, c]
                    j += 1
            if j != len(names):
                raise ValueError(f"{key}: {j} values per tick, not its {len(names)} fields")
        raw = rows.view(np.uint8).reshape(n, SLOT)
        tt = np.asarray(t, dtype=np.float64)
        a = 0
        while a < n:
            b = min(n, a + TICK_ROWS_PIECE)
            # a piece spans at most half the session-time bound (else it could never fit)
            b = a + max(1, int(np.searchsorted(tt[a:b], tt[a] + self.max_lag / 2,
                                               side="right")))
            self.put_slots(raw[a:b], float(tt[b - 1]))
            a = b

    def put_slots(self, slots: np.ndarray, t: float) -> bool:
        """Write complete slots ``(k, SLOT)`` uint8 (their seq bytes are filled in here)
        whose newest session time is ``t``, checked for room like one record; False if
        they were dropped (and counted)."""
        k = len(slots)
        st = self.state
        if self.wait:
            full = (st[0] + k > st[1] or t > st[3]) and not self.room(k, t)
        else:
            full = st[0] + k > st[1] and not self.room(k)
        if full:
            st[2] += k
            return False
        tickets = np.fromiter((next(self.tickets) for _ in range(k)), np.uint64, k)
        st[0] = int(tickets[-1]) + 1
        piece = slots.copy()
        piece[:, SEQ_OFFSET:] = (tickets + np.uint64(1)).view(np.uint8).reshape(k, 8)
        ring = np.frombuffer(self.buf, dtype=np.uint8, count=self.nslots * SLOT,
                             offset=HEADER).reshape(self.nslots, SLOT)
        idx = (tickets & np.uint64(self.mask)).astype(np.intp)
        ring[idx, :SEQ_OFFSET] = piece[:, :SEQ_OFFSET]
        ring[idx, SEQ_OFFSET:] = piece[:, SEQ_OFFSET:]  # complete: seq last
        del ring
        return True

    def _tick_dtype(self, keys: tuple[str, ...]) -> tuple[np.dtype[np.void], int]:
        """The numpy layout of a tick slot of ``keys`` (what :meth:`tick_writer` packs)
        and its topic mask."""
        unknown = [k for k in keys if k not in TICK_OFFSETS]
        if unknown or not keys:
            raise ValueError(f"tick topics must be a non-empty subset of {RING_TICK_TOPICS}, "
                             f"not {keys!r}")
        names, offsets = ["kind", "aux", "t"], [0, 4, 8]
        formats: list[Any] = ["<u4", "<u4", "<f8"]
        mask = 0
        for key in RING_TICK_TOPICS:
            if key not in keys:
                continue
            spec = TOPIC_BY_KEY[key]
            mask |= 1 << TOPICS.index(spec)
            off = TICK_OFFSETS[key]
            body = spec.dtype
            fields = body.fields
            assert fields is not None and body.names is not None
            for nm in body.names[0 if key in TICK_OWN_TIME else 1:]:
                ftype, foff = fields[nm][0], int(fields[nm][1])
                names.append(f"{key}.{nm}")
                formats.append(ftype)
                offsets.append(off + foff - (0 if key in TICK_OWN_TIME else 8))
        names.append("seq")
        formats.append("<u8")
        offsets.append(SEQ_OFFSET)
        return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                         "itemsize": SLOT}), mask

    def repair(self, grace: float = 0.05) -> int:
        """Fill the slots of tickets handed out but never written with no-op records, so
        the consumer can pass them; returns how many were filled.

        An exception raised by a signal handler (Ctrl-C, SIGTERM) between a record's
        ``next(tickets)`` and its ``pack_into`` leaves such a hole, and the consumer, which
        takes slots in ticket order, would wait at it forever (the close record behind it
        never read). Called once recording has stopped, before the close record; a slot
        another thread is writing right now gets ``grace`` s to complete first.
        """
        if self.buf is None:
            return 0
        end = next(self.tickets)  # every ticket below this one was handed out
        self.state[0] = end + 1

        def holes(tickets: list[int]) -> list[int]:
            return [i for i in tickets
                    if U64.unpack_from(self.buf, HEADER + ((i & self.mask) << SLOT_SHIFT)
                                        + SEQ_OFFSET)[0] != i + 1]

        todo = holes(list(range(U64.unpack_from(self.buf, 0)[0], end)))
        if todo:
            time.sleep(grace)
            todo = holes(todo)
        for i in [*todo, end]:
            _NOP.pack_into(self.buf, HEADER + ((i & self.mask) << SLOT_SHIFT), KIND_NOP, 0,
                           i + 1)
        return len(todo)

    def long(self, sub: int, data: bytes) -> bool:
        """Record a variable-size blob (an event, the close record); False if dropped."""
        nparts = -(-len(data) // PAYLOAD) if data else 0
        st = self.state
        if st[0] + nparts + 1 >= st[1] and not self.room(nparts + 1):
            st[2] += 1
            return False
        h = next(self.tickets)
        st[0] = h + 1
        # the head goes first (ticket order), its parts after it, tagged with its ticket
        _LONG_HEAD.pack_into(self.buf, HEADER + ((h & self.mask) << SLOT_SHIFT),
                             KIND_LONG, nparts, sub, len(data), h + 1)
        for k in range(nparts):
            i = next(self.tickets)
            st[0] = i + 1
            _PART.pack_into(self.buf, HEADER + ((i & self.mask) << SLOT_SHIFT),
                            KIND_PART, h & 0xFFFFFFFF, data[k * PAYLOAD:(k + 1) * PAYLOAD],
                            i + 1)
        return True
