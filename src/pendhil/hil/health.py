"""``SafetyLog``: a HIL session's safety events — every watchdog trip diagnosed in words,
kept and recorded — and the rig's health checked once per cycle (a dead in-process rig
thread, its latched evidence, an unconfirmed RigStatus fault)."""

from __future__ import annotations

import math
import time

from ..can.controller_node import ControllerNode
from ..can.virtual_rig import VirtualRig
from ..loop import Recorder
from .result import StallView, stall_text
from .stats import CycleStats
from .timing import RealtimeState
from .watchdog import SafetyEvent, Watchdog


class SafetyLog:
    """The trips of ``watchdog`` over ``node`` (the controller's side of the bus) with the
    in-process rig ``vrig`` (None: the rig is another process or a real node), at period
    ``ts`` (s).

    ``events``: the trips so far; ``invalid_since``: the start (session time, s) of the
    invalid streak that tripped; ``recorder``: where events go (None: kept only); ``rt``:
    the real-time scheduling the run got (None in lock-step and before a real-time run) —
    with ``stats`` (the session's counters) it tells a host stall from a rig failure.
    """

    def __init__(self, node: ControllerNode, watchdog: Watchdog, vrig: VirtualRig | None,
                 stats: CycleStats, ts: float, lockstep: bool) -> None:
        self.node = node
        self.watchdog = watchdog
        self.vrig = vrig
        self.stats = stats
        self.ts = ts
        self.lockstep = lockstep
        self.events: list[SafetyEvent] = []
        self.invalid_since: float | None = None
        self.recorder: Recorder | None = None
        self.rt: RealtimeState | None = None
        self._failure_recorded = False
        self._unconfirmed: str | None = None  # the last unconfirmed-status text recorded
        self._evidence_recorded = 0  # the in-process rig's evidence entries recorded

    def tripped(self, ev: SafetyEvent) -> None:
        """A watchdog trip: diagnosed, kept and recorded (the caller enters the safe
        state)."""
        detail = self.diagnose(ev)
        if detail:
            ev.message = f"{ev.message}: {detail}"
        self.events.append(ev)
        if self.watchdog.first_invalid_t is not None:
            self.invalid_since = self.watchdog.first_invalid_t
        if self.recorder is not None:
            self.recorder.event(ev.t, "error", f"safety.{ev.reason}", ev.message)

    def diagnose(self, ev: SafetyEvent) -> str:
        """Why the trip happened, in words: a dead rig thread ("rig failure at rig time …",
        never a host stall), the sensor samples' ages for a stale trip, the heartbeat's for
        a status timeout and — in real time — whether the host or the process stalled
        (:func:`~.result.stall_text`)."""
        parts = []
        vrig = self.vrig
        failure = vrig.realtime.failure if vrig is not None else None
        if failure is not None:
            # the rig node died: that is the cause, whatever the trip (stale, heartbeat,
            # rig-failure) — not a host stall; its traceback goes into the session's events
            ev.host_stall = False
            self.record_rig_failure()
            text = f"rig failure at rig time {failure.t:.3f} s: {failure.message}"
            if ev.reason == "rig-failure":
                return text
            return "; ".join(p for p in (self.why_stale(ev), text) if p)
        why = self.why_stale(ev)
        if why:
            parts.append(why)
        if not self.lockstep and self.rt is not None:
            n = self.watchdog.config.stale_cycles + 1
            rt = vrig.realtime if vrig is not None else None
            # a rig thread still stalled has not recorded its lateness yet: how long ago
            # did it last send?
            stall = StallView(
                worst_lateness=max([*self.stats.lateness.recent(n),
                                    self.stats.current_lateness]),
                skipped=sum(self.stats.missed_recent),
                rig_late=max(rt.lateness.recent(n), default=0.0) if rt else 0.0,
                rig_silent=(time.perf_counter() - rt.t_sent
                            if rt is not None and math.isfinite(rt.t_sent) else 0.0),
                has_rig=vrig is not None, fifo=self.rt.fifo)
            text = stall_text(ev, stall, self.ts)
            if text:
                parts.append(text)
        return "; ".join(parts)

    def why_stale(self, ev: SafetyEvent) -> str:
        """The controller node's words for a stale, status-timeout or second-sender trip
        ("" for the others)."""
        node = self.node
        if ev.reason == "stale":
            return node.staleness()
        if ev.reason == "status-timeout":
            return node.status_staleness()
        if ev.reason == "second-sender":
            f = node.second_sender()
            if f is not None:
                return (f"first at t = {f[0]:.4f} s, ID 0x{f[1]:03X}, data {f[2].hex()} "
                        f"({node.listener.foreign_count} such frames so far)")
        return ""

    def record_rig_failure(self) -> None:
        """The rig thread's failure (with its traceback) as a session event, once."""
        failure = self.vrig.realtime.failure if self.vrig is not None else None
        if failure is None or self._failure_recorded:
            return
        self._failure_recorded = True
        if self.recorder is not None:
            self.recorder.event(**failure.event())

    def check_rig(self, t: float) -> bool:
        """Once per cycle at session time ``t`` (s): a dead rig thread trips
        ``rig-failure`` — True: the caller enters the safe state at once; the rig node's
        latched evidence (CmdAuthError, SecondSender) is recorded once each; a RigStatus
        fault not yet confirmed (:meth:`ControllerNode.unconfirmed_status`) is recorded as
        a warning event each time its text changes."""
        vrig = self.vrig
        rec = self.recorder
        trip = False
        if vrig is not None and vrig.realtime.failure is not None and \
                self.watchdog.tripped is None:
            ev = self.watchdog.trip(t, "rig-failure", "the virtual rig's thread died")
            if ev is not None:
                self.tripped(ev)
                trip = True
        if vrig is not None and len(vrig.evidence) > self._evidence_recorded:
            for t_e, fid, data, why in vrig.evidence[self._evidence_recorded:]:
                if rec is not None:
                    rec.event(t, "error", "rig.evidence",
                              f"rig t = {t_e:.3f} s: {why} (ID 0x{fid:03X}, data "
                              f"{data.hex()})")
            self._evidence_recorded = len(vrig.evidence)
        text = self.node.unconfirmed_status()
        if text != self._unconfirmed:
            self._unconfirmed = text
            if text is not None and rec is not None:
                rec.event(t, "warning", "rig.unconfirmed-status", text)
        return trip
