"""How far a loop's poles move when its gains are rounded or perturbed (on request).

This is a report for people (``pendhil design``, ``pendhil paper``): about 35 eigenvalue
solves, so the design functions only run it when asked (``sensitivity=True``). The
accuracy check every design runs is :mod:`.accuracy` (one solve, a few more only when
the first is inconclusive).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .loops import FloatArray, loop_poles, match_poles

#: Default rounding (decimals) and relative perturbations of the report.
DECIMALS: tuple[int, ...] = (3, 4, 6)
PERTURBATIONS: tuple[float, ...] = (1e-6, 1e-3)


def sensitivity_report(
    A: FloatArray, b: FloatArray, Kp: FloatArray, KI: FloatArray | None, ts: float | None,
    *, decimals: tuple[int, ...] = DECIMALS, perturbations: tuple[float, ...] = PERTURBATIONS,
    trials: int = 16,
) -> list[dict[str, Any]]:
    """How far the loop poles move when the gains are rounded or perturbed.

    For each k in ``decimals``: Kp and KI rounded to k decimals (as a paper prints them).
    For each ε in ``perturbations``: every gain multiplied by (1 ± ε), worst of ``trials``
    seeded random sign patterns. Each entry gives ``max_pole_shift`` (rad/s),
    ``max_real_part`` of the perturbed loop and whether it is still ``stable``. With
    ``KI`` None the loop is state-P, A + B Kp (Ackermann's u = −K x: pass Kp = −K).
    """
    base = loop_poles(A, b, Kp, KI, ts)
    out: list[dict[str, Any]] = []

    def entry(kp: FloatArray, ki: FloatArray | None) -> tuple[float, float]:
        p = loop_poles(A, b, kp, ki, ts)
        return float(np.max(match_poles(p, base))), float(np.max(p.real))

    for k in decimals:
        shift, re = entry(np.round(Kp, k), None if KI is None else np.round(KI, k))
        out.append({"kind": "round", "decimals": k, "max_pole_shift": shift,
                    "max_real_part": re, "stable": re < 0.0})
    rng = np.random.default_rng(0)
    for eps in perturbations:
        worst_shift, worst_re = 0.0, -np.inf
        for _ in range(trials):
            sp, si = rng.choice([-1.0, 1.0], Kp.size), rng.choice([-1.0, 1.0], Kp.size)
            shift, re = entry(Kp * (1 + eps * sp), None if KI is None else KI * (1 + eps * si))
            worst_shift, worst_re = max(worst_shift, shift), max(worst_re, re)
        out.append({"kind": "relative", "perturbation": eps, "max_pole_shift": worst_shift,
                    "max_real_part": worst_re, "stable": worst_re < 0.0})
    return out
