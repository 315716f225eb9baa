"""``CycleHistory``: a HIL session's per-cycle plant truth and commands, gathered in Python
lists and moved in chunks into the bounded trace (:class:`pendhil.stream.BoundedTrace`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..stream import BoundedTrace

#: cycles gathered in Python lists (~440 B each) before they join the bounded trace
HIST_CHUNK = 1024


class CycleHistory:
    """The cycles not yet in ``trace`` (at most :data:`HIST_CHUNK`): session time (s), the
    state — the plant truth (the FMU's outputs) when the rig runs in this process, else
    the estimate x̂ (an external rig or a real node: the metrics' source then) — and the
    command the valve got (V relative to neutral, NaN when nothing was sent). Either way
    the cycles end in the one bounded trace a co-simulation keeps too
    (:class:`pendhil.stream.BoundedTrace`), so a session's memory stays bounded."""

    def __init__(self, trace: BoundedTrace) -> None:
        self.trace = trace
        self.t: list[float] = []
        self.plant: list[tuple[float, ...]] = []
        self.u: list[float] = []

    def truth(self, t: float, outputs: tuple[float, ...]) -> None:
        """This cycle's time and plant truth (a full chunk moves into the trace first)."""
        if len(self.t) >= HIST_CHUNK:
            self.flush()
        self.t.append(t)
        self.plant.append(outputs)

    def command(self, u: float, *, has_truth: bool) -> None:
        """This cycle's command, after its :meth:`truth`; without plant truth the command
        joins the cycle's :meth:`estimate` instead."""
        if has_truth:
            self.u.append(u)

    def estimate(self, t: float, x_hat: Sequence[float], u: float) -> None:
        """This cycle's estimate and command (no plant truth: the rig is another process
        or a real node)."""
        if len(self.t) >= HIST_CHUNK:
            self.flush()
        self.t.append(t)
        self.plant.append(tuple(x_hat))
        self.u.append(u)

    def flush(self) -> None:
        """Move the complete cycles gathered in the lists into the bounded trace."""
        m = min(len(self.t), len(self.u))
        if m == 0:
            return
        self.trace.add({"t": self.t[:m], "X": np.asarray(self.plant[:m], dtype=float)[:, :6],
                        "u": self.u[:m]})
        del self.t[:m], self.plant[:m], self.u[:m]
