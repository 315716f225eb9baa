"""What a HIL session reports: :class:`HilResult` (``pendhil hil --json``) and the words
that explain a watchdog trip."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .watchdog import SafetyEvent


@dataclass
class HilResult:
    """What ``pendhil hil --json`` prints (stable keys first)."""

    balanced: bool
    lateness_us: dict[str, float | None]
    latency_us: dict[str, float | None]
    overruns: int
    frames: dict[str, int]
    safety_events: list[dict[str, object]]
    safe_state_reached_s: float | None
    extra: dict[str, Any] = field(default_factory=dict)
    #: arrays of the run (not in the JSON): t (N), X (N×6 plant truth), u (N, V) — every
    #: cycle up to ``RunnerTiming.exact_samples``, evenly decimated past it
    history: dict[str, Any] = field(default_factory=dict, repr=False)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"balanced": self.balanced, "lateness_us": self.lateness_us,
                             "latency_us": self.latency_us, "overruns": self.overruns,
                             "frames": self.frames, "safety_events": self.safety_events,
                             "safe_state_reached_s": self.safe_state_reached_s}
        d.update(self.extra)
        return d


def percentiles_us(values: Sequence[float], keys: Sequence[str]) -> dict[str, float | None]:
    """Percentiles (``"p50"``, ``"p99"`` …) and ``"max"`` of the finite ``values`` (s), in
    µs; None for every key when there is no finite value."""
    a = np.asarray([v for v in values if math.isfinite(v)], dtype=float) * 1e6
    out: dict[str, float | None] = {}
    for k in keys:
        if a.size == 0:
            out[k] = None
        elif k == "max":
            out[k] = float(a.max())
        else:
            out[k] = float(np.percentile(a, float(k[1:])))
    return out


@dataclass(frozen=True)
class StallView:
    """How late the session ran around a trip (real time only), in s: the worst start
    lateness of the loop's recent cycles, the deadlines skipped, the rig thread's worst
    recent lateness and how long ago it last sent (0 without a virtual rig)."""

    worst_lateness: float
    skipped: int
    rig_late: float
    rig_silent: float
    has_rig: bool
    fifo: bool


def stall_text(ev: SafetyEvent, stall: StallView, ts: float) -> str:
    """The words for a host or process stall around a trip at period ``ts`` (s), "" when
    the session kept time; sets ``ev.host_stall`` when it did not — the usual cause of a
    trip on a loaded machine."""
    s = stall
    if not (s.worst_lateness > 0.5 * ts or s.skipped or s.rig_late > 0.5 * ts
            or s.rig_silent > 1.5 * ts):
        return ""
    ev.host_stall = True
    rig_txt = (f"the rig thread ran up to {s.rig_late * 1e3:.1f} ms late and last "
               f"sent {s.rig_silent * 1e3:.1f} ms ago" if s.has_rig else "")
    return (f"a stall (host or process) — the loop's cycles started up to "
            f"{s.worst_lateness * 1e3:.1f} ms late ({s.skipped} deadlines skipped)"
            f"{', ' if rig_txt else ''}{rig_txt} "
            f"(SCHED_FIFO {'on' if s.fifo else 'off'}; a real rig would go safe too)")
