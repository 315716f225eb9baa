"""Ackermann's formula (state-P comparison of the paper): K for u = −K x.

K = e_nᵀ Wc⁻¹ Δ_d(A). Evaluated through the Frobenius basis (the same numerics as
Theorem 1): in ξ = T x coordinates the closed loop Ac − Bc K̃ has last row −α, so
K̃ = [α0 − a0, …, α(n−1) − a(n−1)] and K = K̃ T, found by a linear solve with T⁻¹
(never an explicit inverse) on the time-scaled model. Unlike python-control's ``acker``
(whose rank test uses numpy's default tolerance on the unscaled Wc, cond ≈ 5e11 for the
pendulum), the controllability test here is the scale-free singular-value margin; when it
fails the :class:`UncontrollableError` says by how much.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
from numpy.typing import ArrayLike, NDArray

from .canonical import (
    CONTROLLABILITY_MARGIN,
    as_system,
    characteristic_polynomial,
    check_controllable,
    frobenius_inverse_basis,
    time_scale,
)
from .discrete import delta_model, delta_poles
from .poles import check_poles, desired_polynomial


def ackermann(
    A: ArrayLike,
    B: ArrayLike,
    poles: ArrayLike,
    *,
    ts: float | None = None,
    margin: float = CONTROLLABILITY_MARGIN,
    allow_unstable: bool = False,
) -> NDArray[np.float64]:
    """K (1-D, length n) so that A − B K has the n ``poles`` (u = −K x).

    With ``ts`` (s): discrete design on the ZOH model, eig(Ad − Bd K) = e^(p·ts) (done in
    delta form, so it stays well conditioned at 1 kHz). Raises the named
    :class:`~.errors.DesignError` subclasses like :func:`~.statepi.statepi_gains`.
    """
    A_, b = as_system(A, B)
    n = b.size
    p = check_poles(np.asarray(poles), n, allow_unstable=allow_unstable)
    if ts is None:
        Ao, bo, mu = A_, b, p
    else:
        Ao, bo = delta_model(A_, b, ts)
        mu = delta_poles(p, ts)
    check_controllable(Ao, bo, margin)
    w = time_scale(Ao, mu)
    As, bs = Ao / w, bo / w
    a = characteristic_polynomial(As)
    al = desired_polynomial(mu / w)
    G = frobenius_inverse_basis(As, bs, a)
    return np.asarray(sla.solve(G.T, al[:n] - a[:n]), dtype=float)
