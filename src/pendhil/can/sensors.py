"""The rig's sensors as the controller sees them, and what the virtual rig needs of a plant.

:class:`SensorModel` quantises the plant FMU's outputs exactly as the wire does (the value
``decode(encode(v))`` of the DBC signal); :class:`Plant` is the part of
``pendhil.cosim.FmuPlant`` the virtual rig drives.
"""

from __future__ import annotations

from typing import Protocol

from ..plant import PendulumParams
from .contract import WireContract, load_contract


class Plant(Protocol):
    """What the rig needs of ``pendhil.cosim.FmuPlant``."""

    def set_input(self, u: float, F_dist: float = 0.0, tau_dist: float = 0.0) -> None: ...
    def step(self, dt: float) -> None: ...
    def outputs(self) -> tuple[float, ...]: ...


class SensorModel:
    """Quantisation of the rig's sensors: exactly what arrives after the wire (the value
    ``decode(encode(v))`` of the DBC signal). ``sample(outputs)`` takes the 9 FMU outputs
    and returns (x, θ, p_A, p_B, p_supply) as the controller will decode them."""

    def __init__(self, contract: WireContract | None = None,
                 params: PendulumParams | None = None) -> None:
        c = contract or load_contract()
        e, p = c.encoder, c.pressure
        self.q_x = e.signals[e.index["Position"]].scale
        self.q_theta = e.signals[e.index["Angle"]].scale
        self.q_p = p.signals[p.index["PressureA"]].scale
        self.q_supply = p.signals[p.index["Supply"]].scale
        self._enc, self._pres = e, p
        self.p_supply = (params or PendulumParams()).p_s

    def counts(self, outputs: tuple[float, ...]) -> tuple[float, float, float, float, float]:
        """The sensor values rounded to their resolution and saturated at the signals'
        ranges, in SI units."""
        e, p = self._enc, self._pres
        x = e.to_raw("Position", outputs[0]) * self.q_x
        th = e.to_raw("Angle", outputs[2]) * self.q_theta
        pa = p.to_raw("PressureA", outputs[6]) * self.q_p
        pb = p.to_raw("PressureB", outputs[7]) * self.q_p
        ps = p.to_raw("Supply", self.p_supply) * self.q_supply
        return x, th, pa, pb, ps

    sample = counts
