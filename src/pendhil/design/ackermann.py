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

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..designcache import cached
from .accuracy import PoleAccuracy, assess, check_loop
from .canonical import (
    CONTROLLABILITY_MARGIN,
    as_system,
    characteristic_polynomial,
    check_controllable,
    controllability_matrix,
    frobenius_inverse_basis,
    time_scale,
)
from .discrete import delta_model, delta_poles, zoh
from .loops import eig, loop_poles, match_poles
from .poles import check_poles, desired_polynomial, poly_error
from .sensitivity import DECIMALS, PERTURBATIONS, sensitivity_report
from .statepi import DESIGN_CODE

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class AckermannResult:
    """Ackermann's K (u = −K x) and what it achieves, measured like
    :class:`~.statepi.StatePIResult`.

    ``poles_achieved`` are s-plane values (s-equivalent log(z)/ts when discrete, the
    z-poles in ``z_poles_achieved``, requested ones e^(p·ts) in ``z_poles_requested``);
    ``pole_errors`` |achieved − requested| per requested pole (paired by assignment);
    ``polynomial_error`` max relative coefficient error of eig(A − B K) against the
    requested polynomial (δ-domain when discrete); ``k_norm`` |K|; ``cond_wc`` cond(Wc)
    of the unscaled model and ``controllability_ratio`` the scale-free margin;
    ``accuracy`` the check every design passes (:class:`.accuracy.PoleAccuracy`);
    ``sensitivity`` the rounding/perturbation report of the state-P loop (None unless
    asked for).
    """

    K: FloatArray
    poles_requested: ComplexArray
    poles_achieved: ComplexArray
    ts: float | None
    pole_errors: FloatArray
    polynomial_error: float
    k_norm: float
    cond_wc: float
    controllability_ratio: float
    accuracy: PoleAccuracy
    z_poles_requested: ComplexArray | None = None
    z_poles_achieved: ComplexArray | None = None
    sensitivity: list[dict[str, Any]] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Every field by name (for :func:`pendhil.jsonout.dumps`)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def ackermann(
    A: ArrayLike,
    B: ArrayLike,
    poles: ArrayLike,
    *,
    ts: float | None = None,
    margin: float = CONTROLLABILITY_MARGIN,
    allow_unstable: bool = False,
    allow_inaccurate: bool = False,
) -> FloatArray:
    """K (1-D, length n) so that A − B K has the n ``poles`` (u = −K x): the ``K`` of
    :func:`ackermann_design` (same arguments, checks and errors)."""
    return ackermann_design(A, B, poles, ts=ts, margin=margin, allow_unstable=allow_unstable,
                            allow_inaccurate=allow_inaccurate).K


def ackermann_design(
    A: ArrayLike,
    B: ArrayLike,
    poles: ArrayLike,
    *,
    ts: float | None = None,
    margin: float = CONTROLLABILITY_MARGIN,
    allow_unstable: bool = False,
    allow_inaccurate: bool = False,
    sensitivity: bool = False,
    decimals: tuple[int, ...] = DECIMALS,
    perturbations: tuple[float, ...] = PERTURBATIONS,
) -> AckermannResult:
    """Ackermann's K for the n ``poles`` with its diagnostics (:class:`AckermannResult`).

    With ``ts`` (s): discrete design on the ZOH model, eig(Ad − Bd K) = e^(p·ts) (done in
    delta form, so it stays well conditioned at 1 kHz). Guarantees, like
    :func:`~.statepi.statepi_gains`: the loop is stable when the requested poles are, and
    its poles are within the tolerance of :mod:`.accuracy`. Raises the same named
    :class:`~.errors.DesignError` subclasses (UnstableDesignError, InaccurateDesignError
    — a warning with ``allow_inaccurate`` — among them). Cached like
    :func:`~.statepi.statepi_gains` (:mod:`pendhil.designcache`).
    """
    A_, b = as_system(A, B)
    n = b.size
    p = check_poles(np.asarray(poles), n, allow_unstable=allow_unstable)

    def design() -> AckermannResult:
        return _design(A_, b, p, ts, margin, allow_inaccurate, sensitivity, decimals,
                       perturbations)

    if sensitivity or allow_inaccurate:
        return design()
    return cached("ackermann", {"A": A_, "b": b, "poles": p, "ts": ts, "margin": margin},
                  design, code=DESIGN_CODE, types=(AckermannResult, PoleAccuracy))


def _design(A_: FloatArray, b: FloatArray, p: ComplexArray, ts: float | None, margin: float,
            allow_inaccurate: bool, sensitivity: bool, decimals: tuple[int, ...],
            perturbations: tuple[float, ...]) -> AckermannResult:
    """:func:`ackermann_design` on checked inputs (its docstring)."""
    n = b.size
    if ts is None:
        Ao, bo, mu = A_, b, p
    else:
        Ao, bo = delta_model(A_, b, ts)
        mu = delta_poles(p, ts)
    ratio = check_controllable(Ao, bo, margin)
    w = time_scale(Ao, mu)
    As, bs = Ao / w, bo / w
    a = characteristic_polynomial(As)
    al = desired_polynomial(mu / w)
    G = frobenius_inverse_basis(As, bs, a)
    import scipy.linalg as sla  # lazy: scipy.linalg costs ≈ 0.1 s to import

    K = np.asarray(sla.solve(G.T, al[:n] - a[:n]), dtype=float)
    achieved = loop_poles(A_, b, -K, None, ts)
    accuracy = assess(A_, b, -K, None, ts, p, achieved)
    check_loop(accuracy, what="Ackermann", ts=ts, allow_inaccurate=allow_inaccurate)
    z_req = z_ach = None
    if ts is not None:
        Ad, bd = zoh(A_, b, ts)
        z_req, z_ach = np.exp(p * ts), eig(Ad - np.outer(bd, K))
    return AckermannResult(
        K=K, poles_requested=p, poles_achieved=achieved, ts=ts,
        pole_errors=match_poles(achieved, p),
        polynomial_error=poly_error(np.real(np.poly(eig(Ao - np.outer(bo, K))))[::-1].copy(),
                                    desired_polynomial(mu)),
        k_norm=float(np.linalg.norm(K)),
        cond_wc=float(np.linalg.cond(controllability_matrix(A_, b))),
        controllability_ratio=ratio, accuracy=accuracy,
        z_poles_requested=z_req, z_poles_achieved=z_ach,
        sensitivity=sensitivity_report(A_, b, -K, None, ts, decimals=decimals,
                                       perturbations=perturbations) if sensitivity else None)
