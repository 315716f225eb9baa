"""What a scheduler drives, and the lock-step scheduler.

A scheduler owns the session's cycle index and its timing; what it drives owns the work
of one cycle. Both schedulers — lock-step (:func:`run_lockstep`: virtual time, one cycle
after the other) and real time (:func:`~.realtime.run_realtime`: absolute deadlines on
the wall clock) — call ``cycle(k, t)`` on a :class:`Cycled` for cycle ``k`` at session
time ``t = k·ts`` (s), count it in its :class:`~.stats.CycleStats` and ask
``should_end(t)`` after it. :class:`~.runner.HilRunner` is the one implementation in
pendhil; a test may drive its own.
"""

from __future__ import annotations

from typing import Protocol

from .stats import CycleStats


class Cycled(Protocol):
    """One cycle at a time (session time ``t = k·ts``, s)."""

    @property
    def ts(self) -> float:
        """The cycle period (s)."""
        ...

    @property
    def stats(self) -> CycleStats:
        """The counters the scheduler adds each cycle to."""
        ...

    def begin(self) -> None:
        """Before the first cycle of a run (idempotent across runs)."""

    def cycle(self, k: int, t: float) -> None:
        """Run cycle ``k`` at session time ``t`` (s)."""

    def should_end(self, t: float) -> bool:
        """After the cycle at ``t``: end the run now (before its duration)."""
        ...


def run_lockstep(target: Cycled, k0: int, n: int) -> int:
    """Run ``n`` cycles of ``target`` from index ``k0`` in virtual time, one after the
    other; returns the next cycle index (``k0 + n``, or earlier when ``should_end``)."""
    ts = target.ts
    stats = target.stats
    target.begin()
    for k in range(k0, k0 + n):
        t = k * ts
        target.cycle(k, t)
        stats.cycles += 1
        if target.should_end(t):
            return k + 1
    return k0 + n
