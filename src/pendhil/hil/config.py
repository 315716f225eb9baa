"""The options of a HIL runner, as frozen dataclasses: how the loop keeps time
(:class:`RunnerTiming`) and what links it to the rig (:class:`LinkConfig`)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ..can.faults import Fault
from ..can.virtual_rig import CMD_TIMEOUT
from ..stream import EXACT_SAMPLES


@dataclass(frozen=True)
class RunnerTiming:
    """How the real-time loop keeps its deadlines (the defaults are what ``pendhil hil``
    runs; ``benchmarks/hil_timing.py`` varies them). Lock-step ignores all but none.

    ``margin``/``spin``: :func:`~.timing.sleep_until` sleeps to ``margin`` s before the
    deadline, then polls, spinning the last ``spin`` s; ``slice_ns``: the fair scheduler
    slice asked for (ns); ``rt_priority``: SCHED_FIFO priority asked for (0: do not ask);
    ``record_every``: hand the CAN frames to the recorder every this many cycles;
    ``rig_lead``: how long (s) before the loop's deadline the virtual rig sends;
    ``threaded_rx``: a python-can Notifier thread receives instead of the loop's drain;
    ``exact_samples``: cycles kept exactly for the result's arrays, metrics and timing
    percentiles (past it: decimated arrays, streamed metrics, histogram percentiles —
    ``pendhil.stream``; memory stays bounded however long the session runs).

    ``status_timeout`` (s): a RigStatus (the rig's heartbeat, every 10 ms) older than this
    trips ``status-timeout`` (None: 3.5 status cycles = 35 ms, right for a real host; an
    emulated one, e.g. the qemu VM of the vcan tier, needs more). ``lockstep_wait`` (s):
    lock-step over a bus that delivers asynchronously — how long a cycle waits for the
    rig's frames (None: 5 ms for the rig thread in this process, 1 s for a rig in another
    process, where a wait that expires means the rig went silent).
    """

    margin: float = 1e-4
    spin: float = 2e-5
    slice_ns: int = 100_000
    rt_priority: int = 50
    record_every: int = 1
    rig_lead: float = 0.00015
    threaded_rx: bool = False
    exact_samples: int = EXACT_SAMPLES
    status_timeout: float | None = None
    lockstep_wait: float | None = None


@dataclass(frozen=True)
class LinkConfig:
    """The link between loop and rig: ``lockstep`` (deterministic, the rig answers within
    the cycle) or real time; injected ``faults`` (seeded by ``seed``); ``max_age`` (s) the
    oldest sample the ControllerNode accepts (None: its default); the rig's own command timeout
    ``cmd_timeout`` (s); ``rig_options``: further keyword arguments of the VirtualRig."""

    lockstep: bool = False
    faults: Sequence[Fault] = ()
    seed: int = 0
    max_age: float | None = None
    cmd_timeout: float = CMD_TIMEOUT
    rig_options: Mapping[str, Any] = field(default_factory=dict)
