"""The 1 kHz hardware-in-the-loop runner: ControlLoop over a ControllerNode, watchdog, timing, log.

One cycle (period ``ts``, the valve frame's cycle time in the DBC):

1. wait for the absolute deadline ``t0 + k·ts`` (real time: :func:`~.timing.sleep_until`;
   lock-step: no wait, the virtual clock is set to ``k·ts``);
2. ``ControlLoop.tick`` — read (the watchdog checks the measurement and the rig status
   inside ``read``, before the command is computed, so a trip sends SAFE in this very
   cycle) → estimate → control → write (exactly one valve frame);
3. check the tick's raw estimate ``loop.x_hat`` and the command for non-finite values (the
   controller held its output on them; a trip sends SAFE at once, in the same cycle), the
   overrun streak;
4. record timing (lateness, cycle time, sensor-to-command latency, overrun), the CAN
   frames with their class, the plant truth (virtual rig) and safety events.

In the safe state the loop still reads and records every cycle and sends one SAFE frame
(valve neutral, Enable = 0) per cycle; the controller is held. Leaving it is explicit
(:meth:`HilRunner.restart`), never automatic.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import time
from collections.abc import Callable, Mapping
from types import TracebackType
from typing import Any

from ..can.controller_node import ControllerNode
from ..can.profiles import BusProfile
from ..can.virtual_rig import VirtualRig
from ..loop import ControlLoop, Measurement, Recorder
from ..stream import BoundedTrace
from .buses import SessionBuses, SessionClock
from .config import LinkConfig, RunnerTiming
from .guard import GuardedRig
from .health import SafetyLog
from .history import CycleHistory
from .lifecycle import RIG_SILENT, prepare_external_rig
from .realtime import run_realtime
from .report import SessionFacts, session_result
from .result import HilResult
from .schedule import run_lockstep
from .stats import CycleStats
from .timing import RealtimeState, sleep_until
from .watchdog import Watchdog, WatchdogConfig

__all__ = ["GuardedRig", "HilRunner", "LinkConfig", "RunnerTiming"]

logger = logging.getLogger(__name__)


class HilRunner:
    """Owns one HIL session: buses, ControllerNode, optional VirtualRig, loop, watchdog, log; a
    context manager (:meth:`close` on exit).

    ``make_plant()`` returns a fresh plant (``pendhil.cosim.FmuPlant``) for the virtual
    rig, closed with the runner; ``make_loop(rig)`` the ControlLoop around the guarded rig
    (controller, estimator); ``link`` and ``timing``: :class:`~.config.LinkConfig`,
    :class:`~.config.RunnerTiming` (None: their defaults). ``profile.rig == "external"``
    runs only the loop.
    ``params`` (``PendulumParams``) sets the rig's plant and the stroke watchdog;
    ``disturbance(t) -> (F_dist N, tau_dist N·m)`` acts on the virtual rig's plant;
    ``metrics_options``: keyword arguments of ``response_metrics`` for the result, so HIL
    and co-simulation measure alike. ``recorder`` is attached to runner and loop at once
    (:meth:`attach`).
    """

    def __init__(self, profile: BusProfile, make_loop: Callable[[GuardedRig], ControlLoop],
                 *, make_plant: Callable[[], Any] | None = None, params: Any = None,
                 link: LinkConfig | None = None, timing: RunnerTiming | None = None,
                 watchdog: WatchdogConfig | None = None, recorder: Recorder | None = None,
                 disturbance: Callable[[float], tuple[float, float]] | None = None,
                 metrics_options: Mapping[str, Any] | None = None) -> None:
        link = link if link is not None else LinkConfig()
        timing = timing if timing is not None else RunnerTiming()
        self.profile = profile
        self.metrics_options = dict(metrics_options or {})
        self.timing = timing
        self.lockstep = link.lockstep
        self.clock = SessionClock()
        self.recorder: Recorder | None = None
        self.disturbance = disturbance
        self._last_dist: tuple[float, float] | None = None
        if profile.rig == "virtual" and make_plant is None:
            raise ValueError("a virtual rig needs make_plant")
        key = profile.key()  # before any bus opens: a profile without a key fails first
        self.buses = SessionBuses(profile, faults=link.faults, clock=self.clock,
                                  seed=link.seed, rig_side=profile.rig == "virtual")
        self.fault_bus = self.buses.fault_bus
        self.vrig: VirtualRig | None = None
        try:
            if make_plant is not None and self.buses.rig is not None:
                self.vrig = VirtualRig(self.buses.rig, make_plant(),
                                       cmd_timeout=link.cmd_timeout, disturbance=disturbance,
                                       params=params, key=key, **dict(link.rig_options))
            # lock-step over an interface that delivers asynchronously (SocketCAN,
            # adapters): wait a little for the other side's frames
            #: the rig is another process (or a real node): lock-step awaits its frames
            self.external = profile.rig == "external"
            self.settle = 0.0
            if self.lockstep and profile.interface != "virtual":
                wait = timing.lockstep_wait
                self.settle = wait if wait is not None else (1.0 if self.external else 0.005)
            # real time: drain the bus once per cycle in read() (one bounded pass, receive
            # times from the frames' bus timestamps) — a separate receive thread costs a GIL
            # hand-over per frame, which on a loaded machine made a quarter of the samples
            # miss their cycle; ``threaded_rx`` restores the python-can Notifier thread
            #: the controller's side of the bus (the loop's rig)
            self.controller_node = ControllerNode(
                self.buses.control, clock=self.clock, max_age=link.max_age,
                threaded=timing.threaded_rx and not self.lockstep, params=params,
                settle=self.settle, status_max_age=timing.status_timeout,
                bus_timestamps=not self.lockstep, key=key)
        except BaseException:
            self._close_plant()
            self.buses.close()
            raise
        self.ts = self.controller_node.contract.valve.cycle_time
        self._status_every = max(1, round(self.controller_node.contract.status.cycle_time
                                          / self.ts))
        wcfg = dataclasses.replace(watchdog) if watchdog is not None else WatchdogConfig()
        if wcfg.x_limit is None:
            wcfg.x_limit = getattr(params, "stroke", 0.25) - 0.005
        self.watchdog = Watchdog(wcfg)
        #: the session's counters: the schedulers' timing and the runner's own
        self.stats = CycleStats.bounded(timing.exact_samples)
        #: the trips (diagnosed, kept, recorded) and the rig's health
        self.safety = SafetyLog(self.controller_node, self.watchdog, self.vrig, self.stats,
                                self.ts, self.lockstep)
        self.guarded = GuardedRig(self.controller_node, self.watchdog, self.safety.tripped)
        self.loop = make_loop(self.guarded)
        self.t_safe: float | None = None
        #: the session's trace in bounded memory (``pendhil.stream``: the plant truth, or
        #: the estimate with an external rig) and the cycles not yet in it
        self.history = CycleHistory(BoundedTrace(
            {"t": 0, "X": 6, "u": 0}, bound=timing.exact_samples,
            metrics_options=self.metrics_options, u_nan_as_zero=True))
        #: the next cycle's index (a second run continues the session clock)
        self.next_k = 0
        self._begun = False
        self.rt: RealtimeState | None = None
        self.cycle_latency = math.nan  # this cycle's sensor-to-command latency (s) or NaN
        self._last_t_sample = math.nan
        self.stopped_controller_at: float | None = None
        self._closed = False
        #: an external rig in FAULT gets the reset handshake whatever it latched (else
        #: only a lone CmdTimeout: :mod:`.lifecycle`)
        self.reset_rig = False
        self._prepared = False
        #: the run ended before its duration: (session time s, reason, message)
        self.ended: tuple[float, str, str] | None = None
        if recorder is not None:
            self.attach(recorder)

    def attach(self, recorder: Recorder) -> None:
        """Record the session into ``recorder`` from now on (the runner's timing, frames,
        disturbances and events, and the loop's ticks)."""
        self.recorder = recorder
        self.loop.recorder = recorder
        self.safety.recorder = recorder

    def __enter__(self) -> HilRunner:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def check_rig(self, t: float) -> None:
        """Once per cycle: the rig's health (:meth:`~.health.SafetyLog.check_rig`); a dead
        rig thread trips ``rig-failure`` and the loop enters the safe state at once."""
        if self.safety.check_rig(t):
            self.loop.enter_safe()
            if self.t_safe is None:
                self.t_safe = self.controller_node.t_send

    # ---- one cycle -------------------------------------------------------------------
    def cycle(self, k: int, t: float) -> None:
        """Cycle ``k`` at session time ``t`` (s), as the schedulers call it
        (:mod:`.schedule`): the rig's health (:meth:`check_rig`), then the control cycle;
        in lock-step also the session clock, the rig's frames awaited (external rig) and
        the in-process rig's answer within the cycle."""
        if not self.lockstep:
            self.check_rig(t)
            self._control(t)
            return
        self.clock.t = t
        self.check_rig(t)
        if self.external:  # await the rig's frames of its cycle k
            self.controller_node.expect = (k, k % self._status_every == 0)
        self._control(t)
        if self.vrig is not None:
            self.clock.t = t + 0.5 * self.ts  # the rig answers within the cycle
            self.vrig.step(self.settle)
        self._record_frames()

    def _control(self, t: float) -> None:
        loop = self.loop
        rig = self.controller_node
        self.guarded.t = t
        was_safe = loop.in_safe
        truth = None
        if self.vrig is not None:
            truth = self.vrig.outputs
            self.history.truth(t, truth)
            if self.recorder is not None and self.disturbance is not None:
                dist = self.disturbance(t)
                if dist != self._last_dist:
                    self._last_dist = dist
                    self.recorder.disturbance(t, *dist)
        self.cycle_latency = math.nan
        if self.stopped_controller_at is not None and t >= self.stopped_controller_at:
            rig.poll()  # the controller died: nothing is sent any more
            if truth is not None and self.recorder is not None:
                self.recorder.plant(t, *truth)
            self.history.command(math.nan, has_truth=truth is not None)
            return
        u = loop.tick(t, truth)  # the plant truth is recorded in the tick's one record
        if not was_safe:
            ev = self.watchdog.check_estimate(t, loop.x_hat, u)
            if ev is not None:
                self.safety.tripped(ev)
            if self.watchdog.tripped is not None:
                loop.enter_safe()  # a SAFE frame now unless read() already latched it
        else:
            rig.write(0.0)  # SAFE keep-alive: one frame per cycle
        applied = rig.applied()  # what the valve got (0 when SAFE)
        self.history.command(applied, has_truth=truth is not None)
        if truth is None and loop.x_hat is not None:
            # no plant truth (the rig is another process or a real node): the metrics are
            # those of the estimate
            self.history.estimate(t, loop.x_hat, applied)
        if rig.safe_latched and self.t_safe is None:
            # the cycle the loop commanded SAFE (when that frame could not be sent, the
            # rig's own command timeout takes the valve to neutral)
            self.t_safe = rig.t_send if rig.send_error_streak == 0 else self.clock()
        m = loop.measurement
        if not was_safe and m is not None and m.valid and math.isfinite(m.t):
            # sensor-to-command latency: from the sample's time (``Measurement.t``, the
            # encoder's SampleTime on the session clock) to the valve frame sent, only for
            # a command computed from a sample that is new this cycle (NaN otherwise: a
            # repeated sample's age is not latency)
            if m.t != self._last_t_sample:
                self.cycle_latency = rig.t_send - m.t
                self.stats.latency.append(self.cycle_latency)
            self._last_t_sample = m.t

    def skipped(self, missed: int) -> None:
        """Deadlines skipped after a stall: the valve kept the last command meanwhile, so
        the estimator predicts through each skipped period with it (no measurement) —
        otherwise the next tick's estimate would be ``missed`` periods behind the plant.
        Bounded: beyond 20 periods the stale watchdog has ended control anyway."""
        loop = self.loop
        est = loop.estimator
        if est is None or loop.in_safe:
            return
        m = Measurement(math.nan, math.nan, math.nan, math.nan, False)
        for _ in range(min(missed, 20)):
            est.update(m, loop.u)

    def _record_frames(self) -> None:
        rec = self.recorder
        frames = self.controller_node.drain_log()
        first = self.stats.first_class
        for t, i, d, c, rx in frames:
            if rx and c and c not in first:
                first[c] = t
            if rec is not None:
                rec.can(t, i, d, rx, c)

    # ---- runs ------------------------------------------------------------------------
    def run(self, duration: float, *, kill_controller_at: float | None = None) -> HilResult:
        """Run ``duration`` s more (a second call continues the session clock, e.g. after
        :meth:`restart`); ``kill_controller_at`` (s) simulates a dead controller (the loop
        stops sending from then on; the rig must time out by itself). Returns the result
        of the whole session so far."""
        self.stopped_controller_at = kill_controller_at
        n = int(round(duration / self.ts))
        if self.external and not self.lockstep and not self._prepared:
            self._prepare_external()
        try:
            if self.lockstep:
                self.next_k = run_lockstep(self, self.next_k, n)
            else:
                self.next_k = run_realtime(self, self.next_k, n)
        finally:
            if self.vrig is not None:
                self.vrig.realtime.stop()
        return self.result()

    def _prepare_external(self) -> None:
        """Before the first cycle against an external rig: its state, the reset handshake
        when due (:func:`~.lifecycle.prepare_external_rig`), then the session clock from
        zero."""
        self._prepared = True
        self.clock.t0 = time.perf_counter()  # the wall clock while we listen
        try:
            note = prepare_external_rig(self.controller_node, reset=self.reset_rig)
        finally:
            self.clock.t0 = None
            self.clock.t = 0.0
            self.controller_node.rebase()
        if note is not None and self.recorder is not None:
            self.recorder.event(0.0, "info", "rig.lifecycle", note)

    def should_end(self, t: float) -> bool:
        """A run against an external rig ends once it is in the safe state and the rig's
        heartbeat is older than the status timeout (whichever trip came first — stale
        sensors usually): nothing comes back without a restart, and a dead rig must not
        keep the command running to its duration."""
        if not self.external or self.watchdog.tripped is None:
            return False
        if self.ended is None:
            if not self.controller_node.heartbeat_lost():
                return False
            why = self.controller_node.status_staleness()
            self.ended = (t, RIG_SILENT, f"the rig went silent: {why}"
                          f"; the run ended at t = {t:.3f} s instead of running on in the "
                          "safe state")
            if self.recorder is not None:
                self.recorder.event(t, "error", "hil.ended", self.ended[2])
        return True

    def begin(self) -> None:
        """Before the first cycle of a run: the in-process rig's first frames (once; in
        real time :meth:`start_clock` sends them, on the rig's schedule)."""
        if not self._begun and self.vrig is not None and self.lockstep:
            self.vrig.begin()
            self._begun = True

    # ---- the real-time scheduler's calls (:class:`~.realtime.RealtimeCycled`) --------
    def enter_realtime(self, rt: RealtimeState) -> None:
        """The scheduling this run got: a receive thread (``threaded_rx`` only) one step
        below the loop; without one the listener runs in the loop's own thread and must
        not lower it."""
        self.rt = rt
        self.safety.rt = rt
        if rt.fifo and self.controller_node.threaded:
            self.controller_node.listener.rt_priority = self.timing.rt_priority - 1

    def start_clock(self, t0: float, k0: int, thread_init: Callable[[], None]) -> None:
        """Session time 0 at ``perf_counter() == t0``; the in-process rig's thread starts
        on it, one priority step below the loop, its first cycle after ``k0``."""
        self.clock.t0 = t0
        if self.vrig is not None:
            tm = self.timing
            if not self._begun:
                # the first sample goes out on the rig's schedule, ``lead`` before the
                # first deadline: sent earlier, it set the listener's transit baseline too
                # low and for ~0.4 s samples looked older (docs/hil-latency.md)
                sleep_until(t0 + k0 * self.ts - tm.rig_lead, tm.margin, tm.spin)
                self.vrig.begin()
                self._begun = True
            fifo = self.rt is not None and self.rt.fifo
            self.vrig.realtime.start(t0, tm.rig_lead, tm.rt_priority - 1 if fifo else 0,
                                     k0=k0 + 1, thread_init=thread_init)

    def after_cycle(self, k: int, t: float, lateness: float, cycle_time: float,
                    overrun: bool) -> None:
        """A real-time cycle's timing: the overrun streak watchdog (a trip sends SAFE
        now), the timing record, and every ``timing.record_every`` cycles the CAN frames
        (~4 a cycle, ≈ 10 µs, after the command is out; in bursts of 16 cycles ~50 frames
        put 30–50 µs into one cycle)."""
        ev = self.watchdog.check_overrun(t, overrun)
        if ev is not None:
            self.safety.tripped(ev)
            self.loop.enter_safe()  # sends SAFE now
            if self.t_safe is None:
                self.t_safe = self.controller_node.t_send
        if self.recorder is not None:
            self.recorder.timing(t, lateness,
                                 cycle_time if math.isfinite(cycle_time) else 0.0,
                                 self.cycle_latency, overrun)
        if k % max(1, int(self.timing.record_every)) == 0:
            self._record_frames()

    def finish(self) -> None:
        """After a real-time run's last cycle: the frames not yet recorded."""
        self._record_frames()

    def restart(self) -> None:
        """The explicit restart after a fault: rig faults reset, watchdog and controller
        cleared, control resumes with the next cycle."""
        self.controller_node.restart()
        self.watchdog.reset()
        self.loop.leave_safe()

    def _close_plant(self) -> None:
        close = getattr(self.vrig.plant, "close", None) if self.vrig is not None else None
        if callable(close):
            close()

    def _leave_safe(self) -> None:
        """The end of the session: one SAFE frame (valve neutral) unless the loop is
        already sending them — the rig is left SAFE, not ACTIVE until its timeout."""
        rig = self.controller_node
        if not rig.safe_latched:
            rig.safe()
        else:
            rig.write(0.0)
        self._record_frames()

    def close(self) -> None:
        """Send SAFE, stop the threads, close the rig's plant and shut the buses down, in
        the reverse order of opening (idempotent)."""
        if self._closed:
            return
        self._closed = True
        steps: list[tuple[str, Callable[[], None]]] = [
            ("sending SAFE at the end of the session", self._leave_safe),
            ("stopping the virtual rig", self.vrig.realtime.stop if self.vrig is not None
             else lambda: None),
            ("closing the controller's CAN rig", self.controller_node.close),
            ("closing the rig's plant", self._close_plant),
            ("shutting down the session's buses", self.buses.close)]
        for what, step in steps:
            try:  # every step runs; a failure is logged with its traceback, never lost
                step()
            except Exception:
                logger.exception("HIL runner: %s failed", what)

    # ---- result ----------------------------------------------------------------------
    def result(self) -> HilResult:
        """The result of the whole session so far (:func:`~.report.session_result` of the
        counters and the session's facts), with
        ``ended`` when the run stopped before its duration (a silent external rig)."""
        self.history.flush()
        fb, vrig = self.fault_bus, self.vrig
        facts = SessionFacts(
            lockstep=self.lockstep, external=self.external, profile=self.profile.name,
            interface=self.profile.interface, ts=self.ts,
            metrics_options=self.metrics_options, trace=self.history.trace,
            t_safe=self.t_safe, invalid_since=self.safety.invalid_since,
            events=self.safety.events,
            rt=self.rt, frame_counts=self.controller_node.frame_counts(),
            faults=fb.summary() if fb is not None else None,
            fault_bus=fb.stats() if fb is not None else None,
            rig=vrig.summary() if vrig is not None else None,
            rig_lateness_us=(vrig.realtime.lateness.percentiles_us(("p50", "p99", "max"))
                             if vrig is not None and not self.lockstep else None),
            waits_expired=self.controller_node.waits_expired)
        r = session_result(self.stats, facts)
        if self.ended is not None:
            r.extra["ended"] = {"t": self.ended[0], "reason": self.ended[1],
                                "message": self.ended[2]}
        return r
