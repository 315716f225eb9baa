"""FmuRig: the plant FMU as a :class:`pendhil.loop.Rig` (virtual time, no transport).

``read()`` gives the FMU's outputs after the last step as a :class:`Measurement`: the
measured y = [x, θ, F] through the sensor model and, with ``full_state``, the true six
states (the paper's assumption). The measured force is the force that acts on the slider,
F_a = A_p (p_A − p_B) from the FMU's chamber pressures (the FMU's ``F_a`` output: the
paper actuator's pressures are consistent with it, the pneumatic ones are its states), so
a rig's two pressure sensors and the generic quantiser measure the same F_a. Two sensor
models: :class:`WireSensors`, exactly what the controller decodes from CAN (the virtual
rig's own quantiser, :class:`pendhil.can.virtual_rig.SensorModel`, on the DBC's scales: x
and θ rounded to the encoder counts, F = A_p (p_A − p_B) from the two quantised pressures
— the same numbers ``pendhil hil`` sees), or :class:`QuantisingSensors`, a generic
quantiser with Gaussian noise for what-if studies (user-given steps on x, θ and F_a
directly; the noise drawn in numpy). The Measurement is the rig's own, updated in place by
every read (no allocation per step): copy it (``dataclasses.replace``) to keep one.
``write(u)`` sets the FMU's valve input for the next step; the disturbance inputs set by
:meth:`FmuRig.disturb` stay as they are. ``applied()`` (only with ``track_force``) reports
the command the actuator really delivers: while the cylinder force sits at its limit
±A_p(p_s − p_0) and u pushes beyond, that is ±u_force_limit, else u clamped to the valve
range (the pneumatic actuator has no such limit: its held F stays 0).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from ..can.sensors import SensorModel as WireQuantiser
from ..loop import Measurement
from ..scenario.wire import wire_frames
from .plant import FmuPlant


class QuantisingSensors:
    """y = q·round((v + n)/q) per channel: q the quantisation step (0: none), n ~ N(0, σ²).

    The noise is drawn in numpy: row k of ``σ · standard_normal((·, 3))`` of
    ``numpy.random.default_rng(seed)`` belongs to read k (x, θ, F; a channel with σ = 0
    uses none of its column), drawn in blocks. Every loop takes its rows from the same
    stream (:meth:`noise_rows`), so the python and the native loop measure the same
    numbers; a draw of n rows at once equals n draws of one row.
    """

    #: rows drawn at once for the per-read path
    BLOCK = 4096

    def __init__(self, resolution: Sequence[float] = (0.0, 0.0, 0.0),
                 noise: Sequence[float] = (0.0, 0.0, 0.0), seed: int | None = 1) -> None:
        self.resolution = tuple(float(v) for v in resolution)
        self.noise = tuple(float(v) for v in noise)
        if len(self.resolution) != 3 or len(self.noise) != 3:
            raise ValueError("the sensor model needs 3 resolutions and 3 noise levels "
                             "(x, theta, F)")
        self._rng = np.random.default_rng(seed)
        self._sigma = np.array(self.noise, dtype=float)
        self.noisy = any(s > 0.0 for s in self.noise)
        self._rows: list[list[float]] = []
        self._pos = 0
        self.active = any(self.resolution) or self.noisy

    def noise_rows(self, n: int) -> NDArray[np.float64]:
        """The next ``n`` rows of noise (n × 3, σ·N(0, 1)), consumed from the stream."""
        rows: NDArray[np.float64] = self._sigma * self._rng.standard_normal((n, 3))
        return rows

    def _next_noise(self) -> list[float]:
        if self._pos == len(self._rows):
            self._rows = self.noise_rows(self.BLOCK).tolist()
            self._pos = 0
        row = self._rows[self._pos]
        self._pos += 1
        return row

    def measure(self, x: float, theta: float, F: float) -> tuple[float, float, float]:
        """The measured (x, θ, F) (one row of noise when any σ > 0)."""
        q, s = self.resolution, self.noise
        v = [x, theta, F]
        n = self._next_noise() if self.noisy else None
        for c in range(3):
            if n is not None and s[c] > 0.0:
                v[c] += n[c]
            if q[c] > 0.0:
                v[c] = q[c] * round(v[c] / q[c])
        return v[0], v[1], v[2]

    def measure_outputs(self, o: Sequence[float], F: float) -> tuple[float, float, float]:
        """The measured (x, θ, F) from the 9 FMU outputs and the acting force F (N)."""
        return self.measure(o[0], o[2], F)


@dataclass(frozen=True)
class WireChannel:
    """One sensor signal on the wire: the value the controller decodes from v (SI) is
    clamp(round((v − offset) / scale), raw_min, raw_max) · step — round half to even,
    as Python's ``round`` (the DBC signal's scale and offset; ``step`` the signal scale
    :class:`~pendhil.can.sensors.SensorModel` multiplies the counts by)."""

    offset: float
    scale: float
    raw_min: int
    raw_max: int
    step: float


class WireSensors:
    """y = [x, θ, F] as the controller decodes it from the bus: the virtual rig's sensor
    quantiser on the DBC (one implementation, :class:`pendhil.can.virtual_rig.SensorModel`)
    and the force from the two quantised chamber pressures, F = A_p (p_A − p_B), as
    ``CanRig.read`` computes it. No noise (the virtual rig adds none)."""

    active = True

    def __init__(self, params: Any) -> None:
        self._frames = wire_frames()
        self._q = WireQuantiser(contract=cast(Any, self._frames), params=params)
        #: the piston area A_p, m²: the measured F = A_p (p_A − p_B) (N, pressures in Pa)
        self.A_p = float(params.A_p)

    def measure_outputs(self, o: Sequence[float], F: float) -> tuple[float, float, float]:
        """The measured (x, θ, F) from the 9 FMU outputs (F from the quantised pressures;
        the acting force ``F`` itself is not used)."""
        del F
        x, th, pa, pb, _ = self._q.counts(o)  # type: ignore[arg-type]
        return x, th, self.A_p * (pa - pb)

    def channels(self) -> tuple[WireChannel, WireChannel, WireChannel, WireChannel]:
        """The channels :meth:`measure_outputs` quantises, in its order: x (m), θ (rad),
        p_A and p_B (Pa) — the numbers a twin of this sensor model computes with."""
        q, e, p = self._q, self._frames.encoder, self._frames.pressure

        def channel(frame: Any, name: str, step: float) -> WireChannel:
            sig = frame.signals[frame.index[name]]
            return WireChannel(sig.offset, sig.scale, sig.raw_min, sig.raw_max, step)

        return (channel(e, "Position", q.q_x), channel(e, "Angle", q.q_theta),
                channel(p, "PressureA", q.q_p), channel(p, "PressureB", q.q_p))


@dataclass(frozen=True)
class ForceModel:
    """How :class:`FmuRig` measures the acting force and reports the applied command.

    ``A_p`` (m²): the acting force is F_a = A_p (p_A − p_B) (N, from the FMU's chamber
    pressures in Pa); None: F_a is the FMU's force output F (an FMU without pressures).
    ``applied()`` (``track_force`` only) clamps u to ±``u_max`` (V, the valve range) and
    gives ±``u_force`` (V, the force-limited command) while |F| ≥ ``f_max`` (N, the force
    limit less 1e−9 of it) and u pushes further out."""

    A_p: float | None
    f_max: float
    u_force: float
    u_max: float


class FmuRig:
    """The FMU plant behind the :class:`pendhil.loop.Rig` protocol (see the module doc)."""

    def __init__(self, plant: FmuPlant, *,
                 sensors: QuantisingSensors | WireSensors | None = None,
                 full_state: bool = True, track_force: bool = False) -> None:
        self.plant = plant
        self.sensors = sensors if sensors is not None and sensors.active else None
        self.full_state = full_state
        self.u = 0.0
        self.F_dist = 0.0
        self.tau_dist = 0.0
        self.safe_state = False
        p = plant.params
        #: the acting force is A_p (p_A − p_B) from the chamber pressures (the FMU's F_a,
        #: equal by construction in both actuators); an FMU without pressures: its F
        self.force = ForceModel(A_p=p.A_p if plant.has("p_A") and plant.has("p_B") else None,
                                f_max=p.force_limit * (1.0 - 1e-9), u_force=p.u_force_limit,
                                u_max=p.u_max)
        # the per-step paths read them as plain attributes
        self._A_p, self._f_max = self.force.A_p, self.force.f_max
        self._u_force, self._u_max = self.force.u_force, self.force.u_max
        if track_force:
            self.applied = self._applied
        self._m = Measurement(plant.time, 0.0, 0.0, 0.0, False, None)
        self._inputs = plant.inputs

    def read(self, _isfinite: Callable[[float], bool] = math.isfinite) -> Measurement:
        """The outputs after the last FMU step (time = the FMU's time); the rig's own
        Measurement, overwritten by the next read."""
        plant = self.plant
        o = plant.last
        m = self._m
        m.t = plant.time
        a = self._A_p
        F_a = o[4] if a is None else a * (o[6] - o[7])
        if self.sensors is None:
            x = m.x = o[0]
            th = m.theta = o[2]
            F = m.F = F_a
        else:
            x, th, F = self.sensors.measure_outputs(o, F_a)
            m.x = x
            m.theta = th
            m.F = F
        m.valid = _isfinite(x + th + F)
        if self.full_state:
            m.state = o[:6]  # type: ignore[assignment]
        return m

    def write(self, u: float) -> None:
        """Valve command u (V about neutral) for the next step (ignored in the safe state)."""
        if self.safe_state:
            return
        self.u = u
        self._inputs[0] = u  # the FMU's input u; F_dist, tau_dist as disturb() set them

    def safe(self) -> None:
        """Valve to neutral (u = 0) and keep it there."""
        self.safe_state = True
        self.u = 0.0
        self.plant.set_input(0.0, self.F_dist, self.tau_dist)

    def disturb(self, F_dist: float, tau_dist: float) -> None:
        """Disturbance inputs (N on the slider, N·m on the pendulum) from the next step."""
        self.F_dist = F_dist
        self.tau_dist = tau_dist
        self.plant.set_input(self.u, F_dist, tau_dist)

    def _applied(self) -> float:
        u = max(-self._u_max, min(self._u_max, self.u))
        F = self.plant.last[4]
        if F >= self._f_max and u > self._u_force:
            return self._u_force
        if F <= -self._f_max and u < -self._u_force:
            return -self._u_force
        return u
