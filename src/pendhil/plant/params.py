"""Physical parameters of the pneumatic inverted pendulum (paper, Appendix).

All values are SI: kg, m, m², m³, Pa, N, s, V. The appendix gives pressures in bar;
1 bar = 1e5 Pa here. The names are also the parameter names of the plant FMU's model
description, so a value set here can be handed to the FMU unchanged.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ..errors import PendhilError

#: Friction models understood by the plant (and the FMU's integer parameter ``friction``).
FRICTION_MODELS = ("off", "viscous", "stribeck")
#: Where the lead term T_D·Ḟ of the applied force acts (FMU parameter ``td_coupling``):
#: "cart" as in the paper's eq. (23)/(24) (cart equation only), "consistent" in both
#: the cart and the pendulum equations (the force really applied to the slider).
TD_COUPLINGS = ("cart", "consistent")


class ParameterError(PendhilError, ValueError):
    """A plant parameter has a value that is physically meaningless."""


@dataclass(frozen=True, slots=True)
class PendulumParams:
    """Appendix values of the paper, plus the plant options the paper leaves out.

    Appendix (Wiboonjaroen & Sujitjorn; model of Zilic, Pavkovic & Zorc 2009):

    m_s      slider + piston mass, kg                     0.91
    m_p      pendulum mass, kg                            0.06
    L        pendulum half-length (total length 2L), m    0.2
    A_p      piston cross-section, m²                     1.8e-4
    V_0      total air volume, m³                         9e-5
    p_s      air supply pressure, Pa                      10 bar
    p_0      atmospheric pressure, Pa                     1 bar
    K_v      proportional valve gain parameter, N·kg·s/V  3.9e-6 (printed as "K_p"; renamed
             here so it is not confused with the state-P gain Kp)
    K_0      applied force model gain, N/V                62.1
    Omega_0  applied force model natural frequency, rad/s 28
    zeta     applied force model damping ratio            0.68
    T_D      applied force model lead time constant, s    0.037
    F_s      breakaway (static) friction, N               31.2
    F_c      Coulomb friction, N                          14.5
    b        viscous friction coefficient, N·s/m          26
    delta    Stribeck exponent                            1
    v_s      Stribeck speed, m/s                          0.02
    g        gravitational acceleration, m/s²             9.81 (reproduces eq. 24's numbers)

    Not in the paper (plant options, documented in fmu/README.md):

    stroke       half-stroke of the slider: end stops at ±stroke, m     0.25
    u_max        valve range about its neutral: |u| ≤ u_max, V           5.0 (0–10 V valve,
                 5 V neutral, Festo MPYE type)
    friction     "stribeck" (default, with stick-slip), "viscous" (b·ẋ only) or "off"
    td_coupling  "cart" (paper) or "consistent" (see TD_COUPLINGS)
    """

    m_s: float = 0.91
    m_p: float = 0.06
    L: float = 0.2
    A_p: float = 1.8e-4
    V_0: float = 9e-5
    p_s: float = 10e5
    p_0: float = 1e5
    K_v: float = 3.9e-6
    K_0: float = 62.1
    Omega_0: float = 28.0
    zeta: float = 0.68
    T_D: float = 0.037
    F_s: float = 31.2
    F_c: float = 14.5
    b: float = 26.0
    delta: float = 1.0
    v_s: float = 0.02
    g: float = 9.81
    stroke: float = 0.25
    u_max: float = 5.0
    friction: str = "stribeck"
    td_coupling: str = "cart"

    def __post_init__(self) -> None:
        positive = ("m_s", "m_p", "L", "A_p", "V_0", "p_s", "p_0", "K_0", "Omega_0", "zeta",
                    "delta", "v_s", "g", "stroke", "u_max")
        nonnegative = ("K_v", "T_D", "F_s", "F_c", "b")
        for name in positive + nonnegative:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ParameterError(f"{name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f"{name} must be finite, got {value!r}")
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in nonnegative:
            if getattr(self, name) < 0.0:
                raise ParameterError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.p_s <= self.p_0:
            raise ParameterError(
                f"supply pressure p_s={self.p_s!r} Pa must exceed atmospheric p_0={self.p_0!r} Pa")
        if self.F_s < self.F_c:
            raise ParameterError(
                f"breakaway friction F_s={self.F_s!r} N must be >= Coulomb friction "
                f"F_c={self.F_c!r} N")
        if self.friction not in FRICTION_MODELS:
            raise ParameterError(
                f"friction must be one of {FRICTION_MODELS}, got {self.friction!r}")
        if self.td_coupling not in TD_COUPLINGS:
            raise ParameterError(
                f"td_coupling must be one of {TD_COUPLINGS}, got {self.td_coupling!r}")

    # ---- derived values -------------------------------------------------------------
    @property
    def force_limit(self) -> float:
        """Largest cylinder force magnitude A_p (p_s − p_0), N (≈ 162 N)."""
        return self.A_p * (self.p_s - self.p_0)

    @property
    def u_force_limit(self) -> float:
        """Steady-state command that produces the force limit, F_max / K_0, V (≈ 2.61 V).

        This, not the valve range, is the effective actuator limit of the loop: an
        anti-windup that only knows ±u_max never engages.
        """
        return self.force_limit / self.K_0

    @property
    def rod_inertia_com(self) -> float:
        """Moment of inertia of the uniform rod about its centre, m_p (2L)²/12, kg·m²."""
        return self.m_p * self.L**2 / 3.0

    @property
    def total_mass(self) -> float:
        """m_s + m_p, kg."""
        return self.m_s + self.m_p

    def replace(self, **changes: Any) -> PendulumParams:
        """A copy with some values changed (validated like the constructor)."""
        return dataclasses.replace(self, **changes)

    def as_dict(self) -> dict[str, float | str]:
        """Every parameter by name (the FMU's parameter names), for logs and the FMU."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if not f.name.startswith("_")}


#: The parameters that hold text (all others are numbers in SI units).
TEXT_PARAMETERS = ("friction", "td_coupling")


def params_from_mapping(data: Mapping[str, Any], where: str = "plant parameters"
                        ) -> PendulumParams:
    """:class:`PendulumParams` from a mapping of some parameter names to values (the rest
    keep the appendix defaults), as read from a TOML/JSON file.

    Guarantees: every key is a parameter name; numbers are int/float (not bool, not
    null, not text, not a table) and finite; ``friction``/``td_coupling`` are strings;
    then the physical checks of :class:`PendulumParams`. Raises :class:`ParameterError`
    naming ``where`` and the key.
    """
    names = [f.name for f in dataclasses.fields(PendulumParams)]
    kw: dict[str, Any] = {}
    for key, value in data.items():
        if key not in names:
            raise ParameterError(
                f"{where}: unknown parameter {key!r} (known: {', '.join(names)})")
        if key in TEXT_PARAMETERS:
            if not isinstance(value, str):
                raise ParameterError(
                    f"{where}: {key} must be a string, got {value_kind(value)}")
        elif isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(
                f"{where}: {key} must be a number (SI units), got {value_kind(value)}")
        elif not math.isfinite(value):
            raise ParameterError(f"{where}: {key} must be finite, got {value!r}")
        kw[key] = value
    try:
        return PendulumParams(**kw)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def value_kind(value: Any) -> str:
    """What a value read from a file is, for messages: 'null', 'a boolean True',
    'a table/object {…}', 'an array […]', 'a string '…'', 'a number 1.5'."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        kind = "a boolean"
    elif isinstance(value, Mapping):
        kind = "a table/object"
    elif isinstance(value, (list, tuple)):
        kind = "an array"
    elif isinstance(value, str):
        kind = "a string"
    elif isinstance(value, (int, float)):
        kind = "a number"
    else:
        kind = f"a value of type {type(value).__name__}"
    return f"{kind} {value!r}"
