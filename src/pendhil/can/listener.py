"""The controller node's receive side: :class:`RigListener` classifies every frame and
keeps the newest accepted sample of each with its time reconstructed onto our clock.

A :class:`can.Listener`: every frame is classified with the E2E receiver of its ID
(:class:`~pendhil.can.e2e.FrameClass`); the newest accepted sample of each frame goes into
a one-slot mailbox (:class:`Slot`) with its receive time and the time the rig sampled it
(its SampleTime against the arrival time, :meth:`RigListener._transit_excess`). Frames
that are never a DBC frame (extended IDs, remote, error and FD frames) count as unknown.
It survives bus errors (``on_error`` counts them and returns), so a python-can
``Notifier`` thread keeps running.

Evidence, not single frames: a SampleTime that would move the transit baseline down must
be confirmed by :data:`CONFIRM_FRAMES` consecutive frames of that ID (one forged stamp
cannot make every later frame look late), and a frame counts as *held back* in the
diagnosis only when that many frames in a row were (``Slot.late_run``); a RigStatus
reporting a fault is confirmed by as many consecutive status frames
(:attr:`RigListener.status_run`).
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import can

from .contract import STATE_FAULT, WireContract
from .e2e import E2EReceiver, FrameClass

#: How fast the sender's and our clocks may drift apart before it looks like delay (s/s).
DRIFT = 1e-3

#: Fault bits of the rig status that put the controller in its safe state (CmdE2EError is
#: diagnostics: the rig keeps the last valid command until its own timeout).
SAFETY_FAULTS = ("EndStopNeg", "EndStopPos", "OverPressure", "CmdTimeout", "SensorFault",
                 "CmdAuthError", "SecondSender")
#: Consecutive frames of one ID (counters +1, each accepted) that make a piece of evidence
#: — a fault in RigStatus, a frame held back, a lower transit baseline — confirmed.
CONFIRM_FRAMES = 2


@dataclass(slots=True)
class Slot:
    """The newest accepted sample of one frame: decoded values, receive time (clock) and
    the time the sample was taken as far as the receiver can tell (``t_sample`` ≤
    ``t_rx``: earlier when the frame's SampleTime shows it spent longer on the way than
    the link's usual delay)."""

    values: tuple[float, ...]
    t_rx: float
    counter: int
    t_sample: float
    #: frames of this ID in a row (this one included) that arrived later than the
    #: link's baseline (> 0.5 ms): held back on the way once ≥ CONFIRM_FRAMES
    late_run: int = 0


@dataclass(slots=True)
class FrameStats:
    """Counts of one frame ID (or of all unknown IDs) per class, plus frames lost."""

    counts: list[int] = field(default_factory=lambda: [0] * len(FrameClass))

    def as_dict(self) -> dict[str, int]:
        return {c.name.lower(): self.counts[c] for c in FrameClass}


class RigListener(can.Listener):
    """Classifies every received frame and fills the per-frame mailboxes (thread-safe
    for one writer thread and one reader thread: each slot is replaced by one assignment).
    """

    def __init__(self, contract: WireContract, clock: Callable[[], float]) -> None:
        self.contract = contract
        #: s after which SampleTime wraps (from the DBC: 65.536 ms)
        self.stamp_wrap = contract.stamp_wrap
        self.clock = clock
        self._codecs = {c.frame_id: c for c in
                        (contract.encoder, contract.pressure, contract.status)}
        self.receivers: dict[int, E2EReceiver] = {i: c.receiver()
                                                  for i, c in self._codecs.items()}
        self.slots: dict[int, Slot | None] = dict.fromkeys(self._codecs)
        self.unknown = FrameStats()
        self.errors = 0
        self.last_error: BaseException | None = None
        #: (t, can_id, data, cls) of every frame, drained by the loop thread into the log
        self.log: deque[tuple[float, int, bytes, int]] = deque(maxlen=100_000)
        self.keep_log = True
        #: > 0: the receiving thread asks for SCHED_FIFO at this priority on its first frame
        self.rt_priority = 0
        #: take receive times from the frames' timestamps (wall clock, set by the bus or the
        #: kernel on arrival) instead of the time the listener saw them — for a wall-clock
        #: session clock when frames are drained once per cycle
        self.bus_timestamps = False
        #: frames that spent > 0.5 ms longer on the way than the link's baseline
        self.late = 0
        #: frame ID → (receive time, class) of the last frame not used (diagnostics)
        self.last_rejected: dict[int, tuple[float, int]] = {}
        #: frame ID → (index of its SampleTime signal, the stamp's resolution in s)
        self._stamp = {i: (c.roles["stamp"], c.signals[c.roles["stamp"]].scale)
                       for i, c in self._codecs.items() if "stamp" in c.roles}
        self._transit_base: dict[int, float] = {}
        self._transit_t: dict[int, float] = {}
        #: per ID: (frames in a row below the baseline, the highest of their d) — the
        #: baseline moves down only when CONFIRM_FRAMES frames in a row agree
        self._below: dict[int, tuple[int, float]] = {}
        self._late_run: dict[int, int] = {}
        self._status_id = contract.status.frame_id
        #: the IDs only this controller sends (valve, sync); such a frame received from
        #: the bus (``is_rx``; our own echo is not) is another sender's:
        #: (receive time, ID, data) of the first few, in :attr:`foreign`
        self._own_ids = frozenset((contract.valve.frame_id, contract.sync.frame_id))
        self.foreign: list[tuple[float, int, bytes]] = []
        self.foreign_count = 0
        si = contract.status.index
        self._unsafe_ix = (si["State"], tuple(si[n] for n in SAFETY_FAULTS))
        #: RigStatus frames in a row (counters +1) that each report a safety fault or state
        #: FAULT, ending with the newest; 0 when the newest reports none
        self.status_run = 0
        self._status_counter: int | None = None

    def on_message_received(self, msg: can.Message) -> None:
        t = self.clock()
        if self.bus_timestamps and msg.timestamp:
            # the bus's own receive stamp (wall clock): how long the frame waited for us
            waited = time.time() - msg.timestamp
            if 0.0 < waited < 1.0:
                t -= waited
        if self.rt_priority:  # first frame in the Notifier thread: raise its priority
            prio, self.rt_priority = self.rt_priority, 0
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
            except (AttributeError, OSError):
                pass
        fid = msg.arbitration_id
        data = msg.data
        codec = self._codecs.get(fid)
        if fid in self._own_ids and not msg.is_extended_id:
            if not msg.is_rx:  # our own frame echoed (receive_own_messages): not logged
                return
            self.foreign_count += 1
            if len(self.foreign) < 16:
                self.foreign.append((t, fid, bytes(data)))
            cls = FrameClass.AUTH_ERROR
            self.unknown.counts[cls] += 1
        elif codec is None or msg.is_extended_id or msg.is_remote_frame or \
                msg.is_error_frame or msg.is_fd:
            cls = FrameClass.UNKNOWN_ID
            self.unknown.counts[cls] += 1
        else:
            rx = self.receivers[fid]
            cls, use = rx.classify(data)
            if not use:
                self.last_rejected[fid] = (t, cls)
            if use:
                values = codec.decode(data)
                t_sample = t
                stamp = self._stamp.get(fid)
                if stamp is not None:
                    t_sample = t - self._transit_excess(fid, t, values[stamp[0]], stamp[1])
                if fid == self._status_id:
                    self._status_evidence(values, data[1] & 0x0F)
                self.slots[fid] = Slot(values, t, data[1] & 0x0F, t_sample,
                                       self._late_run.get(fid, 0))
            elif fid == self._status_id and cls is not FrameClass.REPEATED:
                self.status_run = 0  # a status frame not used breaks the run
                self._status_counter = None
        if self.keep_log:  # (a frame longer than 8 bytes is logged by its first 8)
            self.log.append((t, fid, bytes(data[:8]), int(cls)))

    def forget(self) -> None:
        """Forget every sample, the transit baselines and the status evidence (the session
        clock is about to start again: times taken on the old one mean nothing)."""
        self.slots = dict.fromkeys(self._codecs)
        self._transit_base.clear()
        self._transit_t.clear()
        self._below.clear()
        self._late_run.clear()
        self.status_run = 0
        self._status_counter = None

    def _transit_excess(self, fid: int, t: float, stamp: float, quantum: float = 0.0
                        ) -> float:
        """How much longer than usual this frame was on its way (s, ≥ 0).

        The sender's SampleTime (its clock, modulo 65.536 ms) against our receive time:
        d = (t − stamp) mod 65.536 ms is the transit time plus an unknown clock offset. The
        baseline is the smallest d seen, allowed to creep up by ``DRIFT`` per second so
        that clocks drifting apart (100 ppm is common) never look like delay. A frame
        held back (delay fault, a queue in an adapter) shows as d − baseline > 0. A coarse
        stamp (``quantum``: the Pressure frame's 256 µs) jitters d by up to one quantum, so
        only the excess beyond one quantum counts (a delay is seen up to one quantum short).
        """
        wrap = self.stamp_wrap
        d = (t - stamp) % wrap
        last = self._transit_t.get(fid)
        base = self._transit_base.get(fid)
        if base is None or last is None:
            base = d
        else:
            base = base + DRIFT * (t - last)
            if d < base:
                # lower than the baseline: a faster path or a stamp from the future — move
                # down only when CONFIRM_FRAMES frames in a row say so (a single forged
                # SampleTime must not make every later frame look late); a wrap of the
                # difference (d near 0 against a base near the wrap) likewise
                n, hi = self._below.get(fid, (0, -1.0))
                n, hi = n + 1, max(hi, d)
                if n >= CONFIRM_FRAMES or base - d < 2e-5:
                    base = hi if base - d >= 2e-5 else d
                    n, hi = 0, -1.0
                self._below[fid] = (n, hi)
            else:
                self._below.pop(fid, None)
        self._transit_base[fid] = base
        self._transit_t[fid] = t
        excess = d - base - quantum
        if excess > 0.5 * wrap or excess < 0.0:
            excess = 0.0
        if excess > 0.0005:
            self.late += 1
            self._late_run[fid] = self._late_run.get(fid, 0) + 1
        else:
            self._late_run[fid] = 0
        return excess

    def _status_evidence(self, values: tuple[float, ...], counter: int) -> None:
        """Extend or restart :attr:`status_run` with one accepted RigStatus frame."""
        i_state, i_bits = self._unsafe_ix
        unsafe = values[i_state] == STATE_FAULT or any(values[i] for i in i_bits)
        step = self._status_counter is not None and \
            ((counter - self._status_counter) & 0x0F) == 1
        self._status_counter = counter
        self.status_run = (self.status_run + 1 if step else 1) if unsafe else 0

    def on_error(self, exc: Exception) -> None:
        """Count the error and carry on (the Notifier thread keeps receiving)."""
        self.errors += 1
        self.last_error = exc

    def stop(self) -> None:
        pass

    def counts(self) -> dict[str, int]:
        """Frames per class over all IDs (lower-case class names)."""
        total = [0] * len(FrameClass)
        for rx in self.receivers.values():
            for i, n in enumerate(rx.counts):
                total[i] += n
        for i, n in enumerate(self.unknown.counts):
            total[i] += n
        return {c.name.lower(): total[c] for c in FrameClass}

    def lost(self) -> int:
        """Frames lost according to the counters (sum of gaps)."""
        return sum(rx.lost for rx in self.receivers.values())

