"""``CycleHistory``: a HIL session's per-cycle plant truth and commands, gathered in Python
lists and moved in chunks into the bounded trace (:class:`pendhil.stream.BoundedTrace`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..stream import BoundedTrace

#: cycles gathered in Python lists (~440 B each) before they join the bounded trace
HIST_CHUNK = 1024


class CycleHistory:
    """The cycles not yet in ``trace`` (at most :data:`HIST_CHUNK`): session time (s),
    plant truth (the FMU's outputs), the command the valve got (V relative to neutral,
    NaN when nothing was sent); and, with no plant truth (an external rig), the estimate
    per cycle in ``est`` — (t s, x̂, u V), the metrics' source then."""

    def __init__(self, trace: BoundedTrace) -> None:
        self.trace = trace
        self.t: list[float] = []
        self.plant: list[tuple[float, ...]] = []
        self.u: list[float] = []
        self.est: list[tuple[float, tuple[float, ...], float]] = []

    def truth(self, t: float, outputs: tuple[float, ...]) -> None:
        """This cycle's time and plant truth (a full chunk moves into the trace first)."""
        if len(self.t) >= HIST_CHUNK:
            self.flush()
        self.t.append(t)
        self.plant.append(outputs)

    def command(self, u: float, *, has_truth: bool) -> None:
        """This cycle's command; without plant truth nothing joins it, so only the last
        is kept."""
        self.u.append(u)
        if not has_truth and len(self.u) > 1:
            del self.u[:-1]

    def estimate(self, t: float, x_hat: Sequence[float], u: float) -> None:
        """This cycle's estimate and command (no plant truth: the rig is another process
        or a real node)."""
        self.est.append((t, tuple(x_hat), u))

    def flush(self) -> None:
        """Move the complete cycles gathered in the lists into the bounded trace."""
        m = min(len(self.t), len(self.u))
        if m == 0:
            return
        self.trace.add({"t": self.t[:m], "X": np.asarray(self.plant[:m], dtype=float)[:, :6],
                        "u": self.u[:m]})
        del self.t[:m], self.plant[:m], self.u[:m]
