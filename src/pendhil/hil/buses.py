"""The CAN buses of one HIL session: opened together, closed together.

:class:`SessionBuses` opens the controller's bus (wrapped in a
:class:`~pendhil.can.faults.FaultBus` when faults are injected) and, for a virtual rig,
the rig's own bus on the same channel — a channel private to the session on python-can's
``virtual`` interface. It owns their lifetime: :meth:`SessionBuses.close` shuts them down
in the reverse order of opening; a bus that fails to shut down is logged with its
traceback, and the others are still shut down.
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Sequence
from types import TracebackType
from typing import Any

from ..can.faults import Fault, FaultBus
from ..can.profiles import BusProfile

logger = logging.getLogger(__name__)


class SessionClock:
    """The session clock (s): virtual (``t``, set by the runner) until ``t0`` is set, then
    the wall clock since ``t0`` (``time.perf_counter``)."""

    def __init__(self) -> None:
        self.t = 0.0
        self.t0: float | None = None
        self.perf = time.perf_counter

    def __call__(self) -> float:
        if self.t0 is None:
            return self.t
        return self.perf() - self.t0


class SessionBuses:
    """The controller's bus (``control``, through the fault injector when ``faults``),
    the fault injector itself (``fault_bus`` or None) and the rig's bus (``rig`` or None
    without a virtual rig). A context manager; if opening one bus fails, the ones already
    open are shut down before the exception propagates."""

    def __init__(self, profile: BusProfile, *, faults: Sequence[Fault] = (),
                 clock: SessionClock, seed: int = 0, rig_side: bool = False) -> None:
        channel = None
        if profile.interface == "virtual":
            channel = f"{profile.channel}-{uuid.uuid4().hex[:8]}"  # private to this session
        self._open: list[Any] = []  # in the order opened
        self.fault_bus: FaultBus | None = None
        self.rig: Any = None
        try:
            self.control: Any = self._opened(profile.open(channel))
            if faults:
                self.fault_bus = self._opened(
                    FaultBus(self.control, faults, clock=clock, seed=seed))
                self.control = self.fault_bus
            if rig_side:
                self.rig = self._opened(profile.open(channel))
        except BaseException:
            self.close()
            raise

    def _opened(self, bus: Any) -> Any:
        self._open.append(bus)
        return bus

    def close(self) -> None:
        """Shut every bus down, the last opened first (idempotent)."""
        while self._open:
            bus = self._open.pop()
            try:
                bus.shutdown()
            except Exception:
                logger.exception("shutting down the CAN bus %r failed", bus)

    def __enter__(self) -> SessionBuses:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
