"""The rig node's command gate: which valve frames the node obeys, and when it may arm.

A careful node trusts a frame only as far as the frame proves itself. CRC-8 and a 4-bit
alive counter (E2E profile 2) let about one random frame in a few thousand through, so
no single frame may change anything that matters. :class:`CommandGate` is what the
firmware of the rig node does with every frame on its bus (drivers/README.md, "The rig
node's state machine"):

1. **Frame type.** Extended (29-bit) IDs, remote frames, error frames and CAN FD frames
   are never a DBC frame, whatever their ID and payload: counted in :attr:`rejected` and
   dropped before the E2E check (they do not disturb its counter).
2. **E2E.** Length, CRC and counter (:class:`~pendhil.can.e2e.E2EReceiver`).
3. **Authentication** (:class:`~pendhil.can.secoc.CommandVerifier`): the frame's MAC
   verifies under the key for the rebuilt freshness value (epoch of the last accepted
   ``FreshnessSync``, message counter above the last accepted one). A forged or replayed
   frame is refused and counted (``auth`` in :attr:`rejected`, the kind in
   ``verifier.refused``) and :attr:`auth_error` set: the node latches CmdAuthError.
4. **Plausibility.** Every signal's raw value must lie inside the DBC's ``[min|max]``
   (e.g. Voltage 0 … 10 V: raw 0 … 50000; raw 65535 = 13.1 V is refused, never clamped)
   and the bits the DBC assigns to no signal must be 0. A refused frame counts as a
   rejected command (``out_of_range`` / ``reserved_bits``).
5. **Sequences.** A frame that passed 1–4 is a *valid* command. Valid commands whose
   counter advanced by exactly 1 over the previous valid one, with no rejected frame of
   the valve's ID between them, form a run. Leaving SAFE needs :data:`ARM_FRAMES` such
   frames in a row, each with Enable = 1 (:attr:`enable_run`); a FaultReset counts only
   on its rising edge, in a SAFE command (Enable = 0, Voltage exactly neutral), after
   :data:`RESET_FRAMES` such SAFE commands in a row with FaultReset = 0
   (:attr:`reset_edge`). One forged frame that passes CRC and counter therefore can at
   most take the valve to neutral (a valid SAFE command), never enable it or clear a
   latched fault.

:class:`RigFailure` is the record of a node that died (the virtual rig's thread).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import can

from .codec import FrameCodec
from .contract import VALVE_NEUTRAL
from .e2e import ACCEPTED, FrameClass
from .secoc import CommandVerifier

#: Valid ENABLE commands in a row (counters +1 each) the node needs to leave SAFE.
ARM_FRAMES = 3
#: Valid SAFE commands in a row (FaultReset 0, valve neutral) before a FaultReset edge.
RESET_FRAMES = 3

#: Why a frame was refused before or after the E2E check (keys of :attr:`rejected`).
REJECT_KINDS = ("extended_id", "remote_frame", "error_frame", "fd_frame", "auth",
                "out_of_range", "reserved_bits")


@dataclass(frozen=True, slots=True)
class Command:
    """One valid valve command: Enable, FaultReset and the voltage (V absolute)."""

    enable: bool
    reset: bool
    volts: float


@dataclass(frozen=True)
class RigFailure:
    """The real-time thread of the virtual rig died: when (rig time, s), why, and the
    formatted traceback — a rig failure, not a host stall."""

    t: float
    message: str  # "ExceptionType: text"
    traceback: str
    exc: BaseException

    def event(self) -> dict[str, Any]:
        """The failure as a session event record (level, name, message with traceback)."""
        return {"t": self.t, "level": "error", "name": "rig.failure",
                "message": f"virtual rig thread failed at rig time {self.t:.3f} s: "
                           f"{self.message}\n{self.traceback}"}


def frame_type_reject(msg: can.Message) -> str | None:
    """The :data:`REJECT_KINDS` entry for a frame that can never be a DBC frame of
    pendhil (every DBC frame is a classical CAN data frame with an 11-bit ID), else None."""
    if msg.is_error_frame:
        return "error_frame"
    if msg.is_remote_frame:
        return "remote_frame"
    if msg.is_extended_id:
        return "extended_id"
    if msg.is_fd:
        return "fd_frame"
    return None


class CommandGate:
    """Steps 2–5 of the module doc for the valve frame ``codec`` (step 1:
    :func:`frame_type_reject`, counted by :meth:`refuse`); ``verifier`` authenticates
    (step 3) and takes the ``FreshnessSync`` frames (:meth:`offer_sync`).

    :meth:`offer` takes the payload of one frame of the valve's ID and returns the
    :class:`Command` when it is valid (else None); after it, :attr:`enable_run` is the
    number of valid ENABLE commands in a row ending with this one and :attr:`reset_edge`
    says whether this frame was an accepted FaultReset edge.
    """

    def __init__(self, codec: FrameCodec, verifier: CommandVerifier,
                 arm_frames: int = ARM_FRAMES, reset_frames: int = RESET_FRAMES) -> None:
        self.codec = codec
        self.verifier = verifier
        #: the last frame offered failed authentication (forged or replayed): the node
        #: latches CmdAuthError (cleared by the node when it has latched it)
        self.auth_error = False
        self.arm_frames = max(1, int(arm_frames))
        self.reset_frames = max(1, int(reset_frames))
        self.receiver = codec.receiver()
        self.rejected = dict.fromkeys(REJECT_KINDS, 0)
        #: rejected valve commands (E2E failures and implausible values), RigStatus CmdErrors
        self.errors = 0
        #: the last frame failed the E2E check (CRC or length): RigStatus CmdE2EError
        self.e2e_error = False
        self.enable_run = 0
        self.safe_run = 0
        self.reset_edge = False
        #: the E2E class of the last payload offered (the rig's frame log)
        self.last_class = FrameClass.OK
        self._last: int | None = None  # counter of the last valid command, None: run broken
        sig = codec.signals
        # the raw limits of the DBC's physical range, per signal
        self._raw_range = []
        for p in sig:
            lo = (p.minimum - p.offset) / p.scale
            hi = (p.maximum - p.offset) / p.scale
            lo, hi = min(lo, hi), max(lo, hi)
            self._raw_range.append((max(p.raw_min, _ceil(lo)), min(p.raw_max, _floor(hi))))
        self._unused = bytes(~b & 0xFF for b in codec.pack_raw(
            [-1 if p.signed else p.raw_max for p in sig]))
        ix = codec.index
        self._iv = (ix["Enable"], ix["FaultReset"], ix["Voltage"])
        self._neutral_raw = codec.to_raw("Voltage", VALVE_NEUTRAL)

    def refuse(self, kind: str) -> None:
        """Count a frame refused for ``kind`` (one of :data:`REJECT_KINDS`) that carried
        the valve's ID or could be mistaken for it; breaks the current run."""
        self.rejected[kind] += 1
        self._last = None
        self.enable_run = self.safe_run = 0

    def offer_sync(self, data: bytes | bytearray) -> bool:
        """One ``FreshnessSync`` payload: True when accepted (a new epoch: the E2E state
        starts again, the runs are broken); a refused one sets :attr:`auth_error`."""
        if self.verifier.sync(data) is not None:
            self.auth_error = True
            self.errors += 1
            self.refuse("auth")
            return False
        self.receiver.resync()
        self._last = None
        self.enable_run = self.safe_run = 0
        return True

    def offer(self, data: bytes | bytearray) -> Command | None:
        """Steps 2–5 for one payload of the valve's ID; see the class doc."""
        self.reset_edge = False
        cls, use = self.receiver.classify(data)
        self.last_class = cls
        if cls in (FrameClass.CRC_ERROR, FrameClass.WRONG_LENGTH):
            self.errors += 1
            self.e2e_error = True
        if not use or cls not in ACCEPTED:
            self._last = None
            self.enable_run = self.safe_run = 0
            return None
        if self.verifier.verify(data) is not None:
            self.last_class = FrameClass.AUTH_ERROR
            self.auth_error = True
            self.errors += 1
            self.refuse("auth")
            return None
        raw = self.codec.unpack_raw(data)
        kind = None
        if any(data[i] & m for i, m in enumerate(self._unused)):
            kind = "reserved_bits"
        elif any(not lo <= r <= hi for r, (lo, hi) in zip(raw, self._raw_range,
                                                           strict=True)):
            kind = "out_of_range"
        if kind is not None:
            self.errors += 1
            self.refuse(kind)
            return None
        c = raw[1]  # the alive counter (checked by the DBC layout: CRC, then Counter)
        step = self._last is not None and ((c - self._last) & 0x0F) == 1
        self._last = c
        i_en, i_rs, i_v = self._iv
        enable, reset = raw[i_en] == 1, raw[i_rs] == 1
        safe = not enable and raw[i_v] == self._neutral_raw
        self.enable_run = (self.enable_run + 1 if step else 1) if enable else 0
        if safe and reset:
            self.reset_edge = step and self.safe_run >= self.reset_frames
            self.safe_run = 0  # a held bit is no edge: the next reset needs a new run
        elif safe:
            self.safe_run = self.safe_run + 1 if step else 1
        else:
            self.safe_run = 0
        return Command(enable, reset, raw[i_v] * self.codec.signals[i_v].scale +
                       self.codec.signals[i_v].offset)

    @property
    def armed(self) -> bool:
        """The last valid commands are :attr:`arm_frames` ENABLE commands in a row."""
        return self.enable_run >= self.arm_frames


def _ceil(v: float) -> int:
    r = round(v)
    return r if abs(v - r) < 1e-6 or r > v else r + 1


def _floor(v: float) -> int:
    r = round(v)
    return r if abs(v - r) < 1e-6 or r < v else r - 1
