"""State-PI pole placement, Theorem 1 (eqs. 14–21), and its whole solution family.

Convention (the paper's positive-feedback form, eq. 3): u = Kp x + KI ∫x. The integral is
ONE scalar state w with w' = KI·x and u = Kp x + w, so the closed loop

    d/dt [x; w] = [[A + B Kp, B], [KI, 0]] [x; w]                      (order n + 1)

has the characteristic polynomial Δ_PI(s) = s·a(s) − (s Kp + KI) adj(sI − A) B, linear in
the gains. In Frobenius coordinates (k̃ = Kp T⁻¹, k̄ = KI T⁻¹) this is eq. (20), and
matching it to Δ_d(s) gives eq. (21): n + 1 equations in 2n unknowns,

    −k̄1 = α0,   a(j−1) − k̃j − k̄(j+1) = αj  (j = 1…n−1),   a(n−1) − k̃n = αn.

So there is an (n − 1)-parameter family of gains that all place the same n + 1 poles:

* ``"paper"`` — eq. (19): k̃ = [a0 … a(n−2), a(n−1) − αn], k̄ = −[α0 … α(n−1)]. The
  P-only loop A + B Kp then has n − 1 poles at 0 (not stabilised when the integrator is
  frozen, e.g. by anti-windup).
* ``"integrate:N"`` — KI ∝ e_N (0-based state index; ``"integrate:0"`` integrates only the
  cart position). Needs the transfer function u → x_N to have no zero at s = 0.
* ``"min-norm"`` — the member with the smallest Euclidean norm of [Kp, KI] in SI units.

Discrete design (``ts`` given): the same equations on the delta model (see
:mod:`.discrete`), so the block w[k+1] = w[k] + ts·KI·x[k], u[k] = Kp x[k] + w[k] on the
ZOH plant has z-poles e^(p·ts).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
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
from .errors import DesignError
from .loops import (
    augmented_matrix,
    discrete_augmented_matrix,
    eig,
    loop_poles,
    match_poles,
    s_equivalent,
)
from .poles import check_poles, desired_polynomial, poly_error, zero_cluster
from .sensitivity import DECIMALS, PERTURBATIONS, sensitivity_report

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: The source the cached designs depend on (:mod:`pendhil.designcache`): this package.
DESIGN_CODE = (Path(__file__).parent,)

MEMBERS_HELP = '"paper" (eq. 19), "integrate:N" (KI ∝ e_N, 0-based state index), "min-norm"'


@dataclass(frozen=True)
class StatePIResult:
    """Gains of Theorem 1 (u = Kp x + KI ∫x) and what they achieve.

    Poles are s-plane values; for a discrete design (``ts`` set) ``poles_achieved`` is the
    s-equivalent log(z)/ts of the achieved z-poles, which are in ``z_poles_achieved``
    (requested ones in ``z_poles_requested`` = e^(p·ts)).

    Diagnostics: ``polynomial_error`` max relative coefficient error of the achieved
    closed-loop polynomial (δ-domain when discrete); ``pole_errors`` |achieved − requested|
    per requested pole (paired by assignment; repeated poles split like √ε, compare the
    polynomial instead); ``eq21_residual`` max relative residual of eq. (21) (each
    equation relative to the size of its terms) evaluated with the computed Frobenius
    basis — after the refinement it can exceed ``polynomial_error``, because the
    refinement corrects the basis' own rounding, measured on the loop itself; ``cond_wc``
    cond(Wc) of the unscaled model and ``controllability_ratio`` the scale-free margin;
    ``p_only_poles`` / ``p_only_stable`` the loop A + B Kp with the integrator frozen, and
    ``p_only_zero_poles`` / ``p_only_zero_radius`` how many of them are a multiple root at
    0 scattered by rounding (:func:`.poles.zero_cluster`; n − 1 for the paper member);
    ``accuracy`` the check every design passes (:class:`.accuracy.PoleAccuracy`: paired
    poles, relative errors, floating-point floor, tolerance); ``sensitivity`` pole
    movement when the gains are rounded or perturbed (None unless asked for).
    """

    Kp: FloatArray
    KI: FloatArray
    member: str
    poles_requested: ComplexArray
    poles_achieved: ComplexArray
    ts: float | None
    desired_polynomial: FloatArray
    achieved_polynomial: FloatArray
    polynomial_error: float
    pole_errors: FloatArray
    eq21_residual: float
    kp_norm: float
    ki_norm: float
    cond_wc: float
    controllability_ratio: float
    time_scale: float
    p_only_poles: ComplexArray
    p_only_stable: bool
    sensitivity: list[dict[str, Any]] | None = None
    z_poles_requested: ComplexArray | None = None
    z_poles_achieved: ComplexArray | None = None
    p_only_zero_poles: int = 0
    p_only_zero_radius: float = 0.0
    accuracy: PoleAccuracy | None = None

    @property
    def gains(self) -> tuple[FloatArray, FloatArray]:
        """(Kp, KI)."""
        return self.Kp, self.KI

    def to_dict(self) -> dict[str, Any]:
        """Every field by name (for :func:`pendhil.jsonout.dumps`)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def parse_member(member: str, n: int) -> tuple[str, int | None]:
    """("paper"|"integrate"|"min-norm", state index or None); DesignError if unknown."""
    m = member.strip().lower()
    if m in ("paper", "min-norm"):
        return m, None
    if m.startswith("integrate:"):
        try:
            idx = int(m.split(":", 1)[1])
        except ValueError:
            idx = -1
        if not 0 <= idx < n:
            raise DesignError(
                f"member {member!r}: the state index must be an integer 0…{n - 1}")
        return "integrate", idx
    raise DesignError(f"unknown family member {member!r}; choose {MEMBERS_HELP}")


def _solve_linear(
    kind: str, idx: int | None, G: FloatArray, w: float, rhs: FloatArray, kt_fixed: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(Kp_s, KI_s) with L(K) = rhs for the member ``kind`` (scaled model, basis G = T⁻¹).

    L is the linear part of eq. (21): L0 = −k̄1, Lj = −k̃j − k̄(j+1), Ln = −k̃n, with
    k̃ = Kp_s G and k̄ = KI_s G. ``kt_fixed`` are the paper member's k̃1…k̃(n−1).
    """
    import scipy.linalg as sla  # lazy: scipy.linalg costs ≈ 0.1 s to import

    n = G.shape[0]
    if kind == "paper":  # eq. (19): k̃j fixed, the rest follows
        kt = np.r_[kt_fixed, -rhs[n]]
        kb = np.r_[-rhs[0], -rhs[1:n] - kt_fixed]
        lu = sla.lu_factor(G.T)
        return sla.lu_solve(lu, kt), sla.lu_solve(lu, kb)
    if kind == "integrate":
        assert idx is not None
        c = -rhs[0] / G[idx, 0]
        KI_s = np.zeros(n)
        KI_s[idx] = c
        kb = c * G[idx, :]
        kt = np.r_[-rhs[1:n] - kb[1:n], -rhs[n]]
        return sla.solve(G.T, kt), KI_s
    # min-norm in SI units: y = [Kp, KI] = [Kp_s, w KI_s]; row scaling keeps the solution
    M = np.zeros((n + 1, 2 * n))
    M[0, n:] = -G[:, 0] / w
    for j in range(1, n):
        M[j, :n] = -G[:, j - 1]
        M[j, n:] = -G[:, j] / w
    M[n, :n] = -G[:, n - 1]
    s = np.linalg.norm(M, axis=1)
    y = sla.lstsq(M / s[:, None], rhs / s)[0]
    return y[:n], y[n:] / w


def _polynomial_estimate(As: FloatArray, bs: FloatArray, Kp: FloatArray, KI: FloatArray
                         ) -> tuple[FloatArray, FloatArray]:
    """(mean, spread) of the loop's characteristic coefficients from three eigensolves.

    The coefficients come from the eigenvalues of M, Mᵀ and PMPᵀ (P the order-reversing
    permutation; exact similarities that keep M's scaling): backward-stable estimates whose
    disagreement ``spread`` measures their own rounding noise (large for a strongly
    non-normal, high-gain loop).
    """
    M = augmented_matrix(As, bs, Kp, KI)
    r = slice(None, None, -1)
    ests = np.array([np.real(np.poly(eig(X)))[::-1] for X in (M, M.T, M[r, r])])
    mean = ests.mean(axis=0)
    return mean, np.max(np.abs(ests - mean), axis=0)


def _member_gains(
    A: FloatArray, b: FloatArray, mu: ComplexArray, member: str, refine: int = 3
) -> tuple[FloatArray, FloatArray, float]:
    """(Kp, KI, eq. 21 residual) for poles mu of the loop built on (A, b) (any domain).

    Solved on the time-scaled model, then up to ``refine`` steps of iterative refinement:
    the achieved polynomial is measured from the loop's eigenvalues and the
    member-preserving correction L(dK) = α − c(K) is added. A step is only taken while
    the measured error clearly exceeds the measurement's own noise, and kept only if it
    lowers the error (the ill-conditioned basis limits the plain solve to ~1e-9 for the
    pendulum; refined, ~1e-12).
    """
    n = b.size
    kind, idx = parse_member(member, n)
    w = time_scale(A, mu)
    As, bs = A / w, b / w
    a = characteristic_polynomial(As)
    al = desired_polynomial(mu / w)
    G = frobenius_inverse_basis(As, bs, a)  # x = G ξ, G = T⁻¹
    if kind == "integrate":
        assert idx is not None
        if abs(G[idx, 0]) <= 1e-12 * max(np.linalg.norm(G[:, 0]), np.finfo(float).tiny):
            raise DesignError(
                f"member integrate:{idx}: state x{idx + 1} cannot carry the integral alone — "
                f"the numerator of the transfer function u → x{idx + 1}, row {idx} of "
                "adj(sI − A)·B, vanishes at s = 0, so KI ∝ e_N cannot place the pole product "
                "α0; integrate another state")
    const = np.r_[0.0, a[:n]]
    Kp_s, KI_s = _solve_linear(kind, idx, G, w, al[: n + 1] - const, a[: n - 1])
    floor = 1e-300 + 1e-14 * float(np.max(np.abs(al)))
    denom = np.maximum(np.abs(al), floor)
    for _ in range(refine):
        c, spread = _polynomial_estimate(As, bs, Kp_s, KI_s)
        err = float(np.max(np.abs(c - al) / denom))
        noise = float(np.max(spread / denom))
        if err <= 4.0 * noise or err < 1e-14:
            break
        dKp, dKI = _solve_linear(kind, idx, G, w, (al - c)[: n + 1], np.zeros(n - 1))
        c2, _ = _polynomial_estimate(As, bs, Kp_s + dKp, KI_s + dKI)
        if float(np.max(np.abs(c2 - al) / denom)) >= err:
            break
        Kp_s, KI_s = Kp_s + dKp, KI_s + dKI
    # eq. (21) residual, each equation relative to the size of its terms
    kt_a, kb_a = Kp_s @ G, KI_s @ G
    res = np.empty(n + 1)
    scale = np.empty(n + 1)
    res[0], scale[0] = -kb_a[0] - al[0], abs(kb_a[0]) + abs(al[0])
    for j in range(1, n):
        res[j] = a[j - 1] - kt_a[j - 1] - kb_a[j] - al[j]
        scale[j] = abs(a[j - 1]) + abs(kt_a[j - 1]) + abs(kb_a[j]) + abs(al[j])
    res[n] = a[n - 1] - kt_a[n - 1] - al[n]
    scale[n] = abs(a[n - 1]) + abs(kt_a[n - 1]) + abs(al[n])
    residual = float(np.max(np.abs(res) / np.maximum(scale, np.finfo(float).tiny)))
    return Kp_s, w * KI_s, residual


def statepi_gains(
    A: ArrayLike,
    B: ArrayLike,
    poles: ArrayLike,
    *,
    member: str = "paper",
    ts: float | None = None,
    margin: float = CONTROLLABILITY_MARGIN,
    allow_unstable: bool = False,
    allow_inaccurate: bool = False,
    sensitivity: bool = False,
    decimals: tuple[int, ...] = DECIMALS,
    perturbations: tuple[float, ...] = PERTURBATIONS,
) -> StatePIResult:
    """State-PI gains (Theorem 1 family) placing the n + 1 ``poles`` of the loop.

    Returns Kp, KI (1-D, u = Kp x + KI ∫x, integral as one scalar w' = KI·x) with
    diagnostics (see :class:`StatePIResult`). With ``ts`` (s): discrete ZOH design in delta
    form; the block w[k+1] = w[k] + ts·KI·x[k], u[k] = Kp x[k] + w[k] has z-poles e^(p·ts).

    Guarantees: the returned loop is stable when every requested pole is, and its poles
    are within the tolerance of :mod:`.accuracy` of the requested ones (relative to the
    problem's floating-point floor); ``sensitivity=True`` adds the rounding/perturbation
    report (:func:`.sensitivity.sensitivity_report` with ``decimals``, ``perturbations``).

    Raises (all :class:`DesignError`): ShapeError, NotSingleInputError, PoleCountError
    (not n + 1 poles), PoleConjugateError, UnstablePoleError (Re p ≥ 0, unless
    ``allow_unstable``: then UnstablePoleWarning), UncontrollableError (margin test of
    :func:`.canonical.check_controllable`), DesignError for an unknown member,
    UnstableDesignError (the returned loop is unstable), InaccurateDesignError (the poles
    are missed; with ``allow_inaccurate`` an InaccurateDesignWarning instead).

    A design without ``sensitivity`` and ``allow_inaccurate`` (which warns) is cached
    (:mod:`pendhil.designcache`: the same result, bit for bit, without LAPACK).
    """
    A_, b = as_system(A, B)
    n = b.size
    p = check_poles(np.asarray(poles), n + 1, allow_unstable=allow_unstable)
    parse_member(member, n)

    def design() -> StatePIResult:
        return _design(A_, b, p, member, ts, margin, allow_inaccurate,
                       sensitivity, decimals, perturbations)

    if sensitivity or allow_inaccurate:
        return design()
    return cached("statepi", {"A": A_, "b": b, "poles": p, "member": member, "ts": ts,
                              "margin": margin}, design,
                  code=DESIGN_CODE, types=(StatePIResult, PoleAccuracy))


def _design(A_: FloatArray, b: FloatArray, p: ComplexArray, member: str, ts: float | None,
            margin: float, allow_inaccurate: bool, sensitivity: bool,
            decimals: tuple[int, ...], perturbations: tuple[float, ...]) -> StatePIResult:
    """:func:`statepi_gains` on checked inputs (its docstring)."""
    if ts is None:
        Ao, bo, mu = A_, b, p
    else:
        Ao, bo = delta_model(A_, b, ts)
        mu = delta_poles(p, ts)
    ratio = check_controllable(Ao, bo, margin)
    Kp, KI, residual = _member_gains(Ao, bo, mu, member)
    achieved = loop_poles(A_, b, Kp, KI, ts)
    accuracy = assess(A_, b, Kp, KI, ts, p, achieved)
    check_loop(accuracy, what=f"state-PI (member {member})", ts=ts,
               allow_inaccurate=allow_inaccurate)
    desired = desired_polynomial(mu)
    delta_loop = eig(augmented_matrix(Ao, bo, Kp, KI))
    achieved_poly = np.real(np.poly(delta_loop))[::-1].copy()
    if ts is None:
        p_only = eig(A_ + np.outer(b, Kp))
        p_stable = bool(np.max(p_only.real) < -1e-9 * max(1.0, float(np.max(np.abs(p_only)))))
        z_req = z_ach = None
    else:
        Ad, bd = zoh(A_, b, ts)
        zp = eig(Ad + np.outer(bd, Kp))
        p_only = s_equivalent(zp, ts)
        p_stable = bool(np.max(np.abs(zp)) < 1.0 - 1e-12)
        z_req = np.exp(p * ts)
        z_ach = eig(discrete_augmented_matrix(A_, b, Kp, KI, ts))
    zeros = zero_cluster(p_only, scale=max(float(np.max(np.abs(p))),
                                           float(np.max(np.abs(p_only)))))
    return StatePIResult(
        Kp=Kp, KI=KI, member=member, poles_requested=p, poles_achieved=achieved, ts=ts,
        desired_polynomial=desired, achieved_polynomial=achieved_poly,
        polynomial_error=poly_error(achieved_poly, desired),
        pole_errors=match_poles(achieved, p), eq21_residual=residual,
        kp_norm=float(np.linalg.norm(Kp)), ki_norm=float(np.linalg.norm(KI)),
        cond_wc=float(np.linalg.cond(controllability_matrix(A_, b))),
        controllability_ratio=ratio, time_scale=time_scale(Ao, mu),
        p_only_poles=p_only, p_only_stable=p_stable,
        sensitivity=sensitivity_report(A_, b, Kp, KI, ts, decimals=decimals,
                                       perturbations=perturbations) if sensitivity else None,
        z_poles_requested=z_req, z_poles_achieved=z_ach,
        p_only_zero_poles=zeros[0], p_only_zero_radius=zeros[1], accuracy=accuracy,
    )
