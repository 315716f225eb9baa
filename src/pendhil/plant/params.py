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
#: The actuator in front of the mechanics (FMU Integer parameter ``actuator``, 0 / 1):
#: "paper", the third-order linear force model of eq. (22); "pneumatic", two chambers
#: filled and emptied through a proportional valve (docs/pneumatic-model.md).
ACTUATORS = ("paper", "pneumatic")
#: The text parameters that are Integer parameters of the plant FMU: name → the values in
#: the order of their integer codes (0, 1, …).
ENUM_PARAMETERS: dict[str, tuple[str, ...]] = {
    "friction": FRICTION_MODELS, "td_coupling": TD_COUPLINGS, "actuator": ACTUATORS}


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
    td_coupling  "cart" (paper) or "consistent" (see TD_COUPLINGS); no effect with the
                 pneumatic actuator (its force acts on slider and rod alike)
    actuator     "paper" (eq. 22, default) or "pneumatic" (see ACTUATORS)

    The pneumatic actuator (docs/pneumatic-model.md; used only with actuator =
    "pneumatic"; with the paper set p_s, p_0, A_p and stroke above are its supply,
    exhaust, piston and half stroke):

    V_dead     dead volume of each chamber, m³                 5e-6 (assumption: ports +
               ≈ 0.4 m of 4 mm tubing)
    T_s        supply air temperature, K                        293.15 (ISO 6358's T0)
    C_valve    ISO 6358 sonic conductance of one fully open     2.75e-8 (Festo
               metering edge, m³/(s·Pa)                         MPYE-5-1/8-HF, 700 l/min
               ANR at 7.013 → 6.013 bar abs with b_cr 0.3:
               C = q_n/(60000·p1·φ(p2/p1)) = 2.7502e-8)
    b_cr       critical pressure ratio, in (0, 1)               0.3 (assumption: not
               published for the MPYE)
    r_lam      ratio above which the flow is linear in (1 − r), 0.995 (assumption)
               in (b_cr, 1)
    leak       leakage conductance of every edge at null, as    0.002 (assumption)
               a fraction of C_valve, ≥ 0
    omega_v    spool natural frequency, rad/s                   2π·100 (assumption, the
               MPYE's ≈ 100 Hz corner)
    zeta_v     spool damping ratio                              0.7 (assumption)
    n_poly     polytropic exponent of the chambers, [1, 1.4]    1.2 (Richer & Hurmuzlu)
    p_A_start, initial chamber pressures, Pa abs; 0 = the       0 (the equilibrium)
    p_B_start  valve-at-null equilibrium, else in [p_0, p_s]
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
    actuator: str = "paper"
    V_dead: float = 5e-6
    T_s: float = 293.15
    C_valve: float = 2.75e-8
    b_cr: float = 0.3
    r_lam: float = 0.995
    leak: float = 0.002
    omega_v: float = 2.0 * math.pi * 100.0
    zeta_v: float = 0.7
    n_poly: float = 1.2
    p_A_start: float = 0.0
    p_B_start: float = 0.0

    def __post_init__(self) -> None:
        positive = ("m_s", "m_p", "L", "A_p", "V_0", "p_s", "p_0", "K_0", "Omega_0", "zeta",
                    "delta", "v_s", "g", "stroke", "u_max", "V_dead", "T_s", "C_valve",
                    "omega_v", "zeta_v")
        nonnegative = ("K_v", "T_D", "F_s", "F_c", "b", "leak", "p_A_start", "p_B_start")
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
        if self.actuator not in ACTUATORS:
            raise ParameterError(
                f"actuator must be one of {ACTUATORS}, got {self.actuator!r}")
        for name in ("b_cr", "r_lam", "n_poly"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) \
                    or not math.isfinite(value):
                raise ParameterError(f"{name} must be a finite number, got {value!r}")
        if not 0.0 < self.b_cr < 1.0:
            raise ParameterError(
                f"critical pressure ratio b_cr must lie in (0, 1), got {self.b_cr!r}")
        if not self.b_cr < self.r_lam < 1.0:
            raise ParameterError(
                f"laminar-tail ratio r_lam must lie in (b_cr, 1) = ({self.b_cr!r}, 1), got "
                f"{self.r_lam!r}")
        if not 1.0 <= self.n_poly <= 1.4:
            raise ParameterError(
                f"polytropic exponent n_poly must lie in [1, 1.4], got {self.n_poly!r}")
        for name in ("p_A_start", "p_B_start"):
            value = getattr(self, name)
            if value != 0.0 and not self.p_0 <= value <= self.p_s:
                raise ParameterError(
                    f"{name}={value!r} Pa must be 0 (the valve-at-null equilibrium) or lie "
                    f"in [p_0, p_s] = [{self.p_0!r}, {self.p_s!r}] Pa")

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
TEXT_PARAMETERS = ("friction", "td_coupling", "actuator")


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
