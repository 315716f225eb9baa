"""Linear model of the pendulum at the upright equilibrium, eqs. (24)–(25).

States x = [x, ẋ, θ, θ̇, F, Ḟ] (m, m/s, rad from upright, rad/s, N, N/s), input u in
volts relative to the valve neutral, outputs y = [x, θ, F] (eq. 25, the rows that are
not zero). Built from the parameters, so A[5, 5] = −2ζΩ0 = −38.08 (the paper prints
−38.8, a typo: its own open-loop poles −19.04 ± 20.53j need 38.08).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .params import PendulumParams

STATE_NAMES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
STATE_UNITS = ("m", "m/s", "rad", "rad/s", "N", "N/s")
OUTPUT_NAMES = ("x", "theta", "F")


def linear_model(
    params: PendulumParams | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Return (A, B, C) of eq. (24) and the compact 3×6 output matrix of eq. (25).

    A is 6×6, B is 6×1 (a column), C is 3×6 selecting x, θ and F. The friction is the
    viscous part b·ẋ only, as in the paper's linearisation ("the slider is assumed to be
    in continuous motion"); the lead T_D·Ḟ acts on the cart equation only (the paper's
    choice, ``td_coupling="cart"``). With ``td_coupling="consistent"`` the pendulum row
    gets the matching −3 T_D / (L (4 m_s + m_p)) term in column 6.
    """
    p = params if params is not None else PendulumParams()
    den = 4.0 * p.m_s + p.m_p
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, 1] = -4.0 * p.b / den
    A[1, 2] = -3.0 * p.m_p * p.g / den
    A[1, 4] = 4.0 / den
    A[1, 5] = 4.0 * p.T_D / den
    A[2, 3] = 1.0
    A[3, 1] = 3.0 * p.b / (p.L * den)
    A[3, 2] = 3.0 * p.g * (p.m_s + p.m_p) / (p.L * den)
    A[3, 4] = -3.0 / (p.L * den)
    if p.td_coupling == "consistent":
        A[3, 5] = -3.0 * p.T_D / (p.L * den)
    A[4, 5] = 1.0
    A[5, 4] = -p.Omega_0**2
    A[5, 5] = -2.0 * p.zeta * p.Omega_0
    B = np.zeros((6, 1))
    B[5, 0] = p.K_0 * p.Omega_0**2
    C = np.zeros((3, 6))
    C[0, 0] = C[1, 2] = C[2, 4] = 1.0
    return A, B, C
