"""The real-time cycle scheduler of the HIL runner: absolute 1 kHz deadlines on the wall
clock, the rig thread started alongside, missed deadlines skipped (never run back to back
on old data) and the process's scheduling set up for the run and restored after it."""

from __future__ import annotations

import contextlib
import gc
import math
import sys
import time
from collections.abc import Iterator
from typing import TYPE_CHECKING

from .timing import realtime_restore, realtime_setup, sleep_until, thread_setup

if TYPE_CHECKING:  # the runner calls in (this is its real-time half); only its type here
    from .runner import HilRunner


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


def run_realtime(runner: HilRunner, n: int) -> None:
    """Run ``n`` cycles of ``runner`` at its period on the wall clock, continuing the
    session clock (``runner._k``); timing per :attr:`HilRunner.timing`."""
    ts = runner.ts
    tm = runner.timing
    with _quiet_interpreter():
        runner.rt = realtime_setup(tm.rt_priority, slice_ns=tm.slice_ns)
        # a receive thread (threaded_rx only) and the rig node one step below the loop;
        # without a receive thread the listener runs in the loop's own thread and must
        # not lower it
        if runner.rt.fifo and runner.can_rig.threaded:
            runner.can_rig.listener.rt_priority = tm.rt_priority - 1
        slice_ns = tm.slice_ns

        def rig_thread_init() -> None:  # the rig node's thread: short slack and slice too
            thread_setup(slice_ns=slice_ns)
        try:
            vrig = runner.vrig
            perf = time.perf_counter
            runner._begin()
            k = runner._k
            end_k = k + n
            t0 = perf() + 0.0005 - k * ts  # the session clock continues
            runner.clock.t0 = t0
            if vrig is not None:
                vrig.start_realtime(t0, tm.rig_lead,
                                    tm.rt_priority - 1 if runner.rt.fifo else 0, k0=k + 1,
                                    thread_init=rig_thread_init)
            prev_start = math.nan
            wd = runner.watchdog
            record_every = max(1, int(tm.record_every))
            spin, margin = tm.spin, tm.margin
            while k < end_k:
                deadline = t0 + k * ts
                start = sleep_until(deadline, margin, spin)
                lateness = start - deadline
                runner._cycle_lateness = lateness
                runner.check_rig(k * ts)  # a dead rig thread: safe state in this cycle
                runner._cycle(k, k * ts, start - t0)
                end = perf()
                overrun = end > deadline + ts
                cycle = start - prev_start
                prev_start = start
                runner.lateness.append(lateness)
                runner.cycle_times.append(cycle)
                lat = runner.cycle_latency
                if overrun:
                    runner.overruns += 1
                ev = wd.check_overrun(k * ts, overrun)
                if ev is not None:
                    runner._tripped(ev)
                    runner.loop.enter_safe()  # sends SAFE now
                    if runner.t_safe is None:
                        runner.t_safe = runner.can_rig.t_send
                if runner.recorder is not None:
                    runner.recorder.timing(k * ts, lateness,
                                         cycle if math.isfinite(cycle) else 0.0, lat, overrun)
                # every cycle: ~4 frames (≈ 10 µs), after the command is out — in bursts of
                # 16 cycles (~50 frames) they put 30–50 µs into one cycle
                if k % record_every == 0:
                    runner._record_frames()
                runner.cycles += 1
                if runner.should_end(k * ts):
                    k += 1
                    break
                # deadlines already past are missed, not run back to back on old data
                missed = int((perf() - t0) / ts) - k
                k += 1 + max(0, missed)
                runner._missed_recent.append(max(0, missed))
                if missed > 0:
                    runner.missed += missed
                    runner._predict_through(missed)
            runner._record_frames()
            runner._k = k
        finally:
            realtime_restore()
