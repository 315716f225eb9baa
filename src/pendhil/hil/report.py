"""What a HIL session amounts to: :func:`session_result` builds the
:class:`~.result.HilResult` from the session's counters (:class:`~.stats.CycleStats`)
and what the runner knows at the end (:class:`SessionFacts`: values, not the runner)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..can.e2e import FrameClass
from ..stream import BoundedTrace
from .result import HilResult, percentiles_us
from .stats import CycleStats
from .timing import RealtimeState
from .watchdog import SafetyEvent


@dataclass(frozen=True)
class SessionFacts:
    """What the result says beyond the counters, as the runner hands it over.

    ``trace``: every cycle, flushed — the plant truth, or the estimate x̂ when there is
    no plant truth (an external rig: ``external``); ``frame_counts``: the
    controller side's link and frame counts
    (:meth:`~pendhil.can.controller_node.ControllerNode.frame_counts`);
    ``faults``/``fault_bus``: the fault injector's summary and stats (None: no injector);
    ``rig``/``rig_lateness_us``: the in-process rig's summary and, in real time, its
    thread's wake-up lateness percentiles (None: no in-process rig); ``waits_expired``:
    lock-step waits for an external rig's frames that timed out."""

    lockstep: bool
    external: bool
    profile: str
    interface: str
    ts: float
    metrics_options: Mapping[str, Any]
    trace: BoundedTrace
    t_safe: float | None
    invalid_since: float | None
    events: Sequence[SafetyEvent]
    rt: RealtimeState | None
    frame_counts: Mapping[str, Any]
    faults: list[dict[str, Any]] | None
    fault_bus: dict[str, Any] | None
    rig: dict[str, Any] | None
    rig_lateness_us: dict[str, Any] | None
    waits_expired: int


def session_result(stats: CycleStats, f: SessionFacts) -> HilResult:
    """The result of the whole session so far: metrics of the plant truth (exact up to
    ``timing.exact_samples`` cycles, streamed past it; with an external rig, of the
    estimate, kept whole), link and frame counts, timing percentiles (real
    time), the rig's and the fault injector's counters, the history arrays (the plant
    truth's, or with an external rig the estimate's)."""
    balanced = False
    metrics: dict[str, Any] = {}
    # the plant truth's or (external rig) the estimate's: exact up to
    # timing.exact_samples cycles, streamed past it
    if f.trace.n:
        try:
            metrics = f.trace.metrics()
            balanced = bool(metrics.get("balanced", False)) and f.t_safe is None
        except Exception as exc:  # noqa: BLE001 - metrics must not lose the run
            metrics = {"error": str(exc)}
    counts = dict(f.frame_counts)
    frames = {k: counts.pop(k) for k in list(counts) if k not in
              ("lost", "late", "sent", "send_errors", "bus_errors")}
    # lock-step has no wall-clock timing to speak of: the keys stay, the values are null
    lat_keys, ltc_keys = ("p50", "p99", "max"), ("p50", "p99")
    lat = (percentiles_us((), lat_keys) if f.lockstep
           else stats.lateness.percentiles_us(lat_keys))
    ltc = (percentiles_us((), ltc_keys) if f.lockstep
           else stats.latency.percentiles_us(ltc_keys))
    extra: dict[str, Any] = {
        "mode": "lockstep" if f.lockstep else "realtime",
        "profile": f.profile, "interface": f.interface,
        "cycles": stats.cycles, "missed_deadlines": stats.missed, "ts": f.ts,
        "link": counts,
        "invalid_since_s": f.invalid_since,
        "stalls_1ms": stats.lateness.above[1e-3],
        "stalls_3ms": stats.lateness.above[3e-3],
        "first_seen_s": {FrameClass(c).name.lower(): t
                         for c, t in sorted(stats.first_class.items())},
        "rt": None if f.rt is None else {"fifo": f.rt.fifo,
                                         "reason": f.rt.reason,
                                         "slice_ns": f.rt.slice_ns,
                                         "timer_slack_ns": f.rt.timer_slack_ns},
        "faults": f.faults if f.faults is not None else [],
        "fault_bus": f.fault_bus,
        "rig": f.rig,
        "metrics": metrics,
    }
    if f.rig_lateness_us is not None:  # the rig thread's wake-ups
        extra["rig_lateness_us"] = f.rig_lateness_us
    if f.external:
        extra["rig_mode"] = "external"
        extra["metrics_source"] = "estimate"
        extra["lockstep_waits_expired"] = f.waits_expired if f.lockstep else None
    hist: dict[str, Any] = {}
    if f.trace.n:  # every cycle up to the bound, evenly decimated past it
        a = f.trace.arrays()
        hist = {"t": a["t"], "X": a["X"], "u": a["u"]}
    return HilResult(balanced, lat, ltc, stats.overruns, frames,
                     [e.to_dict() for e in f.events], f.t_safe, extra, hist)
