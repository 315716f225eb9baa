"""The counters of a HIL session as one object: what the schedulers measure per cycle
(lateness, cycle times, overruns, skipped deadlines) and what the runner counts (the
sensor-to-command latency, the first frame of each non-OK class). The runner and the
schedulers write them, the diagnosis and the session result read them; no one reaches
into another's state for a number.

Units: seconds throughout (the result turns them into µs percentiles).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from ..stream import TimingSamples


@dataclass
class CycleStats:
    """Per-cycle timing and counts of one session (bounded memory however long it runs:
    :class:`~pendhil.stream.TimingSamples` is exact up to ``bound`` samples)."""

    #: real time: how late each cycle started after its deadline (s), with the counts
    #: above 1 ms and 3 ms (stalls)
    lateness: TimingSamples
    #: real time: start-to-start time of consecutive cycles (s)
    cycle_times: TimingSamples
    #: sensor-to-command latency (s): from a new sample's time to the valve frame sent
    latency: TimingSamples
    cycles: int = 0  #: cycles run
    overruns: int = 0  #: cycles that ended after the next deadline
    missed: int = 0  #: deadlines skipped after a stall (real time)
    #: lateness of the cycle being run (real time, s): a diagnosis during the cycle sees it
    current_lateness: float = 0.0
    #: deadlines skipped in each of the last cycles (real time)
    missed_recent: deque[int] = field(default_factory=lambda: deque(maxlen=8))
    #: frame class → session time (s) it was first received (non-OK classes only)
    first_class: dict[int, float] = field(default_factory=dict)

    @classmethod
    def bounded(cls, bound: int) -> CycleStats:
        """Counters whose timing samples are exact up to ``bound`` cycles."""
        return cls(lateness=TimingSamples(bound=bound, thresholds=(1e-3, 3e-3)),
                   cycle_times=TimingSamples(bound=bound),
                   latency=TimingSamples(bound=bound))

    def skipped(self, missed: int) -> None:
        """A cycle after which ``missed`` (≥ 0) deadlines were skipped."""
        self.missed_recent.append(missed)
        self.missed += missed
