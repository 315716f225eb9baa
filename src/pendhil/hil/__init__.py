"""Hardware-in-the-loop: the control loop at 1 kHz over CAN, watchdog and safe state.

``run_session(SessionConfig(...))`` is what ``pendhil hil`` runs (scenario + bus profile
→ :class:`HilResult`); :class:`HilRunner` is the loop itself for callers that build their
own controller; :func:`parse_fault` reads a ``--fault`` SPEC.
"""

from .runner import HilResult, HilRunner
from .session import HilError, SessionConfig, run_session, wire_resolution
from .spec import FaultSpecError, parse_fault
from .watchdog import SafetyEvent, Watchdog, WatchdogConfig

__all__ = ["FaultSpecError", "HilError", "HilResult", "HilRunner", "SafetyEvent",
           "SessionConfig", "Watchdog", "WatchdogConfig", "parse_fault", "run_session",
           "wire_resolution"]
