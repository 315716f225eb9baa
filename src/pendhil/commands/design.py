"""``pendhil design``: state-PI gains (Theorem 1 family) or Ackermann's K for a plant.

Examples::

    pendhil design                                   # pendulum, paper's six poles + −20
    pendhil design --plant example1 --json
    pendhil design --poles "-3+2j,-3-2j,-1+1.5j,-1-1.5j,-5,-5,-50" --member integrate:0
    pendhil design --ts 0.001                        # discrete, 1 kHz block
    pendhil design --method ackermann                # u = −K x, the paper's six poles
    pendhil design --plant my_plant.toml             # A, B (and optional poles) from a file
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ..design import ackermann, parse_poles, statepi_gains
from ..design.errors import DesignError
from ..design.examples import PLANTS, load_plant
from ..design.statepi import MEMBERS_HELP
from ..jsonout import dumps

HELP = "state-PI (Theorem 1) and Ackermann gains"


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
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")


def _fmt_c(z: complex) -> str:
    return f"{z.real:+.6g}" if abs(z.imag) < 1e-12 * max(1.0, abs(z)) else \
        f"{z.real:+.6g}{z.imag:+.6g}j"


def run(args: argparse.Namespace) -> int:
    plant = load_plant(args.plant)
    n = plant.A.shape[0]
    if args.poles is not None:
        poles = parse_poles(args.poles)
    else:
        if not plant.poles:
            raise DesignError(f"plant {plant.name!r} has no default poles: give --poles")
        poles = np.array(plant.poles[:n] if args.method == "ackermann" else plant.poles)
    if args.method == "ackermann":
        K = ackermann(plant.A, plant.B, poles, ts=args.ts, allow_unstable=args.allow_unstable)
        b = plant.B[:, 0]
        if args.ts is None:
            achieved = np.linalg.eigvals(plant.A - np.outer(b, K))
        else:
            from ..design import zoh
            Ad, bd = zoh(plant.A, b, args.ts)
            z = np.linalg.eigvals(Ad - np.outer(bd, K))
            achieved = np.log(z.astype(complex)) / args.ts
        doc: dict[str, Any] = {
            "plant": plant.name, "method": "ackermann", "convention": "u = -K x",
            "K": K, "ts": args.ts, "poles_requested": poles, "poles_achieved": achieved}
        if args.json:
            print(dumps(doc))
            return 0
        print(f"Ackermann, {plant.description}; u = −K x"
              + (f"; discrete, ts = {args.ts:g} s" if args.ts else ""))
        print("K  = [" + ", ".join(repr(float(v)) for v in K) + "]")
        print("poles requested: " + ", ".join(_fmt_c(p) for p in poles))
        print("poles achieved:  " + ", ".join(_fmt_c(p) for p in np.sort_complex(achieved)))
        return 0

    r = statepi_gains(plant.A, plant.B, poles, member=args.member, ts=args.ts,
                      allow_unstable=args.allow_unstable)
    if args.json:
        doc = {"plant": plant.name, "method": "statepi",
               "convention": "u = Kp x + KI int(x); w' = KI x, u = Kp x + w"}
        doc.update(r.to_dict())
        print(dumps(doc))
        return 0
    out = sys.stdout
    print(f"State-PI (Theorem 1, member {r.member}), {plant.description}; "
          "u = Kp x + KI ∫x" + (f"; discrete, ts = {r.ts:g} s" if r.ts else ""), file=out)
    print("Kp = [" + ", ".join(repr(float(v)) for v in r.Kp) + "]", file=out)
    print("KI = [" + ", ".join(repr(float(v)) for v in r.KI) + "]", file=out)
    print(f"{'requested':>22}  {'achieved':>22}  {'|error|':>9}", file=out)
    from ..design.statepi import match_poles
    order = np.argsort(r.poles_requested.real)
    cost = np.abs(np.subtract.outer(r.poles_requested, r.poles_achieved))
    from scipy.optimize import linear_sum_assignment
    rows, cols = linear_sum_assignment(cost)
    pair = dict(zip(rows.tolist(), cols.tolist(), strict=True))
    errs = match_poles(r.poles_achieved, r.poles_requested)
    for i in order:
        print(f"{_fmt_c(complex(r.poles_requested[i])):>22}  "
              f"{_fmt_c(complex(r.poles_achieved[pair[i]])):>22}  "
              f"{errs[i]:9.2e}", file=out)
    print(f"closed-loop polynomial: max relative coefficient error {r.polynomial_error:.2e}; "
          f"eq. (21) residual {r.eq21_residual:.2e}", file=out)
    print(f"|Kp| = {r.kp_norm:.6g}, |KI| = {r.ki_norm:.6g}, cond(Wc) = {r.cond_wc:.3g} "
          f"(scale-free controllability ratio {r.controllability_ratio:.3g})", file=out)
    print("P-only loop A + B Kp (integrator frozen): "
          + ("stable" if r.p_only_stable else "NOT stable") + "; poles "
          + ", ".join(_fmt_c(p) for p in np.sort_complex(r.p_only_poles)), file=out)
    for s in r.sensitivity:
        what = (f"gains rounded to {s['decimals']} decimals" if s["kind"] == "round"
                else f"gains perturbed by ±{s['perturbation']:g} (relative)")
        print(f"sensitivity: {what}: poles move ≤ {s['max_pole_shift']:.3g} rad/s, "
              f"max Re = {s['max_real_part']:+.3g} ({'stable' if s['stable'] else 'UNSTABLE'})",
              file=out)
    return 0
