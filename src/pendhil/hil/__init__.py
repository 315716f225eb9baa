"""Hardware-in-the-loop: the control loop at 1 kHz over CAN, watchdog and safe state.

``run_session(SessionConfig(...))`` is what ``pendhil hil`` runs (scenario + bus profile
→ :class:`HilResult`); :class:`HilRunner` is the loop itself for callers that build their
own controller (its options: :class:`LinkConfig`, :class:`RunnerTiming`);
:func:`parse_fault` reads a ``--fault`` SPEC.
"""

from .result import HilResult
from .runner import HilRunner, LinkConfig, RunnerTiming
from .session import HilError, SessionConfig, run_session
from .spec import FaultSpecError, parse_fault
from .watchdog import SafetyEvent, Watchdog, WatchdogConfig

__all__ = ["FaultSpecError", "HilError", "HilResult", "HilRunner", "LinkConfig",
           "RunnerTiming", "SafetyEvent", "SessionConfig", "Watchdog", "WatchdogConfig",
           "parse_fault", "run_session"]
