"""Compare a printed number with a recomputed one: match / rounding / typo / inconsistent.

Rules (``resolution`` = one unit in the last printed digit, e.g. 0.001 for "3.198"):

* match — |printed − recomputed| ≤ ½ resolution (what correct rounding gives);
* rounding — within 3 units of the last printed digit of our value, or of an
  alternative recomputation the paper evidently used (its own rounded 4-decimal A);
* typo — a slip of presentation: one printed digit differs while the rest agree, or the
  mantissa agrees and the power of ten was lost;
* inconsistent — none of these: the printed number does not follow from the paper's
  own data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def resolution(printed: str) -> float:
    """One unit in the last printed digit of a printed real number ("810.6814e3" → 0.1)."""
    s = printed.strip().lower().lstrip("+-")
    mant, _, exp = s.partition("e")
    dec = len(mant.split(".")[1]) if "." in mant else 0
    return 10.0 ** (-dec) * 10.0 ** (int(exp) if exp else 0)


def _digits(x: float, printed: str) -> str:
    """x formatted with the printed number's decimals (mantissa form kept)."""
    s = printed.strip().lower()
    mant, _, exp = s.partition("e")
    dec = len(mant.split(".")[1]) if "." in mant else 0
    scale = 10.0 ** (int(exp) if exp else 0)
    return f"{abs(x) / scale:.{dec}f}"


@dataclass(frozen=True)
class Verdict:
    verdict: str
    reason: str


def judge(printed: str, value: float, alternative: float | None = None,
          alternative_name: str = "") -> Verdict:
    """Verdict for one printed real number against the recomputed ``value``."""
    p = float(printed)
    res = resolution(printed)
    diff = abs(p - value)
    units = diff / res
    if diff <= 0.5 * res * (1 + 1e-9) + 1e-15:
        return Verdict("match", "agrees to the printed precision")
    if alternative is not None and abs(p - alternative) <= 0.5 * res * (1 + 1e-9):
        return Verdict("rounding", f"off by {units:.1f} units of the last printed digit; "
                       f"matches {alternative_name} ({alternative:.6g})")
    if units <= 3.0:
        alt = ""
        if alternative is not None:
            alt = f"; {alternative_name} gives {alternative:.6g}"
        return Verdict("rounding", f"off by {units:.1f} units of the last printed digit{alt}")
    if alternative is not None and abs(p - alternative) <= 3.0 * res:
        return Verdict("rounding", f"off by {units:.1f} units of the last printed digit; "
                       f"{alternative_name} gives {alternative:.6g}, within "
                       f"{abs(p - alternative) / res:.1f} units")
    if value != 0.0 and p != 0.0 and math.copysign(1, p) == math.copysign(1, value):
        k = round(math.log10(abs(p / value)))
        if k != 0 and abs(abs(p) / 10.0**k - abs(value)) <= 0.002 * abs(value):
            return Verdict("typo", f"mantissa agrees ({value:.4g}) but the power of ten is lost "
                           f"(printed ×1e{k:+d})")
    if p != 0.0 and math.copysign(1, p) == math.copysign(1, value):
        a, b = _digits(p, printed), _digits(value, printed)
        if len(a) == len(b) and sum(x != y for x, y in zip(a, b, strict=True)) == 1:
            return Verdict("typo", f"one printed digit differs ({printed} vs "
                           f"{'-' if value < 0 else ''}{b}); the others agree")
    rel = diff / max(abs(value), 1e-300)
    return Verdict("inconsistent", f"differs by {diff:.4g} ({rel:.1%}); does not follow from "
                   "the paper's own data")


def judge_complex(printed: str, value: complex) -> Verdict:
    """Verdict for a printed complex pole "re±imj": the worse of the two parts."""
    z = complex(printed.replace(" ", ""))
    s = printed.replace(" ", "")
    # split at the sign that starts the imaginary part
    cut = max(s.rfind("+"), s.rfind("-"))
    re_s, im_s = (s[:cut], s[cut:-1]) if "j" in s and cut > 0 else (s, "0")
    vr = judge(re_s, value.real)
    vi = judge(im_s, value.imag) if "j" in s else Verdict("match", "")
    order = ("match", "rounding", "typo", "inconsistent")
    worst = max((vr, vi), key=lambda v: order.index(v.verdict))
    del z
    return worst
