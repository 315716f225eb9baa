"""A lock-free multi-producer / single-consumer ring of fixed slots in shared memory.

This is how a record leaves the control thread: one ``struct.pack_into`` of the message
(its exact CDR body) into the next slot — ~0.5 µs in a hot loop, ~1.1–1.4 µs (p50) right
after a 1 ms sleep when the caches are cold — no lock, no allocation, no system call,
never blocking in real time. The consumer (the MCAP writer, normally a separate *process*,
so it never holds the control process's GIL) polls the ring every 10 ms and takes all
complete slots at once with numpy.

Layout (little-endian)::

    [0:8)    u64 consumed   count of slots the consumer has released (written by it only)
    [64: )   NSLOTS slots of SLOT bytes:
             [0:4) u32 kind   1..len(TOPICS): topic index + 1; LONG; PART
             [4:8) u32 aux    LONG: number of parts; PART: ticket of its LONG (low 32 bits)
             [8:120)          payload: a topic's CDR body, or LONG/PART bytes
             [120:128) u64 seq = ticket + 1, written LAST (``pack_into`` writes the fields
                          in order), so a slot is complete when its seq equals ticket + 1

Tickets come from ``itertools.count`` (atomic under the GIL), so several threads may record
(the control thread and a CAN receive thread). Each producer fills its own slot; the
consumer releases slots in ticket order. x86-64 keeps stores in program order (TSO), which
this relies on; the consumer also only takes a slot whose seq matches exactly.

A full ring (the consumer ~8 s of 1 kHz data behind: dead or stalled) drops the record and
counts it, so a real-time control thread is never blocked; in virtual time (``wait``) the
producer waits for the consumer instead, so a co-simulation running faster than the writer
loses nothing. Long records (events, the close record) are a LONG slot followed by PART
slots tagged with the LONG's ticket; the consumer reassembles them.
"""

from __future__ import annotations

import itertools
import struct
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from .schemas import TOPICS

SLOT = 128
SLOT_SHIFT = 7
HEADER = 64
PAYLOAD = 112  # bytes [8:120) of a slot
SEQ_OFFSET = 120
DEFAULT_NSLOTS = 1 << 16  # 8 MiB, ~8 s of 8 topics at 1 kHz
MARGIN = 256  # slots kept free so racing producers never overrun the consumer

KIND_LONG = 200
KIND_PART = 201
LONG_EVENT = 1
LONG_CLOSE = 2

_U64 = struct.Struct("<Q")
_LONG_HEAD = struct.Struct("<II" + "II" + f"{PAYLOAD - 8}x" + "Q")  # kind aux | sub len | seq
_PART = struct.Struct("<II" + f"{PAYLOAD}s" + "Q")


def ring_size(nslots: int) -> int:
    """Bytes of shared memory a ring of ``nslots`` slots needs."""
    if nslots & (nslots - 1) or nslots < 1024:
        raise ValueError("nslots must be a power of two ≥ 1024")
    return HEADER + nslots * SLOT


class Producer:
    """The writing end: builds one fast closure per topic (see :meth:`writer_for`)."""

    def __init__(self, buf: Any, nslots: int, *, wait: bool = False,
                 alive: Callable[[], bool] | None = None, max_wait: float = 30.0) -> None:
        self.buf = buf
        self.nslots = nslots
        self.mask = nslots - 1
        self.tickets = itertools.count()
        #: [approximate next ticket, limit (consumed + nslots − MARGIN), dropped]
        self.state = [0, nslots - MARGIN, 0]
        self.wait = wait
        self.alive = alive
        self.max_wait = max_wait

    def room(self, n: int = 1) -> bool:
        """Refresh the limit from the consumer's count; True if ``n`` slots are free.

        With ``wait`` (virtual time: no deadline to miss, nothing may be lost) a full ring
        makes the caller sleep until the consumer frees room, unless the consumer is dead
        (``alive()`` False) or ``max_wait`` s pass; then the record is dropped.
        """
        st = self.state
        if self.buf is None:  # closed
            st[1] = -1
            return False
        st[1] = _U64.unpack_from(self.buf, 0)[0] + self.nslots - MARGIN
        if st[0] + n <= st[1] or not self.wait:
            return st[0] + n <= st[1]
        deadline = time.monotonic() + self.max_wait
        while time.monotonic() < deadline and (self.alive is None or self.alive()):
            time.sleep(0.0005)
            if self.buf is None:
                return False
            st[1] = _U64.unpack_from(self.buf, 0)[0] + self.nslots - MARGIN
            if st[0] + n <= st[1]:
                return True
        return False

    def writer_for(self, index: int, params: str | None = None,
                   values: str | None = None) -> Callable[..., None]:
        """A function with signature ``(params)`` that records topic ``TOPICS[index]``.

        ``params`` is the parameter list (default: the topic's field names) and ``values``
        the expression list packed into the CDR body, in field order (default: the same
        names). The function is generated with exact arity (no ``*args`` tuple): its cost is
        one comparison, one ticket and one ``pack_into``. A record that finds the ring full
        is dropped and counted in ``state[2]``.
        """
        spec = TOPICS[index]
        names = ", ".join(n for n, _ in spec.fields)
        params = params or names
        values = values or names
        pad = PAYLOAD - spec.size
        env = {
            "pack": struct.Struct("<II" + spec.struct_fmt + f"{pad}x" + "Q").pack_into,
            "buf": self.buf, "mask": self.mask, "tickets": self.tickets,
            "st": self.state, "room": self.room, "next": next, "len": len, "bytes": bytes,
        }
        src = (
            f"def record({params}):\n"
            f"    if st[0] >= st[1] and not room():\n"
            f"        st[2] += 1\n"
            f"        return\n"
            f"    i = next(tickets)\n"
            f"    st[0] = i + 1\n"
            f"    pack(buf, {HEADER} + ((i & mask) << {SLOT_SHIFT}), {index + 1}, 0, "
            f"{values}, i + 1)\n"
        )
        exec(compile(src, f"<pendhil.log.ring:{spec.key}>", "exec"), env)
        fn: Callable[..., None] = env["record"]
        fn.__doc__ = f"Record one {spec.schema_name} message ({params})."
        return fn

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


class Consumer:
    """The reading end: hands complete records to callbacks in ticket order, in batches.

    ``on_batch(kinds, rows)`` gets the fixed-topic records of one drain: ``kinds`` (topic
    index per record) and ``rows`` (their slots, an (n, SLOT) uint8 copy) — numpy all the
    way, so the writer can build the MCAP message records in bulk. ``on_long(sub, data)``
    gets each reassembled long record.
    """

    def __init__(self, buf: Any, nslots: int,
                 on_batch: Callable[[np.ndarray, np.ndarray], None],
                 on_long: Callable[[int, bytes], None]) -> None:
        self.buf = buf
        self.nslots = nslots
        self.mask = nslots - 1
        self.next = _U64.unpack_from(buf, 0)[0]
        self.on_batch = on_batch
        self.on_long = on_long
        self._pending: dict[int, list[Any]] = {}
        self._slots = np.ndarray((nslots, SLOT), dtype=np.uint8, buffer=buf, offset=HEADER)
        self._seqs = np.ndarray((nslots,), dtype="<u8", buffer=buf,
                                offset=HEADER + SEQ_OFFSET, strides=(SLOT,))

    def close(self) -> None:
        """Drop the views of the shared buffer (so it can be released)."""
        self._slots = self._seqs = None  # type: ignore[assignment]
        self.buf = None

    def drain(self, limit: int = 8192) -> int:
        """Consume up to ``limit`` complete slots; returns how many were consumed."""
        i = self.next
        k = np.arange(min(limit, self.nslots), dtype=np.uint64)
        idx = (k + np.uint64(i)) & np.uint64(self.mask)
        ready = self._seqs[idx] == k + np.uint64(i + 1)
        n = len(k) if ready.all() else int(np.argmin(ready))
        if n == 0:
            return 0
        rows = self._slots[idx[:n]]  # a copy: the slots may be reused once released
        self.next = i + n
        _U64.pack_into(self.buf, 0, i + n)
        kinds = rows[:, 0:4].copy().view("<u4").reshape(n)
        fixed = kinds <= len(TOPICS)
        if fixed.all():
            self.on_batch(kinds - 1, rows)
            return n
        self.on_batch(kinds[fixed] - 1, rows[fixed])
        for j in np.flatnonzero(~fixed):
            self._long_slot(i + int(j), int(kinds[j]), rows[j].tobytes())
        return n

    def _long_slot(self, ticket: int, kind: int, slot: bytes) -> None:
        aux = struct.unpack_from("<I", slot, 4)[0]
        if kind == KIND_LONG:
            sub, length = struct.unpack_from("<II", slot, 8)
            if aux == 0:
                self.on_long(sub, b"")
            else:
                self._pending[ticket & 0xFFFFFFFF] = [sub, length, aux, []]
        elif kind == KIND_PART:
            p = self._pending.get(aux)
            if p is not None:
                p[3].append(slot[8:8 + PAYLOAD])
                if len(p[3]) == p[2]:
                    del self._pending[aux]
                    self.on_long(p[0], b"".join(p[3])[:p[1]])
