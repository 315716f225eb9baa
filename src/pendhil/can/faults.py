"""A fault-injection bus: a ``can.BusABC`` that wraps another and misbehaves on purpose.

Put it at the controller's end: :meth:`FaultBus.send` applies the faults meant for
frames the controller sends (``valve``), :meth:`FaultBus.recv` those for frames it
receives (``encoder``, ``pressure``, ``status``). Every fault acts only on its frame
(``frame`` None: every frame the rig sends — "the whole rig" — and for ``send-error``
the valve commands) and inside its time window
``[start, end)`` on the session clock handed to the wrapper. Randomness (``drop``,
``corrupt`` byte choice) comes from one seeded ``random.Random``: the same seed and the
same traffic give the same faults.

Kinds (:data:`REGISTRY`, one :class:`FaultKind` each: name, keys, direction, apply):
``drop`` (each frame with probability p), ``burst`` (n frames in a row, again after
``every`` passed), ``delay`` (d seconds late), ``duplicate``, ``reorder`` (swap pairs),
``corrupt`` (XOR one byte with mask), ``dlc`` (cut or ``extend`` the payload by a byte),
``stuck-counter`` (alive counter frozen, CRC valid), ``flood`` (n unknown-ID frames with
each frame), ``silence``, ``send-error`` (``send`` raises ``can.CanOperationError``). A
kind is named once, in its :func:`fault_kind` registration; :data:`KINDS` (the names) and
:data:`KEYS` (their keys — type, range, unit, default) are read from the registry, so a
kind without its strategy cannot exist. ARCHITECTURE.md walks through adding one.
"""

from __future__ import annotations

import heapq
import logging
import random
from collections import deque
from collections.abc import Callable, Iterable
from typing import Any

import can

from . import e2e
from .contract import WireContract, load_contract
from .fault_spec import (
    REGISTRY,
    Fault,
    FaultContext,
    FaultKey,
    FaultKind,
    FaultParamError,
    Released,
    fault_kind,
)

#: the fault vocabulary (:mod:`pendhil.can.fault_spec`) is imported from here too
__all__ = ["KEYS", "KINDS", "REGISTRY", "Fault", "FaultBus", "FaultContext", "FaultKey",
           "FaultKind", "FaultParamError", "fault_kind"]

logger = logging.getLogger(__name__)


@fault_kind("drop", "drop each frame with probability p",
            FaultKey("p", "probability per frame", 0.5, float, 0.0, 1.0))
def _drop(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    if ctx.rng.random() < f.get("p"):
        f.hits += 1
        return []
    return [(rel, m)]


@fault_kind("burst", "drop n frames in a row, again after every frames passed",
            FaultKey("n", "frames dropped in a row", 5, int, 1, 1_000_000),
            FaultKey("every", "frames passed between bursts (0: one burst only)", 0, int,
                     0, 1_000_000_000))
def _burst(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    key = (id(f), "left")
    left = ctx.state.get(key)
    if left is None:
        left = int(f.get("n"))
    if left > 0:
        ctx.state[key] = left - 1
        f.hits += 1
        return []
    every = int(f.get("every"))
    if every > 0:
        gap = ctx.state.get((id(f), "gap"), 0) + 1
        if gap >= every:
            ctx.state[key] = int(f.get("n"))
            gap = 0
        ctx.state[(id(f), "gap")] = gap
    return [(rel, m)]


@fault_kind("delay", "deliver each frame d seconds late",
            FaultKey("d", "seconds late", 0.002, float, 0.0, 60.0, "s"))
def _delay(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    f.hits += 1
    return [(rel + f.get("d"), m)]


@fault_kind("duplicate", "deliver each frame twice")
def _duplicate(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    f.hits += 1
    return [(rel, _copy(m)), (rel, m)]


@fault_kind("reorder", "swap each pair of frames")
def _reorder(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    held = ctx.held.pop(id(f), None)
    if held is None:
        ctx.held[id(f)] = m
        f.hits += 1
        return []
    return [(rel, m), (rel, held)]


@fault_kind("corrupt", "XOR one byte of each frame with mask",
            FaultKey("byte", "byte index, random when absent", None, int, 0, 7),
            FaultKey("mask", "XOR mask", 0x5A, int, 1, 0xFF, hex=True))
def _corrupt(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    m = _copy(m)
    data = bytearray(m.data)
    if data:
        i = int(f.get("byte")) if "byte" in f.params else ctx.rng.randrange(len(data))
        if i < len(data):  # (a frame the dlc fault cut short: unharmed)
            data[i] ^= int(f.get("mask"))
            m.data = data
            f.hits += 1
    return [(rel, m)]


@fault_kind("dlc", "cut the payload by a byte (or extend it)",
            FaultKey("extend", "add a byte instead of cutting one when 1", 0, int, 0, 1))
def _dlc(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    m = _copy(m)
    data = bytearray(m.data)
    # classical CAN carries at most 8 bytes: an 8-byte frame is cut instead
    grow = f.get("extend") and len(data) < 8
    m.data = data + b"\0" if grow else data[:-1]
    m.dlc = len(m.data)
    f.hits += 1
    return [(rel, m)]


@fault_kind("stuck-counter", "freeze the E2E alive counter (CRC still valid)")
def _stuck_counter(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    codec = ctx.codecs.get(m.arbitration_id)
    if codec is not None and len(m.data) == codec.length:
        sk = (id(f), m.arbitration_id)
        if sk not in ctx.state:
            ctx.state[sk] = m.data[1] & 0x0F
        m = _copy(m)
        data = bytearray(m.data)
        e2e.protect(data, ctx.state[sk], codec.data_ids)
        m.data = data
        f.hits += 1
    return [(rel, m)]


@fault_kind("flood", "n unknown-ID frames with each frame",
            FaultKey("n", "unknown-ID frames per frame", 4, int, 1, 64),
            FaultKey("id", "their 11-bit CAN ID, not one of the DBC's", 0x7FF, int, 0,
                     0x7FF, hex=True))
def _flood(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    n = int(f.get("n"))
    fid = int(f.get("id"))
    out: Released = [(rel, can.Message(arbitration_id=fid, data=bytes(8),
                                       is_extended_id=False)) for _ in range(n)]
    f.hits += n
    return [*out, (rel, m)]


@fault_kind("silence", "swallow every frame")
def _silence(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    f.hits += 1
    return []


@fault_kind("send-error", "the controller's send raises can.CanOperationError",
            direction="tx", refuses_send=True)
def _send_error(ctx: FaultContext, f: Fault, rel: float, m: can.Message) -> Released:
    return [(rel, m)]  # (not reached: the send refuses before any kind applies)


#: the kinds' names, in registration order
KINDS: tuple[str, ...] = tuple(REGISTRY)
#: the parameters of each kind, from the registry
KEYS: dict[str, tuple[FaultKey, ...]] = {k.name: k.keys for k in REGISTRY.values()}


class FaultBus(can.BusABC):
    """Wraps ``inner``; applies ``faults`` to what passes. Timing of the wrapper itself
    is negligible against a 1 ms cycle (no threads; delayed frames wait in a heap and are
    released by a later ``recv``). Owns ``inner``: :meth:`shutdown` (also on leaving a
    ``with`` block — ``can.BusABC`` is a context manager) shuts it down too."""

    def __init__(self, inner: can.BusABC, faults: Iterable[Fault], *,
                 clock: Callable[[], float], seed: int = 0,
                 contract: WireContract | None = None, **kwargs: Any) -> None:
        self.inner = inner
        self.faults = list(faults)
        self.clock = clock
        self.rng = random.Random(seed)
        self.contract = contract or load_contract()
        self._ids = {r: c.frame_id for r, c in self.contract.frames.items()}
        #: the kinds' random source, codecs and state across frames
        self._ctx = FaultContext(self.rng, self.contract.by_id)
        self._held = self._ctx.held  # reorder: one frame held per fault
        self._ready: deque[can.Message] = deque()
        self._delayed: list[tuple[float, int, can.Message]] = []  # received, held back
        self._delayed_tx: list[tuple[float, int, can.Message]] = []  # sent, held back
        self._seq = 0
        self.channel_info = f"faults({getattr(inner, 'channel_info', '?')})"
        #: delayed frames the inner bus refused when they were due (lost, logged)
        self.delayed_send_errors = 0
        self.last_send_error: BaseException | None = None
        try:
            for f in self.faults:
                f.check(self.contract)
        except FaultParamError:
            self._is_shutdown = True  # never opened: nothing to shut down (inner is the caller's)
            raise
        super().__init__(channel=getattr(inner, "channel", "faults") or "faults", **kwargs)

    # ---- selection ---------------------------------------------------------------
    def _applicable(self, msg: can.Message, t: float, direction: str) -> list[Fault]:
        fid = msg.arbitration_id
        out = []
        for f in self.faults:
            if not f.active(t):
                continue
            if f.frame is None:  # every frame of the kind's direction (FaultKind.direction)
                if REGISTRY[f.kind].direction != direction:
                    continue
            elif self._ids[f.frame] != fid:
                continue
            out.append(f)
        return out

    # ---- the fault actions ----------------------------------------------------------
    def _mangle(self, msg: can.Message, faults: list[Fault], t: float) -> Released:
        """Apply faults to one frame, in their order, each kind's strategy to what the
        ones before it delivered: a list of (release time, frame) to deliver."""
        out: Released = [(t, msg)]
        ctx = self._ctx
        for f in faults:
            apply = REGISTRY[f.kind].apply
            new: Released = []
            for rel, m in out:
                new.extend(apply(ctx, f, rel, m))
            out = new
        return out

    # ---- BusABC ---------------------------------------------------------------------
    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        t = self.clock()
        faults = self._applicable(msg, t, "tx")
        refusing = [f for f in faults if REGISTRY[f.kind].refuses_send]
        if refusing:
            for f in refusing:
                f.hits += 1
            raise can.CanOperationError("injected send error")
        for rel, m in self._mangle(msg, faults, t):
            if rel > t:  # a delayed command: handed over by a later send or recv
                heapq.heappush(self._delayed_tx, (rel, self._seq, m))
                self._seq += 1
            else:
                self.inner.send(m, timeout)
        self._release(t)

    def _recv_internal(self, timeout: float | None) -> tuple[can.Message | None, bool]:
        t = self.clock()
        if self._held:  # a reorder window closed with a frame held back: deliver it late
            for f in self.faults:
                if not f.active(t) and id(f) in self._held:
                    self._ready.append(self._held.pop(id(f)))
        self._release(t)
        if self._ready:
            return self._ready.popleft(), False
        # a frame the faults swallow (drop, silence, delay) must not hide the frames queued
        # behind it: take the next one at once (bounded), as a bus without it would
        for i in range(1000):
            msg = self.inner.recv(timeout if i == 0 else 0.0)
            t = self.clock()
            if msg is None:
                break
            for rel, m in self._mangle(msg, self._applicable(msg, t, "rx"), t):
                if rel > t:
                    heapq.heappush(self._delayed, (rel, self._seq, m))
                    self._seq += 1
                else:
                    self._ready.append(m)
            if self._ready:
                break
        self._release(t)
        if self._ready:
            return self._ready.popleft(), False
        return None, False

    def _release(self, t: float) -> None:
        """Deliver what the delay fault held back and is due at t."""
        while self._delayed and self._delayed[0][0] <= t:
            self._ready.append(heapq.heappop(self._delayed)[2])
        while self._delayed_tx and self._delayed_tx[0][0] <= t:
            try:
                self.inner.send(heapq.heappop(self._delayed_tx)[2])
            except can.CanError as exc:  # the late frame is lost: counted and logged
                self.delayed_send_errors += 1
                self.last_send_error = exc
                log = logger.warning if self.delayed_send_errors == 1 else logger.debug
                log("fault bus: a delayed frame could not be sent (%d so far): %s",
                    self.delayed_send_errors, exc)

    def stats(self) -> dict[str, Any]:
        """The wrapper's own counters: delayed frames that could not be sent, frames still
        held back (delay, reorder)."""
        return {"delayed_send_errors": self.delayed_send_errors,
                "held": len(self._delayed) + len(self._delayed_tx) + len(self._held)}

    def shutdown(self) -> None:
        """Shut down the wrapped bus too (like python-can's own wrappers); idempotent.
        Frames still held back are dropped (counted in :meth:`stats` as ``held``)."""
        if self._is_shutdown:
            return
        held = self.stats()["held"]
        if held:
            logger.debug("fault bus: %d held-back frames dropped at shutdown", held)
        super().shutdown()
        self.inner.shutdown()

    def summary(self) -> list[dict[str, Any]]:
        """Each fault with the number of frames it acted on."""
        return [{"fault": f.describe(), "hits": f.hits} for f in self.faults]


def _copy(m: can.Message) -> can.Message:
    return can.Message(timestamp=m.timestamp, arbitration_id=m.arbitration_id,
                       data=bytearray(m.data), is_extended_id=m.is_extended_id,
                       is_remote_frame=m.is_remote_frame, dlc=len(m.data),
                       channel=m.channel)

