"""Watchdog and safety of the HIL loop: when to go to the safe state, and why.

Trips (reason strings, also the ``safety_events`` of ``pendhil hil --json``):

* ``stale`` — the measurement was invalid (stale or rejected sensor frames) for
  ``stale_cycles`` cycles in a row (default 3);
* ``overrun`` — ``overrun_streak`` deadlines missed in a row (default 5);
* ``angle`` / ``stroke`` — |θ| > ``theta_limit`` or |x| > ``x_limit`` (measured; the
  HIL runner sets ``x_limit`` 5 mm inside the plant's end stops when not given);
* ``non-finite`` — the estimate (or the command) is NaN or infinite;
* ``send-error`` — ``send_error_streak`` valve frames in a row could not be sent;
* ``rig-failure`` — the in-process virtual rig's thread died of an exception (the HIL
  runner's real-time loop checks it once per cycle: :meth:`Watchdog.trip`);
* ``rig-fault`` — the rig's own report (a safety fault bit or state FAULT in its status
  frame), and ``status-timeout`` — no status frame (the rig's heartbeat) within the
  timeout, and ``second-sender`` — a frame of the controller's own IDs it did not send —
  all from :meth:`pendhil.can.controller_node.ControllerNode.rig_fault`.

After a trip the loop stays safe (valve neutral, SAFE frames, controller held) until an
explicit restart; the watchdog never clears itself.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from ..loop import THETA_FALL, Measurement


@dataclass
class WatchdogConfig:
    stale_cycles: int = 3
    overrun_streak: int = 5
    theta_limit: float = THETA_FALL  # rad from upright (the one fall threshold)
    x_limit: float | None = None  # m from mid stroke; None: 5 mm inside the end stops
    send_error_streak: int = 3


@dataclass
class SafetyEvent:
    """One trip: session time (s), reason (see the module doc), message; ``host_stall``:
    the HIL runner found the host stalled around the trip (the loop's cycles started
    late or were skipped, or the rig thread ran late or fell silent) — the trip is then
    the right reaction to a host that could not keep 1 kHz, not a fault of the link."""

    t: float
    reason: str
    message: str
    host_stall: bool = False

    def to_dict(self) -> dict[str, object]:
        return {"t": self.t, "reason": self.reason, "message": self.message,
                "host_stall": self.host_stall}


@dataclass
class Watchdog:
    """Counts the streaks and decides; :attr:`tripped` latches the first reason."""

    config: WatchdogConfig = field(default_factory=WatchdogConfig)
    invalid_streak: int = 0
    overruns: int = 0
    tripped: SafetyEvent | None = None
    events: list[SafetyEvent] = field(default_factory=list)
    first_invalid_t: float | None = None  # start of the current invalid streak

    def check_measurement(self, t: float, m: Measurement, rig_fault: str | None,
                          send_error_streak: int = 0) -> SafetyEvent | None:
        """Checks before the command is computed; returns the trip (once) or None."""
        c = self.config
        if m.valid:
            self.invalid_streak = 0
            self.first_invalid_t = None
        else:
            if self.invalid_streak == 0:
                self.first_invalid_t = t
            self.invalid_streak += 1
        if self.invalid_streak >= c.stale_cycles:
            since = self.first_invalid_t if self.first_invalid_t is not None else t
            return self._trip(t, "stale", f"no valid sensor data for {self.invalid_streak} "
                              f"cycles (since t = {since:.3f} s)")
        if rig_fault == "status-timeout":  # the rig reported nothing: it went silent
            return self._trip(t, rig_fault, "no RigStatus frame (the rig's heartbeat) "
                              "arrived within the status timeout")
        if rig_fault == "second-sender":
            return self._trip(t, rig_fault, "a frame of this controller's own ID (ValveCmd "
                              "or FreshnessSync) that it did not send: a second sender on "
                              "the bus")
        if rig_fault is not None:
            return self._trip(t, rig_fault.split(":")[0], f"rig reports {rig_fault}")
        if m.valid and abs(m.theta) > c.theta_limit:
            return self._trip(t, "angle", f"|theta| = {abs(m.theta):.3f} rad > "
                              f"{c.theta_limit:g}")
        if m.valid and c.x_limit is not None and abs(m.x) > c.x_limit:
            return self._trip(t, "stroke", f"|x| = {abs(m.x):.4f} m > {c.x_limit:g}")
        if send_error_streak >= c.send_error_streak:
            return self._trip(t, "send-error", f"{send_error_streak} valve frames in a row "
                              "could not be sent")
        return None

    def check_estimate(self, t: float, x: Sequence[float] | None, u: float
                       ) -> SafetyEvent | None:
        """Checks after the tick: a non-finite estimate or command."""
        if x is not None and not all(math.isfinite(v) for v in x):
            return self._trip(t, "non-finite", "the state estimate is not finite")
        if not math.isfinite(u):
            return self._trip(t, "non-finite", "the command is not finite")
        return None

    def check_overrun(self, t: float, overrun: bool) -> SafetyEvent | None:
        self.overruns = self.overruns + 1 if overrun else 0
        if self.overruns >= self.config.overrun_streak:
            return self._trip(t, "overrun", f"{self.overruns} deadlines missed in a row")
        return None

    def trip(self, t: float, reason: str, message: str) -> SafetyEvent | None:
        """A trip decided outside the watchdog's own checks (e.g. ``rig-failure``);
        latched like the others: the trip, or None when already tripped."""
        return self._trip(t, reason, message)

    def _trip(self, t: float, reason: str, message: str) -> SafetyEvent | None:
        if self.tripped is not None:
            return None
        ev = SafetyEvent(t, reason, message)
        self.tripped = ev
        self.events.append(ev)
        return ev

    def reset(self) -> None:
        """The explicit restart: clear the latch and the streaks."""
        self.tripped = None
        self.invalid_streak = 0
        self.overruns = 0
        self.first_invalid_t = None
