"""The rodless cylinder's magnetic coupling in numpy (docs/pneumatic-model.md, "The magnetic
coupling"): the piston and the slider as two bodies joined by a coupling that holds while
the force it transmits stays below F_hold and slips above it.

The model (the contract with the plant FMU's parameters ``F_hold``, ``m_piston`` and its
states ``coupling_offset`` d = x_piston − x, ``coupling_slip_velocity`` w = ẋ_piston − ẋ):

* **holding** (d constant, w = 0): one rigid body, exactly the equations of
  :func:`pendhil.plant.pneumatic.derivatives` with the chambers at x + d. The coupling
  transmits F_k = F_a − m_piston·ẍ (the piston's own Newton equation; the piston's seal
  friction is part of the slider's friction law, as in the rigid model);
* **slipping** (|F_k| would exceed F_hold): the coupling transmits ±F_hold in the
  direction of w (a force-limited coupling, like a slipping clutch); the slider (mass
  m_s − m_piston) moves under F_k in place of F_a, the piston under F_a − F_k; it holds
  again when w crosses zero with |F_k| < F_hold. The energy a slip dissipates is
  F_hold·∫|w| dt.

Units SI, F_k > 0 pulls the slider towards +x. What it leaves out: the coupling's
compliance (a few mm of offset before it slips), the magnetic force's dependence on the
offset after it slips (pole skipping), and the head stop of a decoupled piston (the FMU
ends a run with an error when it would be reached).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from .params import ParameterError, PendulumParams
from .pneumatic import Vector, actuator_derivatives, smooth_friction

#: The coupling's states, after :data:`pendhil.plant.pneumatic.STATE_NAMES`.
COUPLING_STATE_NAMES = ("coupling_offset", "coupling_slip_velocity")
COUPLING_STATE_UNITS = ("m", "m/s")


@dataclass(frozen=True)
class MagneticCoupling:
    """F_hold: holding force, N (> 0; the FMU's F_hold = 0 is the rigid coupling);
    m_piston: mass of the piston with its magnets, kg, part of the moving mass m_s."""

    F_hold: float
    m_piston: float = 0.05

    def __post_init__(self) -> None:
        for name in ("F_hold", "m_piston"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0.0:
                raise ParameterError(f"magnetic coupling: {name} must be a finite number "
                                     f"> 0, got {value!r}")

    def check(self, p: PendulumParams) -> None:
        """ParameterError unless the piston is a part of the moving mass (m_piston < m_s)."""
        if not self.m_piston < p.m_s:
            raise ParameterError(f"magnetic coupling: m_piston={self.m_piston!r} kg must be "
                                 f"less than the moving mass m_s={p.m_s!r} kg")

    def fmu_parameters(self) -> dict[str, float]:
        """The plant FMU's parameters for this coupling."""
        return {"F_hold": float(self.F_hold), "m_piston": float(self.m_piston)}


def derivatives(state: ArrayLike, u: float, p: PendulumParams, c: MagneticCoupling,
                slip: int, *, F_dist: float = 0.0, tau_dist: float = 0.0) -> Vector:
    """d/dt of [x, ẋ, θ, θ̇, p_A, p_B, s, ṡ, d, w] with the coupling holding (slip = 0) or
    slipping with the piston faster (+1) or slower (−1) than the slider; the smooth
    friction branch of :mod:`pendhil.plant.pneumatic`."""
    if slip not in (-1, 0, 1):
        raise ValueError(f"slip must be -1, 0 or +1, got {slip!r}")
    x, v, th, w, pa, pb, s, sd, d, wr = (float(q) for q in np.asarray(state, dtype=float))
    dpa, dpb, sdd = actuator_derivatives(x + d, v + wr, pa, pb, s, sd, u, p)
    fa = p.A_p * (pa - pb)
    fk = slip * c.F_hold if slip else fa
    m_sl = p.m_s - c.m_piston if slip else p.m_s
    fr = smooth_friction(v, p)
    sn, cs = math.sin(th), math.cos(th)
    M = m_sl + p.m_p
    cent = p.m_p * p.L * w * w * sn
    torque = p.m_p * p.g * p.L * sn + tau_dist
    n_x = fk + F_dist + cent - 0.75 * cs * torque / p.L
    ddx = (n_x - fr) / (m_sl + p.m_p * (1.0 - 0.75 * cs * cs))
    ddth = ((0.75 * p.g / p.L) * sn + 0.75 * tau_dist / (p.m_p * p.L**2)
            - 0.75 * cs / (p.L * M) * (fk + F_dist + cent - fr)) \
        / (1.0 - 0.75 * p.m_p / M * cs * cs)
    dwr = (fa - fk) / c.m_piston - ddx if slip else 0.0
    return np.array([v, ddx, w, ddth, dpa, dpb, sd, sdd, wr if slip else 0.0, dwr])


def coupling_force(state: ArrayLike, u: float, p: PendulumParams, c: MagneticCoupling,
                   *, F_dist: float = 0.0, tau_dist: float = 0.0) -> float:
    """F_k = F_a − m_piston·ẍ, N: the force the holding coupling transmits to the slider
    (it slips once |F_k| reaches F_hold)."""
    s = np.asarray(state, dtype=float)
    ddx = derivatives(s, u, p, c, 0, F_dist=F_dist, tau_dist=tau_dist)[1]
    return float(p.A_p * (s[4] - s[5]) - c.m_piston * ddx)


def energy(state: ArrayLike, p: PendulumParams, c: MagneticCoupling) -> float:
    """Kinetic + potential energy of slider, piston and rod plus the chambers'
    Σ p V/(n − 1), J (what a closed valve, no friction and no load conserve, and what a
    slip lowers by F_hold·∫|w| dt)."""
    x, v, th, w, pa, pb, _, _, d, wr = (float(q) for q in np.asarray(state, dtype=float))
    va = p.V_dead + p.A_p * (p.stroke + x + d)
    vb = p.V_dead + p.A_p * (p.stroke - x - d)
    kin = 0.5 * (p.m_s - c.m_piston) * v * v + 0.5 * c.m_piston * (v + wr) ** 2 \
        + 0.5 * p.m_p * (v * v + 2.0 * v * p.L * w * math.cos(th) + (4.0 / 3.0) * (p.L * w) ** 2)
    pot = p.m_p * p.g * p.L * math.cos(th)
    return kin + pot + (pa * va + pb * vb) / (p.n_poly - 1.0)
