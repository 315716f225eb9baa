"""The control loop, written once for every rig: read → estimate → control → write.

The loop never knows which rig it drives (DESIGN.md §1): :class:`FmuRig` in
co-simulation (virtual time), ``CanRig`` over a python-can bus in hardware-in-the-loop
(wall time). Who calls :meth:`ControlLoop.tick` decides the timing: the co-simulation
master between FMU steps, the HIL runner at 1 kHz deadlines.

Sign convention: u = Kp x + w, u in volts relative to the valve neutral.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

#: Controller status flags (bit field), shared by the blocks, the recorder and the logs.
FLAG_SATURATED = 1  # the requested u was outside the output limits and was clamped
FLAG_ANTIWINDUP = 2  # the anti-windup acted on the integrator this step
FLAG_HELD = 4  # output held (fault input or non-finite state): hold-last or safe value
FLAG_RATE_LIMITED = 8  # the rate limit clamped the change of u
FLAG_SAFE = 16  # the loop is in its safe state (valve neutral, controller held)


@dataclass(slots=True)
class Measurement:
    """What a rig returns from :meth:`Rig.read` (SI units).

    ``x``, ``theta`` and ``F`` are the measured outputs y = [x, θ, F] of eq. (25).
    ``state`` is the true six-state vector when the rig knows it (the FMU rig; the paper's
    full-state assumption), else ``None``. ``valid`` is False when the rig could not give
    fresh, trustworthy data this cycle (stale or rejected frames); ``t`` is the sample
    time of the measurement on the loop's clock, ``t_rx`` the wall-clock time the newest
    data arrived (NaN when not applicable).
    """

    t: float
    x: float
    theta: float
    F: float
    valid: bool = True
    state: tuple[float, float, float, float, float, float] | None = None
    t_rx: float = math.nan


class Rig(Protocol):
    """A plant the loop can drive: the FMU in co-simulation, a CAN node in HIL."""

    def read(self) -> Measurement:
        """The newest measurement (never blocks longer than the rig's own timeout)."""
        ...

    def write(self, u: float) -> None:
        """Apply the valve command u (V, relative to neutral) for the next period."""
        ...

    def safe(self) -> None:
        """Take the actuator to its safe state (valve neutral) and keep it there."""
        ...


class Controller(Protocol):
    """A discrete control block (state-PI or state-P) stepped once per period."""

    flags: int

    def step(self, x: Sequence[float], ref: Sequence[float] | None = None) -> float:
        """u for the state (estimate) x; advances the block's internal state."""
        ...

    def hold(self) -> float:
        """The held output (hold-last or safe) without advancing; sets FLAG_HELD."""
        ...


class Estimator(Protocol):
    """Reconstructs the six states from a measurement and the last applied input."""

    def update(self, m: Measurement, u_prev: float) -> Sequence[float]:
        """x̂ for this period (the estimate the controller uses now)."""
        ...
