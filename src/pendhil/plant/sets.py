r"""Parameter sets of the pneumatic pendulum, each value with its source.

``PARAMETER_SETS[name]`` is a :class:`PendulumParams` with the pneumatic actuator;
``SOURCES[name][field]`` says where each value that differs from the defaults comes
from, or that it is an assumption. The scenario key ``plant.set`` (and ``pendhil design
--set``) picks one; the ``[plant]`` table's own keys then override it.

``paper``: the paper's appendix (Wiboonjaroen & Sujitjorn; the rig of Zilic, Pavkovic &
Zorc 2009) for everything it gives, the actuator values of docs/pneumatic-model.md (the
Festo MPYE-5-1/8-HF valve; V_dead, b_cr, leak, spool: assumptions) for what it does not.

``zagreb-fsb``: the published lab rig of this kind (University of Zagreb, FSB; DESIGN.md
§7): SMC CDY1S15H-500 rodless cylinder (bore 15 mm, 0.5 m stroke), Festo
MPYE-5-1/8-HF-010-B valve (700 l/min), 6 bar working pressure, slider 1.5 kg, pendulum
0.06 kg with its centre of mass at 0.18 m. Its magnetic coupling (SMC CY1B table, bore 15:
holding force 137 N) is :data:`COUPLINGS`\ ``["zagreb-fsb"]``, a
:class:`~pendhil.plant.coupling.MagneticCoupling` for the plant FMU's ``F_hold`` and
``m_piston`` (kept beside the :class:`PendulumParams`, whose fields are the scenario's
``[plant]`` keys: a scenario runs the rigid coupling). Friction and the paper actuator's
K0, Ω0, ζ, T_D are not published for this rig: the paper's values, marked as assumptions.
"""

from __future__ import annotations

import math
from types import MappingProxyType

from .coupling import MagneticCoupling
from .params import ParameterError, PendulumParams

_PISTON_15MM = math.pi * 0.015**2 / 4.0  # 1.767e-4 m²

#: Holding force of the Zagreb rig's magnetic coupling (SMC CY1B, bore 15), N.
MAGNET_HOLDING_FORCE = 137.0

_PAPER = PendulumParams(actuator="pneumatic")
_ZAGREB = _PAPER.replace(
    A_p=_PISTON_15MM, V_0=_PISTON_15MM * 0.5, stroke=0.25, p_s=7e5, p_0=1e5,
    m_s=1.5, m_p=0.06, L=0.18)

PARAMETER_SETS = MappingProxyType({"paper": _PAPER, "zagreb-fsb": _ZAGREB})

#: The magnetic coupling of the sets whose cylinder is a rodless one with a published
#: holding force (the paper's rig names none: rigid).
COUPLINGS = MappingProxyType({"zagreb-fsb": MagneticCoupling(F_hold=MAGNET_HOLDING_FORCE,
                                                             m_piston=0.05)})
COUPLING_SOURCES = MappingProxyType({"zagreb-fsb": MappingProxyType({
    "F_hold": "SMC CY1B series catalogue, holding force table: bore 15 mm → 137 N",
    "m_piston": "assumption: piston with its magnet rings for a 15 mm bore, ≈ 50 g "
                "(not published)",
})})

_ACTUATOR_SOURCES = {
    "V_dead": "assumption: ports + ≈ 0.4 m of 4 mm tubing per chamber",
    "T_s": "ISO 6358 reference temperature (supply at room temperature)",
    "C_valve": "Festo MPYE-5-1/8-HF: q_n = 700 l/min ANR at 7.013 → 6.013 bar abs, "
               "C = q_n/(60000·p1·φ(p2/p1)) with b_cr = 0.3",
    "b_cr": "assumption (not published for the MPYE)",
    "r_lam": "assumption (laminar tail of the flow function)",
    "leak": "assumption (null leakage, fraction of C_valve)",
    "omega_v": "assumption: the MPYE's ≈ 100 Hz spool corner",
    "zeta_v": "assumption",
    "n_poly": "Richer & Hurmuzlu 2000 (JDSMC 122:416): polytropic n ≈ 1.2",
}

SOURCES = MappingProxyType({
    "paper": MappingProxyType({
        **{k: "paper, appendix" for k in ("m_s", "m_p", "L", "A_p", "V_0", "p_s", "p_0",
                                           "K_v", "K_0", "Omega_0", "zeta", "T_D", "F_s",
                                           "F_c", "b", "delta", "v_s")},
        "stroke": "paper: V_0 = A_p · 0.5 m → 0.5 m stroke",
        **_ACTUATOR_SOURCES}),
    "zagreb-fsb": MappingProxyType({
        "A_p": "SMC CDY1S15H-500: bore 15 mm → π·0.015²/4 = 1.767e-4 m²",
        "V_0": "A_p × 0.5 m stroke",
        "stroke": "SMC CDY1S15H-500: 0.5 m stroke",
        "p_s": "6 bar working pressure (gauge) → 7 bar abs supply",
        "p_0": "atmosphere, 1 bar abs",
        "m_s": "published rig: slider 1.5 kg",
        "m_p": "published rig: pendulum 0.06 kg",
        "L": "published rig: centre of mass at 0.18 m (half length of a uniform rod)",
        **{k: "assumption: the paper's value (not published for this rig)"
           for k in ("K_v", "K_0", "Omega_0", "zeta", "T_D", "F_s", "F_c", "b", "delta",
                     "v_s")},
        **_ACTUATOR_SOURCES}),
})


def parameter_set(name: str) -> PendulumParams:
    """The named set (:data:`PARAMETER_SETS`); ParameterError naming the known ones."""
    if not isinstance(name, str) or name not in PARAMETER_SETS:
        raise ParameterError(f"unknown parameter set {name!r} (known: "
                             f"{', '.join(PARAMETER_SETS)})")
    return PARAMETER_SETS[name]
