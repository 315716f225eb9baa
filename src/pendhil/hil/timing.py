"""Waiting for absolute deadlines in a Python process shared with other threads and users.

What decides the lateness of a 1 kHz Python loop on Linux without real-time priority
(measured on the 2-core VM of this project, ``benchmarks/hil_timing.py``; drivers/README.md
has the table):

* **the scheduler's slice** — under load the CFS/EEVDF scheduler lets a busy task finish
  its slice (1.4 ms by default on 2 CPUs) before a woken task runs. Since Linux 6.12 a
  task may ask for a shorter slice for itself (``sched_setattr`` with ``sched_runtime``,
  SCHED_OTHER, no privilege needed): a woken task with a short slice has an earlier
  virtual deadline and preempts at once. :func:`set_fair_slice` — the largest single
  effect (p99 of a bare sleep loop under load ≈ 700–1200 µs → 50–70 µs);
* **timer slack** — the kernel may defer a sleeping thread's wake-up by its slack (50 µs
  for normal threads); :func:`set_timer_slack` sets it to 1 µs (``PR_SET_TIMERSLACK``,
  per thread, no privilege);
* the wake-up itself costs 30–60 µs in this VM, so :func:`sleep_until` sleeps to
  ``margin`` before the deadline, polls with ``time.sleep(0)`` (each poll releases the GIL,
  so the rig and receive threads keep running: a bare ``recv(0)`` spin would starve them)
  and spins on ``perf_counter`` only for the last ``spin`` µs (holding the GIL
  that long is harmless: every other thread of the session is idle then).

:func:`thread_setup` applies slack and slice to the calling thread (each thread has its
own: the loop and the virtual rig's thread call it); :func:`realtime_setup` adds
SCHED_FIFO when the process may use it.
"""

from __future__ import annotations

import ctypes
import os
import struct
import time
from dataclasses import dataclass

_PR_SET_TIMERSLACK = 29
_SYS_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274, "armv7l": 380, "riscv64": 274}
#: A slice requested from the fair scheduler (ns): the kernel clamps to 0.1 … 100 ms.
DEFAULT_SLICE_NS = 100_000
DEFAULT_SLACK_NS = 1_000

try:
    _libc: ctypes.CDLL | None = ctypes.CDLL(None, use_errno=True)
except OSError:  # pragma: no cover - not a POSIX libc
    _libc = None


def sleep_until(deadline: float, margin: float = 2e-4, spin: float = 2e-5) -> float:
    """Return at ``time.perf_counter() >= deadline``; returns the time read then.

    Sleeps (GIL released) until ``margin`` s before the deadline, then polls the clock with
    ``time.sleep(0)`` until ``spin`` s before it, then spins on the clock."""
    perf = time.perf_counter
    now = perf()
    if deadline - now > margin:
        time.sleep(deadline - now - margin)
        now = perf()
    poll_until = deadline - spin
    while now < poll_until:
        time.sleep(0)
        now = perf()
    while now < deadline:
        now = perf()
    return now


def set_timer_slack(ns: int) -> bool:
    """Timer slack of the calling thread (ns; 0 = the default); True when the kernel took it."""
    if _libc is None or not hasattr(os, "sched_getscheduler"):
        return False
    try:
        return int(_libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(ns), 0, 0, 0)) == 0
    except AttributeError:
        return False


def set_fair_slice(ns: int) -> bool:
    """The calling thread's slice under SCHED_OTHER (ns; 0 = the kernel's default), its nice
    value kept. True when the kernel accepted it (kernels before 6.12 accept and ignore
    it); False where ``sched_setattr`` does not exist or the thread is not SCHED_OTHER."""
    nr = _SYS_SCHED_SETATTR.get(os.uname().machine) if hasattr(os, "uname") else None
    if _libc is None or nr is None:
        return False
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            return False
        nice = os.getpriority(os.PRIO_PROCESS, 0)  # per thread on Linux
    except (AttributeError, OSError):
        return False
    # struct sched_attr: size, policy, flags, nice, priority, runtime, deadline, period
    attr = ctypes.create_string_buffer(struct.pack("IIQiIQQQ", 48, 0, 0, nice, 0, ns, 0, 0),
                                       48)
    return int(_libc.syscall(nr, 0, attr, 0)) == 0


@dataclass(frozen=True)
class ThreadTiming:
    """What :func:`thread_setup` got for one thread."""

    timer_slack_ns: int | None  # None: not settable
    slice_ns: int | None  # None: not settable


def thread_setup(slack_ns: int = DEFAULT_SLACK_NS,
                 slice_ns: int = DEFAULT_SLICE_NS) -> ThreadTiming:
    """Short timer slack and a short scheduler slice for the calling thread (no privilege
    needed; ``slice_ns`` 0 leaves the slice alone). Never raises."""
    slack = slack_ns if set_timer_slack(slack_ns) else None
    sl = slice_ns if slice_ns > 0 and set_fair_slice(slice_ns) else None
    return ThreadTiming(slack, sl)


def thread_restore() -> None:
    """Default timer slack and slice for the calling thread again."""
    set_timer_slack(0)
    set_fair_slice(0)


@dataclass(frozen=True)
class RealtimeState:
    fifo: bool  # SCHED_FIFO granted
    priority: int
    timer_slack_ns: int | None
    reason: str  # why not, when not
    slice_ns: int | None = None  # the fair scheduler's slice asked for (None: not set)


def realtime_setup(priority: int = 50, slack_ns: int = DEFAULT_SLACK_NS,
                   slice_ns: int = DEFAULT_SLICE_NS) -> RealtimeState:
    """For the calling thread: SCHED_FIFO at ``priority`` when permitted (``priority`` ≤ 0:
    not asked for); otherwise (or as well, for the time FIFO is refused) the short slice
    and timer slack of :func:`thread_setup`. Never raises: reports what it got."""
    tt = thread_setup(slack_ns, slice_ns)
    slack, sl = tt.timer_slack_ns, tt.slice_ns
    if priority <= 0:
        return RealtimeState(False, 0, slack, "not requested", sl)
    if not hasattr(os, "sched_setscheduler"):
        return RealtimeState(False, 0, slack, "no sched_setscheduler on this platform", sl)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return RealtimeState(False, 0, slack, f"SCHED_FIFO refused: {exc.strerror or exc}",
                             sl)
    return RealtimeState(True, priority, slack, "", None)


def realtime_restore() -> None:
    """Back to SCHED_OTHER with the default slice and timer slack (for the calling thread)."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass
    thread_restore()
