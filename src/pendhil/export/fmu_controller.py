"""The controller FMU as the loop's control block: ``pendhil sim --controller fmu``.

:class:`FmuBlock` satisfies :class:`pendhil.loop.ControlBlock` (``step``, ``hold``,
``track``, ``reset``, ``flags``, ``u``, ``u_req``, ``w``) by driving a
``StatePIController.fmu`` (:class:`~.fmu_block.ControllerFmu`) one ``fmi2DoStep`` per
period; :func:`fmu_block_for` exports the FMU for a run's own block (its gains, limits and
anti-windup as start values) and opens it. Every number u comes from the FMU's C code.

Timing of the Python block's calls mapped onto the FMU's inputs: ``track(u_applied)``
after step k is handed to the FMU with ``track = true`` at step k+1, where the FMU applies
it first (the same correction the Python block applies at once, so w is the same when
u_{k+1} is computed); ``reset()`` sets ``reset = true`` for the next step (the FMU resets
before stepping, as the Python block's reset precedes its next step); ``hold()`` is a
step with ``fault = true``; a non-finite state is a step with ``fault = true`` too (the
Python block holds on it). ``w`` is the FMU's integrator output, i.e. before a pending
tracking correction.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..control import StateP, StatePI
from ..cosim.master import SimPlan
from ..loop import FLAG_ANTIWINDUP, FLAG_HELD
from .controller import (
    ControllerDesign,
    ExportError,
    controller_parameters,
    write_controller_fmu,
)
from .fmu_block import ControllerFmu

_TRACKING = 3  # the FMU's antiwindup index of "tracking"


@dataclass(frozen=True)
class FmuBlockState:
    """The Python side of an :class:`FmuBlock` between two periods: what the next
    ``fmi2DoStep`` is handed — ``x`` the last finite state (stepped again with ``fault``
    on a held period), ``u_applied`` (V) with ``track`` (tracking pending), ``reset``
    (a reset pending) — and what the last one gave: ``u``, ``u_req``, ``w`` (V),
    ``flags``, the periods ``k``. The FMU instance's own state (its integrator, its time
    ``fmu.t``) is the instance's, not in here."""

    x: tuple[float, ...]
    u_applied: float
    track: bool
    reset: bool
    u: float
    u_req: float
    w: float
    flags: int
    k: int


class FmuBlock:
    """A controller FMU stepped as :class:`pendhil.control.StatePI` is (see module doc).

    ``ref`` (a state set-point) is applied as the FMU's input x − r: the same products
    Kp·(x − r) in the same order as the Python block. Close with :meth:`close`.
    """

    def __init__(self, fmu: ControllerFmu, antiwindup: int) -> None:
        self.fmu = fmu
        self.ts = fmu.ts
        self._tracking = antiwindup == _TRACKING
        self._x: Sequence[float] = (0.0,) * 6
        self._u_applied = 0.0
        self._track = False
        self._reset = False
        self.u, self.u_req, self.w, self.flags = fmu.u, fmu.u_req, fmu.w, fmu.flags
        self.k = 0

    @property
    def tracking(self) -> bool:
        """Whether the FMU runs tracking anti-windup (else :meth:`track` does nothing)."""
        return self._tracking

    def state(self) -> FmuBlockState:
        """The block's side of its state (:class:`FmuBlockState`), for :meth:`resume`."""
        return FmuBlockState(tuple(self._x), self._u_applied, self._track, self._reset,
                             self.u, self.u_req, self.w, self.flags, self.k)

    def resume(self, state: FmuBlockState) -> None:
        """Continue from ``state`` after another caller stepped this block's FMU instance
        itself (the native loop, through ``fmu.calls()``): the instance is where that
        caller left it, the next period is the one that caller would step. This does not
        roll the FMU back: it is a hand-over, not a snapshot."""
        self._x, self._u_applied = state.x, state.u_applied
        self._track, self._reset = state.track, state.reset
        self.u, self.u_req, self.w, self.flags, self.k = (state.u, state.u_req, state.w,
                                                          state.flags, state.k)

    def _period(self, x: Sequence[float], fault: bool) -> float:
        f = self.fmu
        u = f.period(x, u_applied=self._u_applied, fault=fault, reset=self._reset,
                     track=self._track)
        self._track = self._reset = False
        self.u, self.u_req, self.w, self.flags = u, f.u_req, f.w, f.flags
        self.k += 1
        return u

    def step(self, x: Sequence[float], ref: Sequence[float] | None = None) -> float:
        """u_k for the state x_k (set-point r_k): one fmi2DoStep of Ts."""
        if ref is not None:
            x = [xi - ri for xi, ri in zip(x, ref, strict=True)]
        if not all(math.isfinite(v) for v in x):
            return self._period(self._x, True)
        self._x = x
        return self._period(x, False)

    def hold(self) -> float:
        """The held output (hold-last or safe): one fmi2DoStep with ``fault`` true."""
        return self._period(self._x, True)

    def track(self, u_applied: float) -> None:
        """The actuator value applied for the last output, handed to the next step
        (tracking anti-windup only; non-finite values are ignored, as the block does)."""
        if not self._tracking or self.flags & FLAG_HELD or not math.isfinite(u_applied):
            return
        self._u_applied = u_applied
        self._track = True
        if u_applied != self.u_req:  # the flag the FMU raises when it applies it
            self.flags |= FLAG_ANTIWINDUP

    def reset(self, w: float = 0.0) -> None:
        """Integrator to ``w`` and last output to u_safe, at the start of the next step."""
        self.fmu.set("w_reset", float(w))
        self._reset = True
        self._track = False

    def close(self) -> None:
        """Free the FMU instance and its unpacked files."""
        self.fmu.close()


def fmu_block_for(block: StatePI | StateP, directory: str | os.PathLike[str],
                  name: str = "controller",
                  record: dict[str, Any] | None = None) -> FmuBlock:
    """Export ``block`` as ``<directory>/<name>.fmu`` (its values as start values, as
    ``pendhil export controller`` writes them) and open it as an :class:`FmuBlock`.
    ``record``: the design's description (scenario, run, gains, plant) for the FMU."""
    params = controller_parameters(block)
    rec: dict[str, Any] = {"scenario": "-", "run": name, "type": "state-pi",
                           "source": "explicit", "antiwindup": None,
                           "u_limit": block.u_max, "plant": {}}
    rec.update(record or {})
    design = ControllerDesign(params, rec)
    path = write_controller_fmu(design, Path(directory) / f"{name}.fmu")
    return FmuBlock(ControllerFmu(path), int(params["antiwindup"]))


@contextlib.contextmanager
def fmu_plan(plan: SimPlan, controller: str = "fmu") -> Iterator[SimPlan]:
    """The plan with every run's block replaced by its controller FMU (``controller``
    "fmu"), exported into a temporary directory from the run's own block; the FMUs are
    closed and the directory removed on exit. ``controller`` "python": the plan as is."""
    if controller == "python":
        yield plan
        return
    blocks: list[FmuBlock] = []
    with tempfile.TemporaryDirectory(prefix="pendhil-controller-") as tmp:
        try:
            runs = []
            for i, built in enumerate(plan.runs):
                if not isinstance(built.block, (StatePI, StateP)):
                    raise ExportError(f"run {built.run.label!r}: the block is not a "
                                      "StatePI or StateP")
                record = {"scenario": plan.scenario.name, "run": built.run.label,
                          **built.gains, "plant": dataclasses.asdict(built.run.plant)}
                fb = fmu_block_for(built.block, tmp, f"run{i + 1}", record)
                blocks.append(fb)
                runs.append(dataclasses.replace(built, block=fb))
            yield dataclasses.replace(plan, runs=tuple(runs))
        finally:
            for fb in blocks:
                fb.close()
