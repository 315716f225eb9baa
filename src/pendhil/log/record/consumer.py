"""The reading end of the record ring (:mod:`pendhil.log.record.ring`): the writer's side."""

from __future__ import annotations

import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from ..topics import RECORDED
from .ring import (
    FAILED_OFFSET,
    HEADER,
    KIND_LONG,
    KIND_PART,
    KIND_TICK,
    PAYLOAD,
    PERSISTED,
    PERSISTED_OFFSET,
    SEQ_OFFSET,
    SLOT,
    U64,
    WAITING_OFFSET,
)


class Consumer:
    """The reading end: hands complete records to callbacks in ticket order, in batches.

    ``on_batch(kinds, rows)`` gets the fixed records of one drain, topic and tick records,
    in ticket order: ``kinds`` (the slot's kind per record: topic index + 1, or
    :data:`KIND_TICK`) and ``rows`` (their slots, an (n, SLOT) uint8 copy) — numpy all the
    way, so the writer can build the MCAP message records in bulk. ``on_long(sub, data)``
    gets each reassembled long record.
    """

    def __init__(self, buf: Any, nslots: int,
                 on_batch: Callable[[np.ndarray, np.ndarray], None],
                 on_long: Callable[[int, bytes], None]) -> None:
        self.buf = buf
        self.nslots = nslots
        self.mask = nslots - 1
        self.next = U64.unpack_from(buf, 0)[0]
        self.on_batch = on_batch
        self.on_long = on_long
        self._pending: dict[int, list[Any]] = {}
        self._slots = np.ndarray((nslots, SLOT), dtype=np.uint8, buffer=buf, offset=HEADER)
        self._seqs = np.ndarray((nslots,), dtype="<u8", buffer=buf,
                                offset=HEADER + SEQ_OFFSET, strides=(SLOT,))

    def publish(self, persisted_t: float, all_on_disk: bool) -> None:
        """Tell the producers what is on disk: the newest session time ``persisted_t`` (s)
        and, when ``all_on_disk``, that every slot consumed so far is."""
        if self.buf is None:
            return
        count = self.next if all_on_disk else PERSISTED.unpack_from(
            self.buf, PERSISTED_OFFSET)[1]
        PERSISTED.pack_into(self.buf, PERSISTED_OFFSET, persisted_t, count)

    def fail(self, errno: int) -> None:
        """Tell the producers that the writer cannot write (``errno``, nonzero)."""
        if self.buf is not None:
            U64.pack_into(self.buf, FAILED_OFFSET, max(1, errno))

    @property
    def producer_waiting(self) -> bool:
        """True while a producer waits for this consumer to write (see :meth:`Producer.room`)."""
        return self.buf is not None and U64.unpack_from(self.buf, WAITING_OFFSET)[0] != 0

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
        U64.pack_into(self.buf, 0, i + n)
        kinds = rows[:, 0:4].copy().view("<u4").reshape(n)
        fixed = (kinds <= len(RECORDED)) | (kinds == KIND_TICK)
        if fixed.all():
            self.on_batch(kinds, rows)
            return n
        self.on_batch(kinds[fixed], rows[fixed])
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
