"""End-to-end protection of every frame, AUTOSAR E2E profile 2 style.

Layout (drivers/pendulum.dbc): byte 0 is the CRC, the low nibble of byte 1 the 4-bit alive
counter. The CRC is AUTOSAR's CRC8H2F (polynomial 0x2F, initial value 0xFF, final XOR
0xFF, no reflection) computed over bytes 1 … n−1 of the payload followed by one data-ID
byte ``DataIDList[counter]`` — 16 data IDs per frame (attribute ``E2EDataIDList`` of the
DBC), so a frame of another ID or a counter out of step fails the check even when the
payload happens to match (masquerading). This is what ``cantools.autosar`` computes for
a profile-2 message; :mod:`tests.test_can_e2e` checks it against cantools byte for byte.

The receiver side (:class:`E2EReceiver`) classifies each frame with
:class:`FrameClass`; the counter delta decides between OK, REPEATED and
WRONG_SEQUENCE the way profile 2's check does (delta 1 OK, 0 repeated, 2 … max_delta
"OK, some lost" — reported here as WRONG_SEQUENCE but the data is still used because it is
newer and intact, delta > max_delta or a step backwards: rejected). On top of profile 2
the receiver keeps a window of the counters a jump skipped (as long as they are within
``max_delta`` of the newest): a skipped frame that arrives after all is OUT_OF_ORDER — not
used (its data is older than what was used) and no longer counted as lost — so a pair of
swapped frames counts as one jump and one late frame, with nothing lost.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import IntEnum
from typing import Any

_POLY = 0x2F


def _make_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte
        for _ in range(8):
            crc = ((crc << 1) ^ _POLY) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
        table.append(crc)
    return tuple(table)


_TABLE = _make_table()


def crc8h2f(data: bytes | bytearray | memoryview, crc: int = 0xFF) -> int:
    """CRC8H2F of ``data`` (init 0xFF, final XOR 0xFF); 'check' of b"123456789" is 0xDF."""
    t = _TABLE
    for b in data:
        crc = t[crc ^ b]
    return crc ^ 0xFF


def profile2_crc(payload: bytes | bytearray, data_id: int) -> int:
    """The profile-2 CRC of a payload: CRC8H2F over bytes 1 … n−1, then the data ID byte."""
    t = _TABLE
    crc = 0xFF
    for i in range(1, len(payload)):
        crc = t[crc ^ payload[i]]
    crc = t[crc ^ (data_id & 0xFF)]
    return crc ^ 0xFF


def protect(payload: bytearray, counter: int, data_ids: Sequence[int]) -> bytearray:
    """Write the counter (0 … 15) into byte 1's low nibble and the CRC into byte 0, in place.

    Guarantees ``check(payload, data_ids)`` is True afterwards. Returns ``payload``.
    """
    c = counter & 0x0F
    payload[1] = (payload[1] & 0xF0) | c
    payload[0] = profile2_crc(payload, data_ids[c])
    return payload


def check(payload: bytes | bytearray, data_ids: Sequence[int]) -> bool:
    """True when byte 0 holds the profile-2 CRC for the counter found in byte 1."""
    if len(payload) < 2:
        return False
    return payload[0] == profile2_crc(payload, data_ids[payload[1] & 0x0F])


class FrameClass(IntEnum):
    """How a received frame was classified (also the ``cls`` of the recorder's CAN log)."""

    OK = 0  #: intact, counter advanced by exactly 1 (or first frame / resync)
    REPEATED = 1  #: intact but the counter did not advance (duplicate, stuck counter)
    WRONG_SEQUENCE = 2  #: intact, counter jumped (frames lost) or stepped back (reordered)
    CRC_ERROR = 3  #: CRC / data ID check failed (corrupted)
    WRONG_LENGTH = 4  #: DLC differs from the DBC
    UNKNOWN_ID = 5  #: arbitration ID not in the DBC
    OUT_OF_ORDER = 6  #: intact, a frame a counter jump skipped, arriving late (reordered)
    #: intact, but its MAC or freshness failed (a forged or replayed command, or a frame
    #: of another sender; :mod:`pendhil.can.secoc`) — set by the authenticating receiver
    AUTH_ERROR = 7


#: The classes whose data the receiver uses (the newest intact sample).
ACCEPTED = frozenset({FrameClass.OK, FrameClass.WRONG_SEQUENCE})


class E2EReceiver:
    """Per-frame-ID E2E state: last counter, counts per class and frames lost.

    ``classify`` never raises; it returns the class and whether the data may be used.
    After :meth:`resync` (or at start) the first intact frame is OK whatever its counter;
    after a rejected frame, two intact frames in step (delta 1 between them) resynchronise
    too, so a sender that restarted its counter is followed again after one frame.
    """

    __slots__ = ("data_ids", "length", "max_delta", "last_counter", "last_seen", "counts",
                 "lost", "missing", "_n")

    def __init__(self, data_ids: Sequence[int], length: int, max_delta: int = 3) -> None:
        if len(data_ids) != 16:
            raise ValueError(f"profile 2 needs 16 data IDs, got {len(data_ids)}")
        self.data_ids = tuple(int(d) for d in data_ids)
        self.length = int(length)
        self.max_delta = int(max_delta)
        self.last_counter: int | None = None
        self.last_seen: int | None = None  # counter of the last intact frame, used or not
        self.counts = [0] * len(FrameClass)
        #: frames lost: counters skipped by jumps that did not arrive late after all
        self.lost = 0
        #: counters a jump skipped that may still arrive → the intact-frame count then;
        #: a skipped counter expires after ``max_delta`` more intact frames (or when it is
        #: more than ``max_delta`` behind the newest counter)
        self.missing: dict[int, int] = {}
        self._n = 0  # intact frames seen

    def resync(self) -> None:
        """Forget the last counter: the next intact frame is accepted as OK."""
        self.last_counter = None
        self.last_seen = None
        self.missing.clear()

    def _advance(self, c: int) -> None:
        """The newest counter is now c: forget skipped counters out of the window."""
        self.last_counter = c
        if self.missing:
            w = self.max_delta
            self.missing = {m: n for m, n in self.missing.items() if ((c - m) & 0x0F) <= w}

    def classify(self, data: bytes | bytearray) -> tuple[FrameClass, bool]:
        """(class, use the data?) for one received payload of this frame ID."""
        if len(data) != self.length:
            cls = FrameClass.WRONG_LENGTH
        elif data[0] != profile2_crc(data, self.data_ids[data[1] & 0x0F]):
            cls = FrameClass.CRC_ERROR
        else:
            c = data[1] & 0x0F
            self._n += 1
            last = self.last_counter
            seen = self.last_seen
            self.last_seen = c
            if last is None or (seen is not None and seen != last and ((c - seen) & 0x0F) == 1):
                cls = FrameClass.OK
                if last is None:
                    self.missing.clear()
                self._advance(c)
            else:
                delta = (c - last) & 0x0F
                if delta == 1:
                    cls = FrameClass.OK
                    self._advance(c)
                elif delta == 0:
                    cls = FrameClass.REPEATED
                elif delta <= self.max_delta:
                    cls = FrameClass.WRONG_SEQUENCE
                    self.lost += delta - 1
                    for i in range(1, delta):
                        self.missing[(last + i) & 0x0F] = self._n
                    self._advance(c)
                    self.counts[cls] += 1
                    return cls, True
                elif self._n - self.missing.get(c, -99) <= self.max_delta:
                    # a frame a jump skipped, after all (within max_delta frames): late,
                    # not lost
                    del self.missing[c]
                    self.lost -= 1
                    self.last_seen = seen  # it says nothing about the sender's counter now
                    cls = FrameClass.OUT_OF_ORDER
                    self.counts[cls] += 1
                    return cls, False
                else:  # too far ahead or a step back: old or out-of-order data
                    cls = FrameClass.WRONG_SEQUENCE
                    self.counts[cls] += 1
                    return cls, False
        self.counts[cls] += 1
        return cls, cls is FrameClass.OK


def cantools_e2e(message: Any, data_ids: Sequence[int], length: int) -> Any:
    """Give a cantools message (loaded from the DBC) the AUTOSAR E2E properties its
    ``E2EDataIDList`` attribute describes, so ``cantools.autosar.check_profile2_crc``
    checks our frames. cantools fills these properties from ARXML only — its DBC loader
    maps no attribute to them — hence this bridge (drivers/README.md). Returns
    ``message``; set ``message.autosar = None`` to undo."""
    from cantools.database.can.formats.arxml import (
        AutosarEnd2EndProperties,
        AutosarMessageSpecifics,
    )

    props = AutosarEnd2EndProperties()
    props.category = "Profile2"
    props.data_ids = list(data_ids)
    props.payload_length = int(length)
    spec = AutosarMessageSpecifics()
    spec._e2e = props  # cantools' ARXML loader sets the same private slot
    message.autosar = spec
    return message
