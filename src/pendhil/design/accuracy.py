"""Does the loop a design returns have the poles that were asked for?

Every design (state-PI of any family member, Ackermann, continuous or discrete) ends
with :func:`check_loop`. Poles are compared in the s-plane (discrete: the s-equivalent
log(z)/ts), each requested pole p_i paired one-to-one with an achieved pole a_i by the
assignment of least total |p − a| (:func:`.loops.pairing`). Then

* **stability** (never waived): every requested pole stable but max Re a ≥ 0
  (discrete: max |z| ≥ 1) raises :class:`UnstableDesignError`;
* **accuracy**: with the relative error e_i = |a_i − p_i| / |p_i| and the floor f_i
  below, the design is accurate when  e_i ≤ τ_i = min(FLOOR_FACTOR·f_i, MAX_RTOL)  for
  every i; otherwise :class:`InaccurateDesignError` (a warning,
  :class:`InaccurateDesignWarning`, with ``allow_inaccurate``).

The floating-point floor f_i is the relative accuracy to which double precision can
place pole i of this loop at all: how far the pole moves when the gains are rounded at
the level of the arithmetic. It is the sensitivity report's relative-perturbation
measure (:mod:`.sensitivity`) taken at ε-level:

    f_i = max( ε‖M‖_F / (|p_i|·s_i),  max_t |a_i(t) − a_i| / |p_i| ),

with M the loop matrix (z-domain when discrete, where s_i = ts·|e^(p_i ts)| converts a
z-error to an s-error; s_i = 1 continuous), ε = 2.2e-16, and a(t) the loop's poles
(paired to a) with every gain multiplied by (1 ± FLOOR_PERTURBATION), FLOOR_TRIALS
seeded sign patterns. The first term is the eigen-solver's own rounding on a well
conditioned loop (free: no extra solve); the perturbation term (FLOOR_TRIALS extra
eigen-solves) is computed only when the errors exceed FLOOR_FACTOR times the first.
It captures what a first-order bound cannot: the √ε splitting of a repeated pole (the
paper's −5, −5) and the eigen-solver noise of a strongly non-normal high-gain loop.

MAX_RTOL caps the tolerance: a pole that rounding alone moves by more than 0.1 % is not
a design one can rely on (clustered fast poles, −300 … −360 on the pendulum: the floor
is ~5 %), and it is reported as such.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .errors import InaccurateDesignError, InaccurateDesignWarning, UnstableDesignError
from .loops import ComplexArray, FloatArray, loop_matrix, loop_poles, pairing

EPS = float(np.finfo(float).eps)
#: Relative gain perturbation of the floor measurement (8 ε ≈ 1.8e-15).
FLOOR_PERTURBATION = 8.0 * EPS
#: Seeded random sign patterns of the floor measurement (one eigen-solve each).
FLOOR_TRIALS = 4
#: Tolerance in units of the floor. Accurate designs land within ~1–75 floors (82 designs:
#: paper examples, pendulum members × added poles × ts, Ackermann, random pole sets); a
#: repeated pole splits like the square root of the gain solve's own error, hence the margin.
FLOOR_FACTOR = 1000.0
#: Largest relative pole error accepted whatever the floor (0.1 %).
MAX_RTOL = 1e-3


@dataclass(frozen=True)
class PoleAccuracy:
    """Achieved vs requested poles (s-plane; s-equivalent log(z)/ts when discrete).

    ``achieved[i]`` is the achieved pole paired with ``requested[i]``; ``rel_errors``
    e_i, ``floor`` f_i, ``tolerance`` τ_i as in the module docstring; ``floor_measured``
    False when the free first term of the floor sufficed; ``stable`` whether every
    achieved pole has Re < 0 (|z| < 1); ``accurate`` whether e_i ≤ τ_i for all i.
    """

    requested: ComplexArray
    achieved: ComplexArray
    rel_errors: FloatArray
    floor: FloatArray
    tolerance: FloatArray
    floor_measured: bool
    stable: bool
    accurate: bool


def assess(A: FloatArray, b: FloatArray, Kp: FloatArray, KI: FloatArray | None,
           ts: float | None, requested: ComplexArray, achieved: ComplexArray) -> PoleAccuracy:
    """The :class:`PoleAccuracy` of the loop (see :func:`.loops.loop_matrix`; ``KI`` None
    for state-P with Kp = −K) whose poles ``achieved`` were computed by
    :func:`.loops.loop_poles`. Raises nothing."""
    req = np.asarray(requested, dtype=complex)
    ach = np.asarray(achieved, dtype=complex)[pairing(req, achieved)]
    mag = np.abs(req)
    rel = np.abs(ach - req) / mag
    norm = float(np.linalg.norm(loop_matrix(A, b, Kp, KI, ts)))
    conv = np.ones_like(mag) if ts is None else ts * np.exp(np.maximum(req.real * ts, -700.0))
    floor = EPS * norm / (mag * conv)
    measured = not bool(np.all(rel <= np.minimum(FLOOR_FACTOR * floor, MAX_RTOL)))
    if measured:
        floor = np.maximum(floor, _perturbed_floor(A, b, Kp, KI, ts, ach, mag))
    tol = np.minimum(FLOOR_FACTOR * floor, MAX_RTOL)
    return PoleAccuracy(
        requested=req, achieved=ach, rel_errors=rel, floor=floor, tolerance=tol,
        floor_measured=measured, stable=bool(np.max(ach.real) < 0.0),
        accurate=bool(np.all(rel <= tol)))


def _perturbed_floor(A: FloatArray, b: FloatArray, Kp: FloatArray, KI: FloatArray | None,
                     ts: float | None, ach: ComplexArray, mag: FloatArray) -> FloatArray:
    """max over FLOOR_TRIALS of |a_i(t) − a_i| / |p_i| (gains × (1 ± FLOOR_PERTURBATION))."""
    rng = np.random.default_rng(0)
    worst = np.zeros_like(mag)
    d = FLOOR_PERTURBATION
    for _ in range(FLOOR_TRIALS):
        kp = Kp * (1.0 + d * rng.choice([-1.0, 1.0], Kp.size))
        ki = None if KI is None else KI * (1.0 + d * rng.choice([-1.0, 1.0], KI.size))
        p = loop_poles(A, b, kp, ki, ts)
        worst = np.maximum(worst, np.abs(p[pairing(ach, p)] - ach) / mag)
    return worst


def _pole(z: complex) -> str:
    return f"{z.real:.6g}" if abs(z.imag) <= 1e-12 * max(1.0, abs(z)) else f"{z:.6g}"


def check_loop(acc: PoleAccuracy, *, what: str, ts: float | None,
               allow_inaccurate: bool = False) -> None:
    """Raise :class:`UnstableDesignError` when ``acc`` is not stable although every
    requested pole is; :class:`InaccurateDesignError` (with ``allow_inaccurate`` an
    :class:`InaccurateDesignWarning`) when it is not accurate. Messages name the poles."""
    req, ach = acc.requested, acc.achieved
    if not acc.stable and np.all(req.real < 0.0):
        bad = np.flatnonzero(ach.real >= 0.0)
        where = ("|z| = " + ", ".join(f"{np.exp(ach[i].real * ts):.6g}" for i in bad)
                 if ts is not None else "Re ≥ 0")
        pairs = ", ".join(f"{_pole(req[i])} → {_pole(ach[i])}" for i in bad)
        raise UnstableDesignError(
            f"the {what} design returned an UNSTABLE loop although every requested pole is "
            f"stable: requested → achieved {pairs} ({where}). Rounding destroyed the design "
            "(poles far from the plant's own scale, or gains too large); choose other poles "
            "or another family member")
    if acc.accurate:
        return
    order = np.argsort(-(acc.rel_errors / acc.tolerance))
    miss = [int(i) for i in order if acc.rel_errors[i] > acc.tolerance[i]]
    pairs = ", ".join(f"{_pole(req[i])} → {_pole(ach[i])} (relative error "
                      f"{acc.rel_errors[i]:.2g}, tolerance {acc.tolerance[i]:.2g})"
                      for i in miss[:4])
    more = f" and {len(miss) - 4} more" if len(miss) > 4 else ""
    fmax = float(np.max(acc.floor))
    why = (f" Rounding alone moves these poles by up to {fmax:.2g} of their size (the "
           "floating-point floor of this problem): they cannot be placed reliably in double "
           "precision — spread them, make them slower, or try another family member."
           if fmax > MAX_RTOL else
           f" The floating-point floor of this problem is {fmax:.2g}; the design missed by "
           "far more than rounding explains.")
    msg = (f"the {what} design misses its requested poles: requested → achieved {pairs}{more}."
           f"{why} Tolerance per pole: min({FLOOR_FACTOR:g} × floor, {MAX_RTOL:g}) "
           "(see pendhil.design.accuracy)")
    if not allow_inaccurate:
        raise InaccurateDesignError(
            msg + "; to accept it anyway: allow_inaccurate=True in Python, --allow-inaccurate "
            "on `pendhil design`")
    warnings.warn(msg, InaccurateDesignWarning, stacklevel=3)
