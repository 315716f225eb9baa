"""Waiting for absolute deadlines in a Python process shared with other threads.

:func:`sleep_until` sleeps (the GIL released) until ``spin`` before the deadline, then
polls the clock with ``time.sleep(0)`` between reads — each poll releases the GIL, so the
receive and rig threads keep running (a bare ``recv(0)`` or ``pass`` spin would starve
them: DESIGN.md §5). :func:`realtime_setup` asks for SCHED_FIFO when the process may use
it and shortens the timer slack (the kernel's default 50 µs makes every sleep late).
"""

from __future__ import annotations

import ctypes
import os
import time
from dataclasses import dataclass

_PR_SET_TIMERSLACK = 29


def sleep_until(deadline: float, spin: float = 0.0002) -> float:
    """Return at ``time.perf_counter() >= deadline`` (as close as we can); returns the
    time read when it returned."""
    perf = time.perf_counter
    now = perf()
    if deadline - now > spin:
        time.sleep(deadline - now - spin)
        now = perf()
    while now < deadline:
        time.sleep(0)
        now = perf()
    return now


@dataclass(frozen=True)
class RealtimeState:
    fifo: bool  # SCHED_FIFO granted
    priority: int
    timer_slack_ns: int | None
    reason: str  # why not, when not


def realtime_setup(priority: int = 50, slack_ns: int = 1000) -> RealtimeState:
    """SCHED_FIFO at ``priority`` for the calling thread when permitted (``priority`` ≤ 0:
    not asked for), and a timer slack of ``slack_ns``. Never raises: reports what it got."""
    slack: int | None = None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_TIMERSLACK, ctypes.c_ulong(slack_ns), 0, 0, 0) == 0:
            slack = slack_ns
    except (OSError, AttributeError):
        pass
    if priority <= 0:
        return RealtimeState(False, 0, slack, "not requested")
    if not hasattr(os, "sched_setscheduler"):
        return RealtimeState(False, 0, slack, "no sched_setscheduler on this platform")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return RealtimeState(False, 0, slack, f"SCHED_FIFO refused: {exc.strerror or exc}")
    return RealtimeState(True, priority, slack, "")


def realtime_restore() -> None:
    """Back to SCHED_OTHER (no-op when that is what we have)."""
    try:
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass
