"""``RigThread``: a rig node's cycles on the wall clock, in a thread of their own.

The node (:class:`~.virtual_rig.VirtualRig`) knows one cycle's work and its frames; this
driver knows only when to do it: cycle k computes (receive, decide the valve, advance the
plant, sample and pack: :meth:`CycledNode.compute`) at ``t0 + (k−1)·dt + compute_at`` and
sends (:meth:`CycledNode.send_frames`) at ``t0 + k·dt − lead``, catching up missed periods.
An exception ends the thread and is kept in :attr:`RigThread.failure` with its traceback.
"""

from __future__ import annotations

import logging
import math
import os
import threading
import time
import traceback
from collections.abc import Callable
from typing import Generic, Protocol, TypeVar

from ..stream import TimingSamples
from .node import RigFailure

logger = logging.getLogger(__name__)

Frames = TypeVar("Frames")


class CycledNode(Protocol[Frames]):
    """What the driver needs of a rig node: its cycle (s), its time (s, for a failure's
    report), one cycle's work (``periods`` > 1: catching up after a stall) and the send."""

    dt: float
    time: float

    def compute(self, settle: float = 0.0, periods: int = 1) -> Frames: ...
    def send_frames(self, frames: Frames) -> None: ...


class RigThread(Generic[Frames]):
    """The real-time cycles of ``node`` (see the module doc).

    ``compute_at`` (s after the loop's deadline): when in the cycle the node receives the
    command and advances the plant; ``lateness``: each cycle's lateness (s, bounded
    however long the session runs: exact up to its bound, a histogram past it;
    ``recent(n)`` for diagnoses); ``t_sent``: ``time.perf_counter()`` when the thread last
    sent its frames; ``failure``: set when the thread died of an exception.
    """

    def __init__(self, node: CycledNode[Frames]) -> None:
        self.node = node
        self.compute_at = 0.5 * node.dt
        self.lateness = TimingSamples()
        self.t_sent = math.nan
        self.failure: RigFailure | None = None
        self.rt_priority = 0
        self._thread_init: Callable[[], object] | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()

    def forget_lateness(self) -> None:
        """Count the lateness from now on (a rig held until its first command: the wait
        for the controller is not lateness)."""
        self.lateness = TimingSamples()

    def start(self, t0: float, lead: float = 0.0003, rt_priority: int = 0, k0: int = 1,
              thread_init: Callable[[], object] | None = None) -> None:
        """Run cycles in a thread on the wall clock (``time.perf_counter`` seconds): cycle k
        computes at ``t0 + (k−1)·dt + compute_at`` and sends at ``t0 + k·dt − lead``, so the
        samples reach the controller ``lead`` before its own deadline ``t0 + k·dt`` and the
        rig's work stays out of the loop's. Missed periods are caught up (the plant
        advances with wall time; only the newest sample is sent). ``rt_priority`` > 0 asks
        for SCHED_FIFO for the thread (ignored when not permitted); ``k0`` is the first
        cycle index (a continued session); ``thread_init()`` runs first in the new thread
        (the HIL runner's timer slack and scheduler slice,
        :func:`pendhil.hil.timing.thread_setup`)."""
        self.rt_priority = rt_priority
        self._thread_init = thread_init
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, args=(t0, lead, k0), daemon=True,
                                        name="pendhil-virtual-rig")
        self._thread.start()

    def _run(self, t0: float, lead: float, k0: int) -> None:
        """The thread's body: the cycles of :meth:`_cycles`; an exception ends them and is
        kept with its traceback in :attr:`failure` (and logged), never lost."""
        try:
            self._cycles(t0, lead, k0)
        except BaseException as exc:  # the thread's last word: keep it for the runner
            t = self.node.time
            self.failure = RigFailure(t, f"{type(exc).__name__}: {exc}",
                                      traceback.format_exc(), exc)
            logger.error("virtual rig thread failed at rig time %.3f s: %s\n%s",
                         t, self.failure.message, self.failure.traceback)

    def _cycles(self, t0: float, lead: float, k0: int) -> None:
        """The cycles on the wall clock, two phases each, missed periods caught up, until
        stopped (see :meth:`start`)."""
        if self._thread_init is not None:
            self._thread_init()
        if self.rt_priority:
            try:  # like the rig's firmware: its cycle is not preempted by ordinary work
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
            except (AttributeError, OSError):
                pass
        node = self.node
        dt = node.dt
        k = k0
        perf = time.perf_counter
        sleep = time.sleep
        compute_at = self.compute_at
        # Two phases per cycle, so that the rig's Python work never overlaps the loop's
        # (one GIL: a thread that wakes while the other runs waits for it, and every
        # hand-over costs a wake-up — 40–60 µs here):
        # 1. at t0 + (k−1)·dt + compute_at (the loop's command for cycle k−1 is out):
        #    receive, decide the valve, advance the plant to k·dt, sample and pack —
        #    what lock-step does at t + 0.5·ts;
        # 2. at t0 + k·dt − lead: send the packed frames (the sample time of the wire).
        while not self._stop.is_set():
            t_compute = t0 + (k - 1) * dt + compute_at
            delay = t_compute - perf()
            if delay > 0:
                sleep(delay)
            now = perf()
            behind = max(0, int((now - t_compute) / dt))  # periods missed: catch up
            frames = node.compute(0.0, 1 + behind)
            k += behind
            deadline = t0 + k * dt - lead
            delay = deadline - perf()
            if delay > 0:
                sleep(delay)
            # how late this cycle ran: the later of its two phases (a stall in the first
            # shows there — the plant catches up and the send deadline moves on)
            late = perf() - deadline
            self.lateness.append(late if late > now - t_compute else now - t_compute)
            node.send_frames(frames)
            self.t_sent = perf()
            k += 1

    def alive(self) -> bool:
        """The thread runs (False before :meth:`start`, after :meth:`stop`, and after it
        died: then :attr:`failure` says why)."""
        return self._thread is not None and self._thread.is_alive()

    def stop(self) -> None:
        """Stop the thread (no-op when none runs); its failure, if any, stays in
        :attr:`failure`."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
