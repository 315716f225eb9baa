"""What a HIL runner's session amounts to: :func:`session_result` builds the
:class:`~.result.HilResult` from the runner's histories and counters."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..can.e2e import FrameClass
from ..metrics import response_metrics
from .result import HilResult, percentiles_us

if TYPE_CHECKING:  # the runner calls in; only its type here
    from .runner import HilRunner


def _estimate_metrics(self: HilRunner) -> tuple[dict[str, Any], bool]:
    """Metrics of the estimate x̂ (no plant truth: an external rig), balanced as for
    the plant truth; the command is what the valve was sent."""
    t = np.asarray([r[0] for r in self.est_hist])
    X = np.asarray([r[1] for r in self.est_hist], dtype=float)[:, :6]
    u = np.nan_to_num(np.asarray([r[2] for r in self.est_hist], dtype=float))
    try:
        metrics = response_metrics(t, X, u, **self.metrics_options)
    except Exception as exc:  # noqa: BLE001 - metrics must not lose the run
        return {"error": str(exc)}, False
    return metrics, bool(metrics.get("balanced", False)) and self.t_safe is None


def session_result(self: HilRunner) -> HilResult:
    """The result of the whole session so far: metrics of the plant truth (exact up to
    ``timing.exact_samples`` cycles, streamed past it; with an external rig, of the
    estimate, kept whole), link and frame counts, timing percentiles (real
    time), the rig's and the fault injector's counters, the history arrays."""
    balanced = False
    metrics: dict[str, Any] = {}
    self._flush_hist()
    if self.trace.n:  # exact up to timing.exact_samples cycles, streamed past it
        try:
            metrics = self.trace.metrics()
            balanced = bool(metrics.get("balanced", False)) and self.t_safe is None
        except Exception as exc:  # noqa: BLE001 - metrics must not lose the run
            metrics = {"error": str(exc)}
    elif self.est_hist:
        metrics, balanced = _estimate_metrics(self)
    counts = self.can_rig.frame_counts()
    frames = {k: counts.pop(k) for k in list(counts) if k not in
              ("lost", "late", "sent", "send_errors", "bus_errors")}
    # lock-step has no wall-clock timing to speak of: the keys stay, the values are null
    lat_keys, ltc_keys = ("p50", "p99", "max"), ("p50", "p99")
    lat = (percentiles_us((), lat_keys) if self.lockstep
           else self.lateness.percentiles_us(lat_keys))
    ltc = (percentiles_us((), ltc_keys) if self.lockstep
           else self.latency.percentiles_us(ltc_keys))
    extra: dict[str, Any] = {
        "mode": "lockstep" if self.lockstep else "realtime",
        "profile": self.profile.name, "interface": self.profile.interface,
        "cycles": self.cycles, "missed_deadlines": self.missed, "ts": self.ts,
        "link": counts,
        "invalid_since_s": self.invalid_since,
        "stalls_1ms": self.lateness.above[1e-3],
        "stalls_3ms": self.lateness.above[3e-3],
        "first_seen_s": {FrameClass(c).name.lower(): t
                         for c, t in sorted(self.first_class.items())},
        "rt": None if self.rt is None else {"fifo": self.rt.fifo,
                                            "reason": self.rt.reason,
                                            "slice_ns": self.rt.slice_ns,
                                            "timer_slack_ns": self.rt.timer_slack_ns},
        "faults": self.fault_bus.summary() if self.fault_bus is not None else [],
        "fault_bus": self.fault_bus.stats() if self.fault_bus is not None else None,
        "rig": self.vrig.summary() if self.vrig is not None else None,
        "metrics": metrics,
    }
    if not self.lockstep and self.vrig is not None:  # the rig thread's wake-ups
        extra["rig_lateness_us"] = self.vrig.lateness.percentiles_us(("p50", "p99", "max"))
    if self.external:
        extra["rig_mode"] = "external"
        extra["metrics_source"] = "estimate"
        extra["lockstep_waits_expired"] = self.can_rig.waits_expired if self.lockstep else None
    hist: dict[str, Any] = {}
    if self.trace.n:  # every cycle up to the bound, evenly decimated past it
        a = self.trace.arrays()
        hist = {"t": a["t"], "X": a["X"], "u": a["u"]}
    return HilResult(balanced, lat, ltc, self.overruns, frames,
                     [e.to_dict() for e in self.events], self.t_safe, extra, hist)
