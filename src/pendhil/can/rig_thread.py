"""The real-time thread of the :class:`~pendhil.can.virtual_rig.VirtualRig`: its cycles on
the wall clock, two phases each, missed periods caught up."""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the rig calls in; only its type here
    from .virtual_rig import VirtualRig


def run_cycles(self: VirtualRig, t0: float, lead: float, k0: int) -> None:
    """The body of the VirtualRig's real-time thread: cycles on the wall clock until it
    is stopped (see :meth:`VirtualRig.start_realtime`)."""
    if self._thread_init is not None:
        self._thread_init()
    if self.rt_priority:
        try:  # like the rig's firmware: its cycle is not preempted by ordinary work
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
        except (AttributeError, OSError):
            pass
    dt = self.dt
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
        frames = self._compute(0.0, 1 + behind)
        k += behind
        deadline = t0 + k * dt - lead
        delay = deadline - perf()
        if delay > 0:
            sleep(delay)
        # how late this cycle ran: the later of its two phases (a stall in the first
        # shows there — the plant catches up and the send deadline moves on)
        late = perf() - deadline
        self.lateness.append(late if late > now - t_compute else now - t_compute)
        self._send_frames(frames)
        self.t_sent = perf()
        k += 1
