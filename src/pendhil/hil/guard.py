"""The ControllerNode as the HIL loop sees it: every measurement checked by the watchdog first."""

from __future__ import annotations

from collections.abc import Callable

from ..can.controller_node import ControllerNode
from ..loop import Measurement
from .watchdog import SafetyEvent, Watchdog


class GuardedRig:
    """The ControllerNode as the loop sees it: :meth:`read` runs the watchdog's checks on each
    measurement and latches the safe state at once, so the same tick's write is SAFE."""

    def __init__(self, rig: ControllerNode, watchdog: Watchdog, on_trip: Callable[[SafetyEvent],
                                                                        None]) -> None:
        self.rig = rig
        self.watchdog = watchdog
        self.on_trip = on_trip
        self.t = 0.0

    def read(self) -> Measurement:
        m = self.rig.read()
        if self.watchdog.tripped is None:
            ev = self.watchdog.check_measurement(self.t, m, self.rig.rig_fault(),
                                                 self.rig.send_error_streak)
            if ev is not None:
                self.rig.safe_latched = True  # this tick's write sends SAFE
                self.on_trip(ev)
        return m

    def write(self, u: float) -> None:
        self.rig.write(u)

    def safe(self) -> None:
        if not self.rig.safe_latched:
            self.rig.safe()
        self.rig.safe_latched = True

    def applied(self) -> float:
        return self.rig.applied()
