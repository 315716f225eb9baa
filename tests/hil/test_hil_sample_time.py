"""The sample time the loop reconstructs in real time is as true at the start of a session
as later: the sensor-to-command latency (the command sent less the encoder's SampleTime on
the loop clock) does not depend on how long the session has run.

The in-process rig sends each sample ``rig_lead`` before the loop's deadline, every cycle
alike, so the latency's distribution is the same in the first 0.1 s as at 0.4 s. Before
the rig's first sample went out on that schedule it left ~0.4 ms early: the listener's
transit baseline started that much too low and crept up by ``DRIFT`` (1 µs per ms), so
for ~0.4 s every sample looked older than it was — ages and latency up to 0.4 ms high
(the p99 of a 10–20 s benchmark run was mostly that).
"""

from __future__ import annotations

import math
import statistics

from pendhil.can.contract import wire_resolution
from pendhil.can.profiles import load_profile
from pendhil.control import Estimator, StateP
from pendhil.cosim.plant import FmuPlant
from pendhil.design import ackermann
from pendhil.hil.runner import HilRunner, RunnerTiming
from pendhil.hil.watchdog import WatchdogConfig
from pendhil.loop import ControlLoop
from pendhil.plant import PendulumParams, linear_model

TS = 1e-3


class TimingRows:
    """A recorder that keeps the timing topic (t, latency) and ignores the rest."""

    def __init__(self) -> None:
        self.rows: list[tuple[float, float]] = []

    def timing(self, t: float, lateness: float, cycle: float, latency: float,
               overrun: bool) -> None:
        self.rows.append((t, latency))

    def __getattr__(self, name: str):  # type: ignore[no-untyped-def]
        if name == "tick_writer":
            raise AttributeError(name)
        return lambda *a, **k: None


def test_latency_at_the_start_of_a_realtime_session_is_that_of_later():
    p = PendulumParams(friction="viscous")
    A, B, _ = linear_model(p)
    K = ackermann(A, B, [-6, -7, -8, -9, -25, -30], ts=TS)
    est = Estimator.kalman(p, TS, resolution=wire_resolution(p.A_p))
    rec = TimingRows()
    runner = HilRunner(load_profile("virtual"),
                       lambda rig: ControlLoop(rig, StateP(K, TS, u_min=-2.6, u_max=2.6), est,
                                               rec),
                       params=p, recorder=rec, timing=RunnerTiming(rt_priority=0),
                       watchdog=WatchdogConfig(stale_cycles=10_000, overrun_streak=10_000),
                       make_plant=lambda: FmuPlant(p, start={"theta": 0.002}))
    try:
        runner.run(0.6)
    finally:
        runner.close()
        runner.vrig.plant.close()
    early = [lat for t, lat in rec.rows if 0.005 <= t < 0.105 and math.isfinite(lat)]
    late = [lat for t, lat in rec.rows if 0.45 <= t < 0.6 and math.isfinite(lat)]
    # medians over ~100 cycles each: a stall of the shared host moves a few, not the median
    assert len(early) >= 50 and len(late) >= 50
    m_early, m_late = statistics.median(early), statistics.median(late)
    # the artefact this guards against put the early median ~0.3 ms above the late one
    assert abs(m_early - m_late) < 100e-6, (m_early, m_late)
    # and the latency is at least the rig's lead (the sample is sent that long before the
    # deadline the loop wakes at), not less: the reconstruction does not run early either
    assert m_late > 0.5 * RunnerTiming().rig_lead, m_late
