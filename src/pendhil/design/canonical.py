"""Characteristic polynomial, controllability and the Frobenius form (eqs. 2, 9–13).

Conventions: coefficient vectors are ascending, ``a = [a0, a1, …, an]`` with an = 1, as
in eq. (2). Single-input systems only: B is n×1 (a 1-D array of length n is accepted).

Numerics. The pendulum's controllability matrix has cond(Wc) ≈ 5e11, most of it from
the columns A^k B growing like |λ|^k. The design functions therefore work on the
time-scaled system (A/ω, B/ω), which leaves the closed-loop structure unchanged and
brings cond(Wc) to ≈ 2e7, and the controllability test looks at the singular values of
Wc with unit-norm columns, a measure that no such scaling can change.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import NotSingleInputError, ShapeError, UncontrollableError

FloatArray = NDArray[np.float64]

#: Default margin of the controllability test: the smallest singular value of Wc with
#: unit-norm columns, relative to the largest, must exceed this. The gains then carry
#: roughly −log10(ε / margin) ≈ 5 correct significant digits in the worst accepted case.
CONTROLLABILITY_MARGIN = 1e-11


def as_system(A: ArrayLike, B: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(A, b) as float arrays, A n×n and b of length n (the single input column).

    Raises :class:`ShapeError` (not square, B rows ≠ n, non-finite entries, n = 0) or
    :class:`NotSingleInputError` (B with more than one column).
    """
    A_ = np.asarray(A, dtype=float)
    B_ = np.asarray(B, dtype=float)
    if A_.ndim != 2 or A_.shape[0] != A_.shape[1] or A_.shape[0] == 0:
        raise ShapeError(f"A must be a non-empty square matrix, got shape {A_.shape}")
    n = A_.shape[0]
    if B_.ndim == 1:
        B_ = B_.reshape(-1, 1)
    if B_.ndim != 2 or B_.shape[0] != n:
        raise ShapeError(f"B must have {n} rows (one per state of A), got shape {B_.shape}")
    if B_.shape[1] != 1:
        raise NotSingleInputError(
            f"B has {B_.shape[1]} columns: the state-PI formulae (Theorem 1) and Ackermann's "
            "formula are for single-input systems (B n×1)")
    if not (np.all(np.isfinite(A_)) and np.all(np.isfinite(B_))):
        raise ShapeError("A and B must have finite entries")
    return A_, B_[:, 0].copy()


def characteristic_polynomial(A: ArrayLike) -> FloatArray:
    """a = [a0, …, an] of det(sI − A), eq. (2), ascending (an = 1).

    From the eigenvalues (backward stable); a0 = (−1)^n det A and a(n−1) = −trace A.
    """
    A_ = np.asarray(A, dtype=float)
    return np.real(np.poly(np.linalg.eigvals(A_)))[::-1].copy()


def controllability_matrix(A: ArrayLike, B: ArrayLike) -> FloatArray:
    """Wc = [B, AB, …, A^(n−1) B], eq. (12) (n×n for single input)."""
    A_, b = as_system(A, B)
    n = b.size
    W = np.empty((n, n))
    W[:, 0] = b
    for k in range(1, n):
        W[:, k] = A_ @ W[:, k - 1]
    return W


def controllability_ratio(A: ArrayLike, B: ArrayLike) -> float:
    """σ_min / σ_max of Wc with each column scaled to unit norm (0 for a zero column).

    Invariant to time scaling of (A, B) and to the size of B; 1 is ideal, values near
    machine precision mean "not controllable to working precision".
    """
    W = controllability_matrix(A, B)
    norms = np.linalg.norm(W, axis=0)
    if np.any(norms == 0.0):
        return 0.0
    s = np.linalg.svd(W / norms, compute_uv=False)
    return float(s[-1] / s[0])


def check_controllable(A: ArrayLike, B: ArrayLike, margin: float = CONTROLLABILITY_MARGIN) -> float:
    """The controllability ratio; raises :class:`UncontrollableError` if ≤ ``margin``."""
    ratio = controllability_ratio(A, B)
    if not ratio > margin:
        raise UncontrollableError(
            f"(A, B) is not controllable within the numerical margin: the smallest singular "
            f"value of the column-normalised controllability matrix Wc is {ratio:.3g} of the "
            f"largest (margin {margin:.3g}). Some mode cannot be moved by u, or only with "
            "gains so large that rounding destroys the design; check B and the model "
            "(in Python, a smaller margin= argument accepts fewer correct digits).")
    return ratio


def time_scale(A: FloatArray, poles: NDArray[np.complex128] | None = None) -> float:
    """A frequency ω (rad/s) for the scaled design (A/ω, B/ω, p/ω).

    The geometric mean of the non-negligible magnitudes of A's eigenvalues and the
    requested poles; 1 when there are none. Only affects rounding, never the answer.
    """
    mags = list(np.abs(np.linalg.eigvals(A)))
    if poles is not None:
        mags += list(np.abs(poles))
    big = max(mags) if mags else 0.0
    mags = [m for m in mags if m > 1e-8 * big and m > 0.0]
    if not mags:
        return 1.0
    return float(np.exp(np.mean(np.log(mags))))


def frobenius_inverse_basis(A: FloatArray, b: FloatArray, a: FloatArray) -> FloatArray:
    """G = T⁻¹ without inverting anything: the columns g1…gn of T⁻¹ (eqs. 9–13).

    From A T⁻¹ = T⁻¹ Ac and T⁻¹ Bc = B: g_n = b and g_(k−1) = A g_k + a_(k−1) b. So
    G = Wc H with H the unit triangular Hankel matrix of a; ξ = T x means x = G ξ.
    """
    n = b.size
    G = np.empty((n, n))
    G[:, n - 1] = b
    for k in range(n - 1, 0, -1):
        G[:, k - 1] = A @ G[:, k] + a[k] * b
    return G


@dataclass(frozen=True)
class Frobenius:
    """The Frobenius (controllable canonical) form of eq. (13): ξ = T x.

    ``T`` is eq. (10) (rows q1 A^k, q1 = e_nᵀ Wc⁻¹ by a linear solve, eq. 11),
    ``Ac = T A T⁻¹`` and ``Bc = T B`` (eq. 9), ``a`` the ascending characteristic
    coefficients, so Ac's last row is −[a0 … a(n−1)] and Bc = e_n.
    """

    T: FloatArray
    Ac: FloatArray
    Bc: FloatArray
    a: FloatArray
    cond_wc: float

    @property
    def last_row(self) -> FloatArray:
        """The last row of Ac, −[a0, …, a(n−1)] (what the paper prints)."""
        return -self.a[:-1]


def frobenius(A: ArrayLike, B: ArrayLike, margin: float = CONTROLLABILITY_MARGIN) -> Frobenius:
    """The transformation T and the canonical form (eqs. 9–13) of a controllable (A, B)."""
    import scipy.linalg as sla  # lazy: scipy.linalg costs ≈ 0.1 s to import

    A_, b = as_system(A, B)
    check_controllable(A_, b, margin)
    n = b.size
    W = controllability_matrix(A_, b)
    q1 = sla.solve(W.T, np.eye(n)[:, -1])
    T = np.empty((n, n))
    T[0] = q1
    for k in range(1, n):
        T[k] = T[k - 1] @ A_
    a = characteristic_polynomial(A_)
    G = frobenius_inverse_basis(A_, b, a)
    Ac = T @ A_ @ G
    Bc = T @ b
    return Frobenius(T=T, Ac=Ac, Bc=Bc.reshape(-1, 1), a=a, cond_wc=float(np.linalg.cond(W)))
