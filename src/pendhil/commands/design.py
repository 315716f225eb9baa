"""``pendhil design``: state-PI gains (Theorem 1 family) or Ackermann's K for a plant.

Examples::

    pendhil design                                   # pendulum, paper's six poles + −20
    pendhil design --plant example1 --json
    pendhil design --poles "-3+2j,-3-2j,-1+1.5j,-1-1.5j,-5,-5,-50" --member integrate:0
    pendhil design --ts 0.001                        # discrete, 1 kHz block
    pendhil design --method ackermann                # u = −K x, the paper's six poles
    pendhil design --plant my_plant.toml             # A, B (and optional poles) from a file
    pendhil design --actuator pneumatic              # eq. (24) from the pneumatic actuator
    pendhil design --actuator pneumatic --set zagreb-fsb --at 0.1 --member integrate:0

With ``--actuator pneumatic`` the pendulum's actuator is the two-chamber model of
docs/pneumatic-model.md (parameter set ``--set``, default ``paper``), linearised at
mid-stroke (or ``--at X`` m); the equivalent K0, Ω0, ζ, T_D (the doc's closed forms and a
fit of the linearised F_a/u over 0.1–100 rad/s, the loop's band) are reported beside the
paper's, and the gains are designed on eq. (24) built from the fit.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np

from ..design import ackermann_design, parse_poles, statepi_gains
from ..design.errors import (
    DesignError,
    InaccurateDesignWarning,
    UncontrollableError,
    UnstablePoleWarning,
)
from ..design.examples import PLANTS, load_plant, pneumatic_pendulum
from ..design.loops import pairing
from ..design.statepi import MEMBERS_HELP
from ..jsonout import dumps
from ..plant import ACTUATORS, PARAMETER_SETS, PaperForm, PendulumParams, parameter_set
from ..plant.pneumatic import FIT_BAND

_FORM_KEYS = ("K_0", "Omega_0", "zeta", "T_D")


def _pneumatic(args: argparse.Namespace) -> tuple[Any, dict[str, Any] | None]:
    """The plant of ``--plant`` (with ``--actuator pneumatic``: eq. 24 of the linearised
    pneumatic pendulum) and the actuator's report (None for the paper actuator)."""
    if args.actuator == "paper":
        for flag, v in (("--set", args.set), ("--at", args.at)):
            if v is not None:
                raise DesignError(f"{flag} needs --actuator pneumatic")
        return load_plant(args.plant), None
    if args.plant != "pendulum":
        raise DesignError(f"--actuator pneumatic linearises the pendulum: it needs "
                          f"--plant pendulum, got {args.plant!r}")
    name = args.set if args.set is not None else "paper"
    params = parameter_set(name)
    at = 0.0 if args.at is None else args.at
    plant, closed, fit = pneumatic_pendulum(params, at)
    paper = PendulumParams()

    def form(f: PaperForm) -> dict[str, float]:
        return {k: v for k, v in f.as_dict().items() if v == v}  # NaN: not given

    return plant, {"actuator": "pneumatic", "set": name, "at": at,
                   "paper": {k: getattr(paper, k) for k in _FORM_KEYS},
                   "closed_form": form(closed), "fit": form(fit), "design_on": "fit"}


def _actuator_lines(rep: dict[str, Any]) -> list[str]:
    heads = ("K0 N/V", "Ω0 rad/s", "ζ", "T_D s")
    out = [f"pneumatic actuator, set {rep['set']!r}, linearised at x = {rep['at']:g} m "
           f"(null pressure p_e = {rep['fit']['p_e'] / 1e5:.4g} bar abs); the paper's form:",
           f"{'':>12}" + "".join(f"{h:>12}" for h in heads) + f"{'max |err|':>12}"]
    for label, key in (("paper", "paper"), ("closed form", "closed_form"), ("fit", "fit")):
        row = rep[key]
        err = f"{row['max_rel_error']:12.3g}" if "max_rel_error" in row else f"{'':>12}"
        out.append(f"{label:>12}" + "".join(f"{row[k]:12.5g}" for k in _FORM_KEYS) + err)
    c = rep["closed_form"]
    out.append(f"closed form from a = {c['a']:.4g} 1/s, k_h = {c['k_h']:.4g} N/m, "
               f"G_u = {c['G_u']:.4g} N/(V·s); max |err|: F_a/u of the form against the "
               f"linearised actuator + slider, {FIT_BAND[0]:g}–{FIT_BAND[1]:g} rad/s; gains "
               "designed on the fit")
    return out


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--plant", default="pendulum", metavar="NAME|FILE",
        help=f"{', '.join(PLANTS)} (default pendulum), or a .json/.toml/.npz file with "
        "matrices A, B (B one column) and optional poles")
    parser.add_argument(
        "--poles", default=None,
        help='comma-separated poles, e.g. "-3+2j,-3-2j,-1+1.5j,-1-1.5j,-5,-5,-20" (write '
        '--poles="-1,-2" when the list starts with "-"; n + 1 poles for state-PI, n for '
        "Ackermann; default: the plant's, for the pendulum the paper's six plus −20)")
    parser.add_argument("--method", choices=("statepi", "ackermann"), default="statepi",
                        help="state-PI u = Kp x + KI ∫x (default) or Ackermann u = −K x")
    parser.add_argument("--member", default="paper", help=f"family member: {MEMBERS_HELP}")
    parser.add_argument("--ts", type=float, default=None, metavar="SECONDS",
                        help="discrete design at this sample period (ZOH, delta form)")
    parser.add_argument("--allow-unstable", action="store_true",
                        help="warn instead of failing on requested poles with Re ≥ 0")
    parser.add_argument("--allow-inaccurate", action="store_true",
                        help="warn instead of failing when the achieved poles miss the "
                        "requested ones beyond the tolerance (an unstable loop always fails)")
    parser.add_argument("--actuator", choices=ACTUATORS, default="paper",
                        help="the pendulum's actuator: paper (eq. 22, default) or pneumatic "
                        "(linearised, the paper's form fitted to it)")
    parser.add_argument("--set", default=None, metavar="NAME",
                        help=f"pneumatic parameter set: {', '.join(PARAMETER_SETS)} "
                        "(default paper; needs --actuator pneumatic)")
    parser.add_argument("--at", type=float, default=None, metavar="X",
                        help="slider position of the linearisation, m (default 0, "
                        "mid-stroke; needs --actuator pneumatic)")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")


def _fmt_c(z: complex) -> str:
    return f"{z.real:+.6g}" if abs(z.imag) < 1e-12 * max(1.0, abs(z)) else \
        f"{z.real:+.6g}{z.imag:+.6g}j"


def poles_text(poles: Any) -> str:
    """'−3±2j, −1±1.5j, −5, −5, −20': conjugate pairs joined, real poles as they are."""
    items: list[str] = []
    rest = [complex(p) for p in poles]
    while rest:
        z = rest.pop(0)
        if abs(z.imag) <= 1e-12 * max(1.0, abs(z)):
            items.append(f"{z.real:g}")
            continue
        j = min(range(len(rest)), key=lambda i: abs(rest[i] - z.conjugate()), default=None)
        if j is not None and abs(rest[j] - z.conjugate()) <= 1e-9 * max(1.0, abs(z)):
            rest.pop(j)
            items.append(f"{z.real:g}±{abs(z.imag):g}j")
        else:
            items.append(f"{z.real:g}{z.imag:+g}j")
    return ", ".join(items)


def _header(method: str, plant: Any, poles: Any, default: bool, ts: float | None) -> str:
    """First line: method, plant, the poles actually requested, convention."""
    src = " (the plant's default)" if default else ""
    disc = f"; discrete, ts = {ts:g} s" if ts else ""
    return f"{method}, {plant.description}; poles {poles_text(poles)}{src}{disc}"


def _sensitivity_lines(sens: list[dict[str, Any]]) -> list[str]:
    out = []
    for s in sens:
        what = (f"gains rounded to {s['decimals']} decimals" if s["kind"] == "round"
                else f"gains perturbed by ±{s['perturbation']:g} (relative)")
        out.append(f"sensitivity: {what}: poles move ≤ {s['max_pole_shift']:.3g} rad/s, "
                   f"max Re = {s['max_real_part']:+.3g} "
                   f"({'stable' if s['stable'] else 'UNSTABLE'})")
    return out


def _pole_table(requested: Any, achieved: Any, errors: Any) -> list[str]:
    """requested / achieved / |error| rows, paired like the diagnostics' pole_errors."""
    req, ach = np.asarray(requested), np.asarray(achieved)
    pair = pairing(req, ach)
    out = [f"{'requested':>22}  {'achieved':>22}  {'|error|':>9}"]
    for i in np.argsort(req.real):
        out.append(f"{_fmt_c(complex(req[i])):>22}  {_fmt_c(complex(ach[pair[i]])):>22}  "
                   f"{errors[i]:9.2e}")
    return out


def accuracy_text(acc: Any) -> str:
    """'achieved poles within tolerance: max relative error 2.1e-06 (tolerance ≥ 1.0e-03 …)'."""
    i = int(np.argmax(acc.rel_errors / acc.tolerance))
    return (f"achieved poles {'within' if acc.accurate else 'OUTSIDE'} tolerance: max relative "
            f"error {float(np.max(acc.rel_errors)):.2g}; worst pole {acc.rel_errors[i]:.2g} "
            f"against tolerance {acc.tolerance[i]:.2g} (floating-point floor "
            f"{acc.floor[i]:.2g}{'' if acc.floor_measured else ', first-order estimate'})")


def p_only_text(poles: Any, stable: bool, n_zero: int, radius: float) -> str:
    """'stable; poles …' or 'NOT stable: 5 poles at 0 (numerically within 0.032 …) and −38'
    — a multiple root at 0 scattered by rounding is shown as one item."""
    p = np.sort_complex(np.asarray(poles))
    head = "stable" if stable else "NOT stable"
    if n_zero == 0:
        return f"{head}; poles " + ", ".join(_fmt_c(z) for z in p)
    keep = np.argsort(np.abs(p))[n_zero:]
    others = ", ".join(_fmt_c(z) for z in np.sort_complex(p[keep]))
    zero = (f"a pole at 0 (|p| = {radius:.2g})" if n_zero == 1 else
            f"{n_zero} poles at 0 (numerically within {radius:.2g}: a {n_zero}-fold root "
            "scattered by rounding)")
    return f"{head}: {zero}" + (f" and {others}" if others else "")


_T = TypeVar("_T")


def _designed(fn: Callable[..., _T], *args: Any, **kw: Any) -> _T:
    """``fn(*args, **kw)`` with its UnstablePoleWarning / InaccurateDesignWarning as one
    ``pendhil: warning:`` line on stderr (not Python's warning with a source line), and a
    discrete design that is not controllable told that the sampling period may be the
    cause."""
    ts = kw.get("ts")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", UnstablePoleWarning)
        warnings.simplefilter("always", InaccurateDesignWarning)
        try:
            out = fn(*args, **kw)
        except UncontrollableError as exc:
            if ts is None:
                raise
            raise UncontrollableError(
                f"{exc} The discrete design at --ts {ts:g} s uses the sampled model "
                "(Ad, Bd): a sampling period this long (or at a multiple of an oscillation's "
                "half period) can make it uncontrollable — try a shorter --ts.") from None
    for w in caught:
        if issubclass(w.category, (UnstablePoleWarning, InaccurateDesignWarning)):
            print(f"pendhil: warning: {w.message}", file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return out


def run(args: argparse.Namespace) -> int:
    plant, actuator = _pneumatic(args)
    n = plant.A.shape[0]
    if args.poles is not None:
        poles = parse_poles(args.poles)
    else:
        if not plant.poles:
            raise DesignError(f"plant {plant.name!r} has no default poles: give --poles")
        poles = np.array(plant.poles[:n] if args.method == "ackermann" else plant.poles)
    default = args.poles is None
    if args.method == "ackermann":
        a = _designed(ackermann_design, plant.A, plant.B, poles, ts=args.ts,
                      allow_unstable=args.allow_unstable,
                      allow_inaccurate=args.allow_inaccurate, sensitivity=True)
        K = a.K
        diag = a.to_dict()
        doc: dict[str, Any] = {
            "plant": plant.name, "method": "ackermann", "convention": "u = -K x", **diag}
        if actuator is not None:
            doc["actuator"] = actuator
        if args.json:
            print(dumps(doc))
            return 0
        for line in _actuator_lines(actuator) if actuator is not None else []:
            print(line)
        print(_header("Ackermann", plant, diag["poles_requested"], default, args.ts)
              + "; u = −K x")
        print("K  = [" + ", ".join(repr(float(v)) for v in K) + "]")
        for line in _pole_table(diag["poles_requested"], diag["poles_achieved"],
                                diag["pole_errors"]):
            print(line)
        print("closed-loop polynomial: max relative coefficient error "
              f"{diag['polynomial_error']:.2e}")
        print(accuracy_text(a.accuracy))
        print(f"|K| = {diag['k_norm']:.6g}, cond(Wc) = {diag['cond_wc']:.3g} "
              f"(scale-free controllability ratio {diag['controllability_ratio']:.3g})")
        for line in _sensitivity_lines(a.sensitivity or []):
            print(line)
        return 0

    r = _designed(statepi_gains, plant.A, plant.B, poles, member=args.member,
                  ts=args.ts, allow_unstable=args.allow_unstable,
                  allow_inaccurate=args.allow_inaccurate, sensitivity=True)
    if args.json:
        doc = {"plant": plant.name, "method": "statepi",
               "convention": "u = Kp x + KI int(x); w' = KI x, u = Kp x + w"}
        doc.update(r.to_dict())
        if actuator is not None:
            doc["actuator"] = actuator
        print(dumps(doc))
        return 0
    out = sys.stdout
    for line in _actuator_lines(actuator) if actuator is not None else []:
        print(line, file=out)
    print(_header(f"State-PI (Theorem 1, member {r.member})", plant, r.poles_requested,
                  default, r.ts) + "; u = Kp x + KI ∫x", file=out)
    print("Kp = [" + ", ".join(repr(float(v)) for v in r.Kp) + "]", file=out)
    print("KI = [" + ", ".join(repr(float(v)) for v in r.KI) + "]", file=out)
    for line in _pole_table(r.poles_requested, r.poles_achieved, r.pole_errors):
        print(line, file=out)
    print(f"closed-loop polynomial: max relative coefficient error {r.polynomial_error:.2e}; "
          f"eq. (21) residual {r.eq21_residual:.2e}", file=out)
    if r.accuracy is not None:
        print(accuracy_text(r.accuracy), file=out)
    print(f"|Kp| = {r.kp_norm:.6g}, |KI| = {r.ki_norm:.6g}, cond(Wc) = {r.cond_wc:.3g} "
          f"(scale-free controllability ratio {r.controllability_ratio:.3g})", file=out)
    print("P-only loop A + B Kp (integrator frozen): "
          + p_only_text(r.p_only_poles, r.p_only_stable, r.p_only_zero_poles,
                        r.p_only_zero_radius), file=out)
    for line in _sensitivity_lines(r.sensitivity or []):
        print(line, file=out)
    return 0
