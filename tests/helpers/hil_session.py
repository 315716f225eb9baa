"""What the HIL tests share besides fixtures: the period, a lock-step session, the wire's
resolution (the fixtures ``scenario`` and ``profile`` are in tests/hil/conftest.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pendhil.can.contract import wire_resolution as _wire_resolution
from pendhil.hil.session import SessionConfig, run_session
from pendhil.plant import PendulumParams

#: the HIL test scenario's control period, s
TS = 1e-3


def wire_resolution(p: PendulumParams | None = None) -> tuple[float, ...]:
    """The wire's steps of y = [x, θ, F] for plant parameters p (default: nominal)."""
    return _wire_resolution((p or PendulumParams()).A_p)


def run_lockstep(scenario: Path, **kw: Any) -> tuple[Any, Path | None]:
    """One session of ``scenario`` in lock-step, unrecorded unless ``record=True``."""
    kw.setdefault("lockstep", True)
    kw.setdefault("record", False)
    result, path = run_session(SessionConfig(scenario=scenario, **kw))
    return result, path


