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




class TimingRows:
    """A recorder that keeps the timing topic (t, latency) and ignores the rest."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float]] = []

    def timing(self, t: float, lateness: float, cycle: float, latency: float,
               overrun: bool) -> None:
        self.rows.append((t, latency))

    def __getattr__(self, name: str) -> Any:
        if name == "tick_writer":
            raise AttributeError(name)
        return lambda *a, **k: None


def realtime_timing_rows(seconds: float = 0.6, faults: tuple[str, ...] = ()
                         ) -> list[tuple[float, float]]:
    """(t, latency) of every cycle of a short real-time session on the virtual bus: the
    in-process rig (viscous friction, θ0 = 2 mrad), a Kalman estimator on the wire's
    counts, Ackermann's state-P block, the watchdog relaxed (a stall of the shared host
    must not end it), no RT priority, the fault SPECs ``faults`` on the link."""
    from pendhil.can.profiles import load_profile
    from pendhil.control import Estimator, StateP
    from pendhil.cosim.plant import FmuPlant
    from pendhil.design import ackermann
    from pendhil.hil.runner import HilRunner, LinkConfig, RunnerTiming
    from pendhil.hil.spec import parse_fault
    from pendhil.hil.watchdog import WatchdogConfig
    from pendhil.loop import ControlLoop
    from pendhil.plant import linear_model

    p = PendulumParams(friction="viscous")
    A, B, _ = linear_model(p)
    K = ackermann(A, B, [-6, -7, -8, -9, -25, -30], ts=TS)
    est = Estimator.kalman(p, TS, resolution=wire_resolution(p))
    rec = TimingRows()
    runner = HilRunner(load_profile("virtual"),
                       lambda rig: ControlLoop(rig, StateP(K, TS, u_min=-2.6, u_max=2.6), est,
                                               rec),
                       link=LinkConfig(faults=[parse_fault(f) for f in faults]),
                       params=p, recorder=rec, timing=RunnerTiming(rt_priority=0),
                       watchdog=WatchdogConfig(stale_cycles=10_000, overrun_streak=10_000),
                       make_plant=lambda: FmuPlant(p, start={"theta": 0.002}))
    try:
        runner.run(seconds)
    finally:
        runner.close()
        if runner.vrig is not None:
            runner.vrig.plant.close()
    return rec.rows
