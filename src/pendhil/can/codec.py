"""A fast ``struct``-based codec derived from the DBC (cantools costs 15–20 µs per encode).

:class:`FrameCodec` is built from one cantools message: every signal must be Intel byte
order and either byte aligned with 8, 16 or 32 bits or lie within one byte (bit fields
such as the alive counter and the flags). From that it compiles one ``struct.Struct``
for the whole payload and, per signal, where its raw value sits; scale and offset come
from the DBC. Anything the fast path cannot express raises :class:`DbcLayoutError`, so
the DBC stays the single source of truth: change a signal there and the codec follows or
refuses, never silently disagrees. ``tests/can/test_dbc_codec.py`` compares it with cantools
over the full range of every signal.

Physical → raw rounds to the nearest integer (Python ``round``, like cantools) and
saturates at the raw limits of the signal (a sensor beyond its range reads its end
value; cantools would refuse to encode).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, cast

from ..errors import PendhilError
from . import e2e

_ALIGNED = {(8, False): "B", (8, True): "b", (16, False): "H", (16, True): "h",
            (32, False): "I", (32, True): "i"}


class DbcLayoutError(PendhilError):
    """The DBC describes a frame the fast codec cannot express (or is inconsistent)."""


@dataclass(frozen=True, slots=True)
class SignalPlan:
    """Where one signal's raw value lives in the unpacked tuple, and how to scale it."""

    name: str
    slot: int  # index into the struct tuple
    shift: int  # bit shift within the slot (bit fields), else 0
    mask: int  # raw mask after shifting
    signed: bool
    scale: float
    offset: float
    raw_min: int
    raw_max: int
    unit: str
    bitfield: bool  # shares its byte with other signals: extract with shift and mask
    #: physical range the wire can carry: the DBC's [minimum|maximum] within what the raw
    #: bits can hold (a sender saturates beyond it, so a value at a limit is not a reading)
    minimum: float = -math.inf
    maximum: float = math.inf


#: The protection and timing signals every frame of its kind carries, by role → the
#: suffix of their DBC name, ``<Message>_<suffix>`` (``ValveCmd_CRC``, ``Encoder_SampleTime``:
#: unique across the DBC, so that tools keyed by signal name alone — SYM, ARXML, MDF
#: channels — keep them apart).
SIGNAL_ROLES = {"crc": "CRC", "counter": "Counter", "stamp": "SampleTime", "mac": "Mac"}


def role_signal(message: str, role: str) -> str:
    """The DBC name of ``message``'s signal with ``role`` (:data:`SIGNAL_ROLES`), e.g.
    ``("Encoder", "stamp")`` → ``"Encoder_SampleTime"``."""
    return f"{message}_{SIGNAL_ROLES[role]}"


class FrameCodec:
    """Encode/decode one frame of the DBC with one ``struct`` call plus bit arithmetic.

    ``signals`` is the DBC's signal order; :meth:`decode` returns physical values in that
    order, :meth:`encode` takes them in that order (CRC and counter included as raw
    values; use :meth:`pack` to apply the E2E protection).
    """

    def __init__(self, message: Any, data_ids: Sequence[int], max_delta: int,
                 cycle_time: float) -> None:
        self.name: str = message.name
        self.frame_id: int = int(message.frame_id)
        self.length: int = int(message.length)
        self.data_ids = tuple(data_ids)
        self.max_delta = max_delta
        self.cycle_time = cycle_time  # s
        if message.is_extended_frame:
            raise DbcLayoutError(f"{self.name}: extended IDs are not used by pendhil")
        # slots: one per byte that holds bit fields, one per aligned signal
        fmt = ["<"]
        byte_slot: dict[int, int] = {}
        plans: list[SignalPlan] = []
        covered = [False] * (8 * self.length)
        slot_of_byte: list[int | None] = [None] * self.length
        aligned: dict[int, Any] = {}
        for sig in message.signals:
            if sig.byte_order != "little_endian":
                raise DbcLayoutError(f"{self.name}.{sig.name}: only Intel byte order")
            if sig.is_float:
                raise DbcLayoutError(f"{self.name}.{sig.name}: float signals not supported")
            if sig.start + sig.length > 8 * self.length:
                raise DbcLayoutError(f"{self.name}.{sig.name}: beyond the frame's DLC")
            for b in range(sig.start, sig.start + sig.length):
                if covered[b]:
                    raise DbcLayoutError(f"{self.name}.{sig.name}: overlaps another signal")
                covered[b] = True
            if sig.start % 8 == 0 and (sig.length, sig.is_signed) in _ALIGNED:
                aligned[sig.start // 8] = sig
            elif sig.start // 8 == (sig.start + sig.length - 1) // 8 and not sig.is_signed:
                pass
            else:
                raise DbcLayoutError(
                    f"{self.name}.{sig.name}: neither byte aligned 8/16/32 bit nor within "
                    "one byte")
        # build the struct: walk the bytes in order
        byte = 0
        slot = 0
        while byte < self.length:
            if byte in aligned:
                asig = aligned[byte]
                fmt.append(_ALIGNED[(asig.length, asig.is_signed)])
                byte_slot[byte] = slot
                byte += asig.length // 8
            else:
                fmt.append("B")
                slot_of_byte[byte] = slot
                byte += 1
            slot += 1
        self._struct = struct.Struct("".join(fmt))
        if self._struct.size != self.length:
            raise DbcLayoutError(f"{self.name}: layout size {self._struct.size} != DLC")
        self._nslots = slot
        for sig in message.signals:
            bits = sig.length
            if sig.is_signed:
                raw_min, raw_max = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
            else:
                raw_min, raw_max = 0, (1 << bits) - 1
            scale = float(sig.scale)
            offset = float(sig.offset)
            mask = (1 << bits) - 1
            start = int(sig.start)
            if aligned.get(start // 8) is sig:
                s, shift, bitfield = byte_slot[start // 8], 0, False
            else:
                s_opt = slot_of_byte[start // 8]
                assert s_opt is not None
                s, shift, bitfield = s_opt, start % 8, True
            lo, hi = sorted((raw_min * scale + offset, raw_max * scale + offset))
            if sig.minimum is not None:
                lo = max(lo, float(sig.minimum))
            if sig.maximum is not None:
                hi = min(hi, float(sig.maximum))
            plans.append(SignalPlan(sig.name, s, shift, mask, bool(sig.is_signed), scale,
                                    offset, raw_min, raw_max, sig.unit or "", bitfield,
                                    lo, hi))
        self.signals: tuple[SignalPlan, ...] = tuple(plans)
        self.names = tuple(p.name for p in plans)
        self.index = {p.name: i for i, p in enumerate(plans)}
        #: role (:data:`SIGNAL_ROLES`) → index of the frame's signal with that role
        self.roles = {r: self.index[role_signal(self.name, r)] for r in SIGNAL_ROLES
                      if role_signal(self.name, r) in self.index}
        self._fast_decode = self._compile_decode()
        self._fast_pack = self._compile_pack()

    # ---- compiled hot path -----------------------------------------------------------
    def _compile_decode(self) -> Callable[[bytes | bytearray], tuple[float, ...]]:
        """``decode`` as one generated expression: one unpack, shifts, multiply-adds."""
        terms = []
        for p in self.signals:
            raw = f"((v[{p.slot}] >> {p.shift}) & {p.mask})" if p.bitfield else f"v[{p.slot}]"
            terms.append(f"{raw} * {p.scale!r} + {p.offset!r}")
        src = "def decode(data):\n    v = _unpack(data)\n    return (" + \
            ", ".join(terms) + ",)\n"
        ns: dict[str, Any] = {"_unpack": self._struct.unpack}
        exec(compile(src, f"<codec {self.name} decode>", "exec"), ns)  # noqa: S102
        return cast("Callable[[bytes | bytearray], tuple[float, ...]]", ns["decode"])

    def _compile_pack(self, order: Sequence[int] | None = None) -> Callable[..., bytearray]:
        """``pack_values``: physical values of the signals after CRC and Counter, as
        positional arguments in ``order`` (signal indices; None: DBC order)."""
        order = list(range(2, len(self.signals))) if order is None else list(order)
        args = [f"a{i}" for i in order]
        body = []
        slots: dict[int, list[str]] = {}
        for i, p in enumerate(self.signals):
            if i < 2:
                continue
            body.append(f"    r{i} = round((a{i} - {p.offset!r}) / {p.scale!r})")
            body.append(f"    r{i} = {p.raw_min} if r{i} < {p.raw_min} else "
                        f"{p.raw_max} if r{i} > {p.raw_max} else r{i}")
            term = f"(r{i} << {p.shift})" if p.bitfield else f"r{i}"
            slots.setdefault(p.slot, []).append(term)
        slot_exprs = []
        for k in range(self._nslots):
            terms = slots.get(k, [])
            if k == 1:
                terms = ["(counter & 15)"] + terms
            slot_exprs.append(" | ".join(terms) if terms else "0")
        src = (f"def pack_values(counter, {', '.join(args)}):\n" + "\n".join(body) +
               f"\n    b = bytearray(_pack({', '.join(slot_exprs)}))\n"
               "    b[0] = _crc(b, _ids[counter & 15])\n    return b\n")
        ns: dict[str, Any] = {"_pack": self._struct.pack, "_crc": e2e.profile2_crc,
                              "_ids": self.data_ids}
        exec(compile(src, f"<codec {self.name} pack>", "exec"), ns)  # noqa: S102
        return cast("Callable[..., bytearray]", ns["pack_values"])

    def packer(self, *names: str) -> Callable[..., bytearray]:
        """A hot-path encoder taking the physical values of the signals ``names`` — every
        signal after CRC and Counter, each once, in the order the caller names them:
        ``packer("Enable", "FaultReset", "Voltage", "ValveCmd_Mac")(counter, 1, 0, 5.0,
        0)`` — so a call site says which value is which signal and a DBC whose signals
        moved or were renamed fails here (:class:`DbcLayoutError`), not on the wire."""
        want = set(self.names[2:])
        unknown = [n for n in names if n not in want]
        if unknown or len(set(names)) != len(names) or set(names) != want:
            missing = sorted(want - set(names))
            raise DbcLayoutError(f"{self.name}: a packer needs each of {sorted(want)} once"
                                 + (f"; unknown {unknown}" if unknown else "")
                                 + (f"; missing {missing}" if missing else ""))
        return self._compile_pack([self.index[n] for n in names])

    def pack_values(self, counter: int, *values: float) -> bytearray:
        """E2E-protected payload from the physical values of every signal after CRC and
        Counter (DBC order), saturated at the raw limits. The hot-path encoder."""
        return self._fast_pack(counter, *values)

    # ---- raw level -------------------------------------------------------------------
    def unpack_raw(self, data: bytes | bytearray) -> tuple[int, ...]:
        """Raw integer of every signal, DBC order. ``len(data)`` must equal the DLC."""
        vals = self._struct.unpack(data)
        return tuple(((vals[p.slot] >> p.shift) & p.mask) if p.bitfield else vals[p.slot]
                     for p in self.signals)

    def pack_raw(self, raws: Sequence[int]) -> bytearray:
        """Payload of the raw values (DBC order); raises ValueError when one is out of range."""
        slots = [0] * self._nslots
        for p, r in zip(self.signals, raws, strict=True):
            r = int(r)
            if r < p.raw_min or r > p.raw_max:
                raise ValueError(f"{self.name}.{p.name}: raw {r} outside [{p.raw_min}, "
                                 f"{p.raw_max}]")
            if p.bitfield:
                slots[p.slot] |= (r & p.mask) << p.shift
            else:
                slots[p.slot] = r
        return bytearray(self._struct.pack(*slots))

    # ---- physical level --------------------------------------------------------------
    def to_raw(self, name: str, value: float) -> int:
        """Raw integer for a physical value: rounded, saturated at the signal's raw range."""
        p = self.signals[self.index[name]]
        r = round((value - p.offset) / p.scale)
        return p.raw_min if r < p.raw_min else p.raw_max if r > p.raw_max else r

    def decode(self, data: bytes | bytearray) -> tuple[float, ...]:
        """Physical value (raw · scale + offset) of every signal, DBC order (the hot-path
        decoder; ``len(data)`` must equal the DLC, else ``struct.error``)."""
        return self._fast_decode(data)

    def encode(self, values: Mapping[str, float]) -> bytearray:
        """Payload from physical values by name (missing signals are raw 0), unprotected."""
        raws = [0] * len(self.signals)
        for name, v in values.items():
            raws[self.index[name]] = self.to_raw(name, v)
        return self.pack_raw(raws)

    def pack(self, values: Mapping[str, float], counter: int) -> bytearray:
        """E2E-protected payload: :meth:`encode`, then counter and CRC (profile 2)."""
        return e2e.protect(self.encode(values), counter, self.data_ids)

    def receiver(self) -> e2e.E2EReceiver:
        """A fresh E2E receiver state for this frame."""
        return e2e.E2EReceiver(self.data_ids, self.length, self.max_delta)

