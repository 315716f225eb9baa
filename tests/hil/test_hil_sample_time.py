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

from helpers.hil_session import realtime_timing_rows
from pendhil.hil.runner import RunnerTiming


def test_latency_at_the_start_of_a_realtime_session_is_that_of_later():
    rows = realtime_timing_rows(0.6)
    early = [lat for t, lat in rows if 0.005 <= t < 0.105 and math.isfinite(lat)]
    late = [lat for t, lat in rows if 0.45 <= t < 0.6 and math.isfinite(lat)]
    # medians over ~100 cycles each: a stall of the shared host moves a few, not the median
    assert len(early) >= 50 and len(late) >= 50
    m_early, m_late = statistics.median(early), statistics.median(late)
    # the artefact this guards against put the early median ~0.3 ms above the late one
    assert abs(m_early - m_late) < 100e-6, (m_early, m_late)
    # and the latency is at least the rig's lead (the sample is sent that long before the
    # deadline the loop wakes at), not less: the reconstruction does not run early either
    assert m_late > 0.5 * RunnerTiming().rig_lead, m_late
