"""Requested poles: validation and the desired characteristic polynomial (eq. 7)."""

from __future__ import annotations

import warnings
from collections.abc import Iterable

import numpy as np
from numpy.typing import NDArray

from .errors import (
    DesignError,
    PoleConjugateError,
    PoleCountError,
    UnstablePoleError,
    UnstablePoleWarning,
)

#: Relative tolerance used to pair a complex pole with its conjugate.
CONJUGATE_RTOL = 1e-9


def parse_poles(text: str) -> NDArray[np.complex128]:
    """Poles from a comma-separated string such as ``"-3+2j,-3-2j,-5"`` (Python syntax).

    Spaces are ignored; ``i`` is accepted for ``j``. Raises :class:`DesignError` naming
    the item that is not a number.
    """
    items = [s.strip().replace(" ", "") for s in text.split(",")]
    if not items or items == [""]:
        raise DesignError("no poles given (expected a comma-separated list like '-3+2j,-3-2j')")
    out = []
    for item in items:
        try:
            out.append(complex(item.replace("i", "j")))
        except ValueError:
            raise DesignError(f"pole {item!r} is not a number (use e.g. -3+2j)") from None
    return np.array(out, dtype=complex)


def check_poles(
    poles: Iterable[complex] | NDArray[np.complex128],
    count: int,
    *,
    allow_unstable: bool = False,
    what: str = "closed-loop",
) -> NDArray[np.complex128]:
    """Validated poles as a complex array (the caller's order kept).

    Guarantees: exactly ``count`` finite poles; every complex pole has its conjugate
    (within :data:`CONJUGATE_RTOL`); every real part < 0, unless ``allow_unstable`` (then
    an :class:`UnstablePoleWarning` is issued). Raises the named errors otherwise.
    """
    p = np.atleast_1d(np.asarray(list(poles) if not isinstance(poles, np.ndarray) else poles,
                                 dtype=complex)).ravel()
    if p.size != count:
        raise PoleCountError(
            f"{p.size} {what} poles given, {count} needed")
    if not np.all(np.isfinite(p)):
        raise DesignError(f"{what} poles must be finite, got {p.tolist()}")
    scale = max(1.0, float(np.max(np.abs(p))))
    tol = CONJUGATE_RTOL * scale
    unpaired = list(p[np.abs(p.imag) > tol])
    while unpaired:
        z = unpaired.pop(0)
        j = int(np.argmin(np.abs(np.array(unpaired + [np.inf]) - np.conj(z))))
        if j >= len(unpaired) or abs(unpaired[j] - np.conj(z)) > tol:
            raise PoleConjugateError(
                f"complex pole {z:.6g} has no conjugate {np.conj(z):.6g} among the requested "
                "poles (a real system needs conjugate pairs)")
        unpaired.pop(j)
    bad = p[p.real >= 0.0]
    if bad.size:
        msg = (f"requested pole(s) {', '.join(f'{z:.6g}' for z in bad)} not in the open left "
               "half plane: the closed loop would be unstable")
        if not allow_unstable:
            raise UnstablePoleError(msg + " (to design anyway: allow_unstable=True in "
                                    "Python, --allow-unstable on `pendhil design`)")
        warnings.warn(msg, UnstablePoleWarning, stacklevel=3)
    return p


def desired_polynomial(poles: NDArray[np.complex128]) -> NDArray[np.float64]:
    """Coefficients α = [α0, α1, …, αm] (ascending, αm = 1) of ∏(s − p), eq. (7).

    The poles must be conjugate-closed (see :func:`check_poles`); the tiny imaginary
    parts of the product are dropped.
    """
    return np.real(np.poly(poles))[::-1].copy()


def poly_error(achieved: NDArray[np.float64], desired: NDArray[np.float64]) -> float:
    """Max relative coefficient error of ``achieved`` against ``desired`` (ascending)."""
    floor = 1e-300 + 1e-14 * float(np.max(np.abs(desired)))
    return float(np.max(np.abs(achieved - desired) / np.maximum(np.abs(desired), floor)))


#: Relative size below which a normalised characteristic coefficient counts as zero
#: (see :func:`zero_cluster`): rounding gives ~1e-14 on the pendulum, a genuine small
#: pole (integrate:0 member, −1.3 ± 2.8j …) ≥ 1e-4.
ZERO_COEFF_RTOL = 1e-9


def zero_cluster(
    poles: Iterable[complex], scale: float | None = None, rtol: float = ZERO_COEFF_RTOL
) -> tuple[int, float]:
    """(k, radius): how many of ``poles`` are a k-fold root at 0 scattered by rounding.

    A k-fold root at 0 perturbed by ε splits into k poles on a circle of radius ~ε^(1/k)
    (0.03 for the paper member's P-only pendulum loop), so the poles themselves cannot be
    tested against a small threshold. The characteristic polynomial can: its k lowest
    coefficients c0 … c(k−1) vanish. With ω = ``scale`` (default max |p|) each cj is
    normalised by ω^(n−j) (the size it has when all poles are of size ω); k counts the
    leading coefficients below ``rtol``. ``radius`` is the largest |p| among the k poles
    nearest 0 (0.0 when k = 0). Guarantees 0 ≤ k ≤ n.
    """
    p = np.asarray(list(poles), dtype=complex)
    n = p.size
    if n == 0:
        return 0, 0.0
    w = float(scale) if scale is not None else float(np.max(np.abs(p)))
    if w <= 0.0:
        return n, 0.0
    c = np.real(np.poly(p / w))[::-1]  # c[j] already normalised by w^(n−j)
    k = 0
    while k < n and abs(c[k]) < rtol:
        k += 1
    radius = float(np.sort(np.abs(p))[k - 1]) if k else 0.0
    return k, radius
