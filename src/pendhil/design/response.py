"""Exact responses of the linear closed loops (matrix exponential, no Euler).

Used to regenerate the paper's figures on the linear model: the state-PI loop
[x; w]' = [[A + B Kp, B], [KI, 0]] [x; w] with u = Kp x + w, and the state-P loop
x' = (A − B K) x with u = −K x, each with optional instantaneous state jumps (the paper's
"external disturbance of 1 unit to the 3rd state variable at 8 s") and an optional
constant input disturbance d added to u from a given time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .canonical import as_system

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Response:
    """Sampled response: t (N), X (N×n states), u (N), w (N; zeros for state-P).

    At a jump time the sample is repeated: first the state before, then after the jump.
    """

    t: FloatArray
    X: FloatArray
    u: FloatArray
    w: FloatArray


def _simulate(M: FloatArray, Bd: FloatArray, z0: FloatArray, t_end: float, dt: float,
              jumps: Sequence[tuple[float, int, float]],
              input_disturbance: tuple[float, float] | None) -> tuple[FloatArray, FloatArray]:
    """Exact samples of z' = M z (+ Bd·d after t_d) on the grid k·dt, with jumps."""
    import scipy.linalg as sla  # lazy: scipy.linalg costs ≈ 0.1 s to import

    m = M.shape[0]
    steps = int(round(t_end / dt))
    # one exponential of [[M, Bd], [0, 0]] gives the step map and the input integral
    E = sla.expm(np.block([[M, Bd[:, None]], [np.zeros((1, m + 1))]]) * dt)
    Phi, Gam = E[:m, :m], E[:m, m]
    t_d, d = input_disturbance if input_disturbance is not None else (np.inf, 0.0)
    times: list[float] = []
    states: list[FloatArray] = []
    z = z0.astype(float).copy()
    for k in range(steps + 1):
        tk = k * dt
        times.append(tk)
        states.append(z.copy())
        for tj, idx, dz in jumps:
            if abs(tk - tj) < 0.5 * dt:
                z[idx] += dz
                times.append(tk)
                states.append(z.copy())
        if k < steps:
            z = Phi @ z + (Gam * d if tk + 0.5 * dt > t_d else 0.0)
    return np.asarray(times), np.asarray(states)


def statepi_response(
    A: ArrayLike, B: ArrayLike, Kp: ArrayLike, KI: ArrayLike, x0: ArrayLike, *,
    t_end: float, dt: float = 0.005, jumps: Sequence[tuple[float, int, float]] = (),
    input_disturbance: tuple[float, float] | None = None,
) -> Response:
    """State-PI loop (w(0) = 0); ``jumps`` are (time, state index, +Δ) on x;
    ``input_disturbance`` (t_on, d) adds the constant d (V) to u from t_on."""
    A_, b = as_system(A, B)
    n = b.size
    kp, ki = np.asarray(Kp, dtype=float), np.asarray(KI, dtype=float)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A_ + np.outer(b, kp)
    M[:n, n] = b
    M[n, :n] = ki
    t, Z = _simulate(M, np.r_[b, 0.0], np.r_[np.asarray(x0, dtype=float), 0.0], t_end, dt,
                     jumps, input_disturbance)
    X, w = Z[:, :n], Z[:, n]
    return Response(t=t, X=X, u=X @ kp + w, w=w)


def statep_response(
    A: ArrayLike, B: ArrayLike, K: ArrayLike, x0: ArrayLike, *, t_end: float,
    dt: float = 0.005, jumps: Sequence[tuple[float, int, float]] = (),
    input_disturbance: tuple[float, float] | None = None,
) -> Response:
    """State-P loop u = −K x (Ackermann's convention), same options as above."""
    A_, b = as_system(A, B)
    k = np.asarray(K, dtype=float)
    t, X = _simulate(A_ - np.outer(b, k), b, np.asarray(x0, dtype=float), t_end, dt, jumps,
                     input_disturbance)
    return Response(t=t, X=X, u=-(X @ k), w=np.zeros(t.size))
