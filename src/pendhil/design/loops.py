"""The closed loops a design returns, their poles, and pole pairing.

State-PI loop (u = Kp x + w, w' = KI·x):  [[A + B Kp, B], [KI, 0]]   (order n + 1)
discrete block on the ZOH plant:          [[Ad + Bd Kp, Bd], [ts·KI, 1]]
state-P loop (Ackermann's u = −K x):      A + B Kp with Kp = −K       (order n)

Poles are s-plane values; for a discrete loop the s-equivalent log(z)/ts of its z-poles,
so continuous and discrete designs are compared with the same measures.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .canonical import as_system
from .discrete import zoh

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


def augmented_matrix(A: ArrayLike, B: ArrayLike, Kp: ArrayLike, KI: ArrayLike) -> FloatArray:
    """[[A + B Kp, B], [KI, 0]]: the state-PI loop with its scalar integrator w' = KI·x."""
    A_, b = as_system(A, B)
    n = b.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A_ + np.outer(b, np.asarray(Kp, dtype=float))
    M[:n, n] = b
    M[n, :n] = np.asarray(KI, dtype=float)
    return M


def discrete_augmented_matrix(
    A: ArrayLike, B: ArrayLike, Kp: ArrayLike, KI: ArrayLike, ts: float
) -> FloatArray:
    """z-domain loop of the block w[k+1] = w[k] + ts·KI·x[k], u = Kp x + w on the ZOH plant."""
    A_, b = as_system(A, B)
    Ad, bd = zoh(A_, b, ts)
    n = b.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = Ad + np.outer(bd, np.asarray(Kp, dtype=float))
    M[:n, n] = bd
    M[n, :n] = ts * np.asarray(KI, dtype=float)
    M[n, n] = 1.0
    return M


def eig(M: FloatArray) -> ComplexArray:
    """Eigenvalues as a complex array (numpy returns float when they are all real)."""
    return np.asarray(np.linalg.eigvals(M), dtype=complex)


def s_equivalent(z: ComplexArray, ts: float) -> ComplexArray:
    """log(z)/ts (rad/s): Re < 0 exactly when |z| < 1."""
    s = np.log(np.maximum(np.abs(z), 1e-300)) / ts + 1j * np.angle(z) / ts
    return np.asarray(s, dtype=np.complex128)  # the value is complex already; typed so


def loop_matrix(A: FloatArray, b: FloatArray, Kp: FloatArray, KI: FloatArray | None,
                ts: float | None) -> FloatArray:
    """The loop's matrix: state-PI (``KI`` given) or state-P A + B Kp (``KI`` None), in
    the s-domain (``ts`` None) or the z-domain on the ZOH plant."""
    if KI is not None:
        if ts is None:
            return augmented_matrix(A, b, Kp, KI)
        return discrete_augmented_matrix(A, b, Kp, KI, ts)
    if ts is None:
        return A + np.outer(b, Kp)
    Ad, bd = zoh(A, b, ts)
    return Ad + np.outer(bd, Kp)


def loop_poles(A: FloatArray, b: FloatArray, Kp: FloatArray, KI: FloatArray | None,
               ts: float | None) -> ComplexArray:
    """s-plane (or s-equivalent log(z)/ts) poles of :func:`loop_matrix` (one eigen-solve)."""
    p = eig(loop_matrix(A, b, Kp, KI, ts))
    return p if ts is None else s_equivalent(p, ts)


def pairing(requested: ArrayLike, achieved: ArrayLike) -> NDArray[np.intp]:
    """Index into ``achieved`` of the pole paired with each requested one: the assignment
    of least total distance |p_req − p_ach|, a one-to-one pairing.

    Up to :data:`_SMALL` poles (every design of a 6-state plant with its integrator) the
    assignment is found exactly by dynamic programming over subsets, O(n²·2ⁿ); larger
    problems use scipy's Hungarian method (``linear_sum_assignment``), imported then only:
    scipy.optimize costs 0.3–0.6 s to import, more than the whole co-simulation.
    """
    req = np.asarray(requested)
    ach = np.asarray(achieved)
    cost = np.abs(np.subtract.outer(req, ach))
    n, m = cost.shape
    if n != m:
        raise ValueError(f"{n} requested poles but {m} achieved ones")
    if n <= _SMALL:
        return np.asarray(_assign_small(cost.tolist()), dtype=np.intp)
    from scipy.optimize import linear_sum_assignment

    rows, cols = linear_sum_assignment(cost)
    out = np.empty(len(rows), dtype=np.intp)
    out[rows] = cols
    return out


#: largest pole count :func:`pairing` assigns without scipy
_SMALL = 9


def _assign_small(cost: list[list[float]]) -> list[int]:
    """Exact least-cost assignment (row i → column) by DP over the set of used columns:
    best[mask] is the least cost of giving rows 0…popcount(mask)−1 the columns in mask."""
    n = len(cost)
    inf = float("inf")
    best = [inf] * (1 << n)
    choice = [-1] * (1 << n)
    best[0] = 0.0
    for mask in range(1 << n):
        if best[mask] == inf:
            continue
        row = bin(mask).count("1")
        if row == n:
            continue
        for col in range(n):
            bit = 1 << col
            if mask & bit:
                continue
            c = best[mask] + cost[row][col]
            if c < best[mask | bit]:
                best[mask | bit] = c
                choice[mask | bit] = col
    out = [0] * n
    mask = (1 << n) - 1
    for row in range(n - 1, -1, -1):
        col = choice[mask]
        out[row] = col
        mask ^= 1 << col
    return out


def match_poles(achieved: ComplexArray, requested: ComplexArray) -> FloatArray:
    """|achieved − requested| for each requested pole, paired by :func:`pairing`."""
    req = np.asarray(requested)
    return np.asarray(np.abs(req - np.asarray(achieved)[pairing(req, achieved)]), dtype=float)
