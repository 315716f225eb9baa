"""Piecewise-constant topics recorded so that a plot shows them as they acted.

``/disturbance`` is recorded at its change points only (the co-simulation and the rig
record a value when the schedule changes it). A plot that joins samples with straight
lines (Foxglove's Plot panel, matplotlib's default) then draws a ramp from one change to
the next: a 50 ms torque pulse at 4 s looked like a 4-second ramp. The writer therefore
stores each such topic as a *step* (:class:`StepHold`):

- at every change at time t, first a message with the value that held until t, then the
  message with the new value, both at t (the same ``t`` and log time, in that order), so
  a line plot draws a vertical edge at t;
- when the session ends, one message with the last value at the session's last sample
  time, so the plot reaches the end of the run (a session cut by a crash and rebuilt by
  ``pendhil log recover`` ends at its last recorded change instead).

A recorded message whose values equal the held ones is kept as recorded (no extra
sample). The inserted messages carry exactly the held values (bit for bit); readers that
look for onsets (a sample whose value differs from the one before) find the same times.
"""

from __future__ import annotations

import numpy as np


class StepHold:
    """The held value of one step topic across the writer's batches."""

    def __init__(self) -> None:
        self._held: np.ndarray | None = None  # the last payload row (CDR header + body)

    def expand(self, payload: np.ndarray) -> np.ndarray:
        """``payload`` ((n, 4 + size) uint8 rows, each starting with the CDR header and
        the float64 ``t``) with a row of the held value inserted before each change."""
        n = len(payload)
        if n == 0:
            return payload
        prev = np.empty_like(payload)
        prev[0] = payload[0] if self._held is None else self._held
        prev[1:] = payload[:-1]
        self._held = payload[-1].copy()
        # a change: the values (every byte after the CDR header and t) differ
        change = np.any(prev[:, 12:] != payload[:, 12:], axis=1)
        if not change.any():
            return payload
        before = prev[change].copy()
        before[:, 4:12] = payload[change, 4:12]  # the held value at the change's time
        k = np.flatnonzero(change)
        out = np.insert(payload, k, before, axis=0)
        return out

    def final(self, t: float) -> np.ndarray | None:
        """One row of the held value at time ``t`` (s), or None when nothing was recorded
        or the last recorded sample is already at ``t`` or later."""
        if self._held is None:
            return None
        last = float(self._held[4:12].copy().view("<f8")[0])
        if not t > last:
            return None
        row = self._held.copy()
        row[4:12] = np.frombuffer(np.float64(t).tobytes(), dtype=np.uint8)
        self._held = row
        return row[None, :]
