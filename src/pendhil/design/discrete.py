"""Zero-order-hold discretisation in delta form (the discrete design of issue 2).

With Ad = e^(A Ts) and Bd = ∫₀^Ts e^(Aτ) dτ B, the delta operator δ = (z − 1)/Ts gives
A_δ = (Ad − I)/Ts and B_δ = Bd/Ts. A pole p of the continuous design maps to the z-pole
e^(p Ts), i.e. to μ = (e^(p Ts) − 1)/Ts in the δ-plane. As Ts → 0, (A_δ, B_δ, μ) → (A, B, p),
so the formulae of Theorem 1 apply unchanged and stay well conditioned at 1 kHz (the
z-domain (Ad, Bd) does not: its controllability matrix is near-singular for small Ts).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .errors import DesignError

FloatArray = NDArray[np.float64]


def check_ts(ts: float) -> float:
    """``ts`` as a float; raises :class:`DesignError` unless finite and > 0."""
    t = float(ts)
    if not (np.isfinite(t) and t > 0.0):
        raise DesignError(f"sample period ts must be a positive number of seconds, got {ts!r}")
    return t


def zoh(A: FloatArray, b: FloatArray, ts: float) -> tuple[FloatArray, FloatArray]:
    """(Ad, bd) of the zero-order-hold model x[k+1] = Ad x[k] + bd u[k]."""
    Ad, Gamma = _expm_and_integral(A, check_ts(ts))
    return Ad, Gamma @ b


def delta_model(A: FloatArray, b: FloatArray, ts: float) -> tuple[FloatArray, FloatArray]:
    """(A_δ, b_δ) = ((Ad − I)/Ts, bd/Ts), computed without the cancellation in Ad − I.

    Uses Ad − I = A Γ and bd = Γ b with Γ = ∫₀^Ts e^(Aτ) dτ (one matrix exponential).
    """
    t = check_ts(ts)
    _, Gamma = _expm_and_integral(A, t)
    return A @ Gamma / t, Gamma @ b / t


def delta_poles(poles: NDArray[np.complex128], ts: float) -> NDArray[np.complex128]:
    """μ = (e^(p Ts) − 1)/Ts for each continuous pole p (expm1: no cancellation)."""
    t = check_ts(ts)
    return np.asarray(np.expm1(np.asarray(poles, dtype=complex) * t) / t, dtype=complex)


def _expm_and_integral(A: FloatArray, ts: float) -> tuple[FloatArray, FloatArray]:
    import scipy.linalg as sla  # lazy: scipy.linalg costs ≈ 0.1 s to import

    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = A * ts
    M[:n, n:] = np.eye(n) * ts
    E = sla.expm(M)
    return E[:n, :n], E[:n, n:]


__all__ = ["DesignError", "check_ts", "delta_model", "delta_poles", "zoh"]
