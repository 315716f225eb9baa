"""The real-time cycle scheduler: absolute 1 kHz deadlines on the wall clock, missed
deadlines skipped (never run back to back on old data), each cycle's timing measured into
the driven object's :class:`~.stats.CycleStats`, and the process's scheduling set up for
the run and restored after it. What it drives: :class:`RealtimeCycled`."""

from __future__ import annotations

import contextlib
import gc
import math
import sys
import time
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Protocol

from .schedule import Cycled
from .timing import RealtimeState, realtime_restore, realtime_setup, sleep_until, thread_setup

if TYPE_CHECKING:
    from .config import RunnerTiming


@contextlib.contextmanager
def _quiet_interpreter() -> Iterator[None]:
    """A short GIL switch interval and no cyclic garbage collection while the body runs:
    a gen-2 pass over the run's history stops every thread for milliseconds (reference
    counting still frees everything the loop allocates; collected once before)."""
    old_switch = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    gc_was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        sys.setswitchinterval(old_switch)
        gc.unfreeze()
        if gc_was_enabled:
            gc.enable()


class RealtimeCycled(Cycled, Protocol):
    """What the real-time scheduler drives: a :class:`~.schedule.Cycled` that also
    takes the process's real-time state, starts its own clock (and the threads that run
    on it) at ``t0``, hears each cycle's timing and the deadlines skipped after a stall."""

    @property
    def timing(self) -> RunnerTiming:
        """How the cycles keep their deadlines."""
        ...

    def enter_realtime(self, rt: RealtimeState) -> None:
        """The scheduling the process got for this run (before :meth:`begin`)."""

    def start_clock(self, t0: float, k0: int, thread_init: Callable[[], None]) -> None:
        """Session time 0 is ``time.perf_counter() == t0``; ``k0`` is the first cycle;
        a thread started for the run calls ``thread_init()`` first."""

    def after_cycle(self, k: int, t: float, lateness: float, cycle_time: float,
                    overrun: bool) -> None:
        """Cycle ``k`` at ``t`` started ``lateness`` s after its deadline, ``cycle_time``
        s after the previous one (NaN for the first) and ended ``overrun`` past the next
        deadline."""

    def skipped(self, missed: int) -> None:
        """``missed`` (> 0) deadlines were skipped after the last cycle (a stall)."""

    def finish(self) -> None:
        """After the last cycle of the run."""


def run_realtime(target: RealtimeCycled, k0: int, n: int) -> int:
    """Run ``n`` cycles of ``target`` from index ``k0`` at its period on the wall clock
    (the session clock continues: session time k·ts); timing per ``target.timing``.
    Returns the next cycle index."""
    ts = target.ts
    tm = target.timing
    stats = target.stats
    with _quiet_interpreter():
        rt = realtime_setup(tm.rt_priority, slice_ns=tm.slice_ns)
        target.enter_realtime(rt)
        slice_ns = tm.slice_ns

        def rig_thread_init() -> None:  # the rig node's thread: short slack and slice too
            thread_setup(slice_ns=slice_ns)
        try:
            perf = time.perf_counter
            target.begin()
            k = k0
            end_k = k + n
            t0 = perf() + 0.0005 - k * ts  # the session clock continues
            target.start_clock(t0, k, rig_thread_init)
            prev_start = math.nan
            spin, margin = tm.spin, tm.margin
            while k < end_k:
                deadline = t0 + k * ts
                start = sleep_until(deadline, margin, spin)
                lateness = start - deadline
                stats.current_lateness = lateness
                target.cycle(k, k * ts)
                end = perf()
                overrun = end > deadline + ts
                cycle = start - prev_start
                prev_start = start
                stats.lateness.append(lateness)
                stats.cycle_times.append(cycle)
                if overrun:
                    stats.overruns += 1
                target.after_cycle(k, k * ts, lateness, cycle, overrun)
                stats.cycles += 1
                if target.should_end(k * ts):
                    k += 1
                    break
                # deadlines already past are missed, not run back to back on old data
                missed = int((perf() - t0) / ts) - k
                k += 1 + max(0, missed)
                stats.skipped(max(0, missed))
                if missed > 0:
                    target.skipped(missed)
            target.finish()
            return k
        finally:
            realtime_restore()
