"""Cost per step of the controller FMU against the Python block it reproduces.

Same gains (the default scenario's design), same random states (a quarter of them far
enough out to saturate, clamping anti-windup), one period each:

(python)    pendhil.control.StatePI.step(x)
(fmu)       pendhil.export.fmu_block.ControllerFmu.period(x): set 7 Reals + 3 Booleans,
            fmi2DoStep, get 3 Reals + 2 Integers (pre-built ctypes arrays, fmpy-loaded)
(dostep)    fmi2DoStep alone through ctypes, inputs unchanged
(ctypes)    one empty ctypes call into the FMU (fmi2SetReal of 0 values): the floor
            that every FMI call from Python pays

Figures are medians over repeats of the mean µs per step. ``--json`` prints one document.

    .venv/bin/python benchmarks/controller_fmu.py [--steps 20000] [--repeats 7] [--json]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import random
import statistics
import sys
import tempfile
import time
from collections.abc import Callable


def _per_step(fn: Callable[[int], None], steps: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean µs per call of fn(k), k = 0 .. steps-1."""
    means = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(steps)
        means.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(means)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    from pendhil.control import StatePI
    from pendhil.export.controller import design_of, write_controller_fmu
    from pendhil.export.fmu_block import ControllerFmu

    design = design_of("saturation", "clamping")
    p = design.parameters
    kp = [float(p[f"Kp[{i}]"]) for i in range(1, 7)]
    ki = [float(p[f"KI[{i}]"]) for i in range(1, 7)]
    rng = random.Random(1)
    scale = (0.1, 0.4, 0.05, 0.5, 60.0, 2000.0)
    states = [[rng.gauss(0.0, s) * (3.0 if rng.random() < 0.25 else 0.1) for s in scale]
              for _ in range(args.steps)]
    block = StatePI(kp, ki, float(p["Ts"]), u_min=float(p["u_min"]),
                    u_max=float(p["u_max"]), antiwindup="clamping")

    def python(n: int) -> None:
        step = block.step
        for k in range(n):
            step(states[k])

    with tempfile.TemporaryDirectory() as tmp:
        path = write_controller_fmu(design, tmp)
        with ControllerFmu(path) as fmu:
            def fmu_period(n: int) -> None:
                period = fmu.period
                for k in range(n):
                    period(states[k])

            f = fmu._f
            comp, ts = f.component, fmu.ts
            do_step, set_real = f.fmi2DoStep, f.fmi2SetReal
            t = ctypes.c_double(0.0)
            empty_vr = (ctypes.c_uint * 1)()
            empty_v = (ctypes.c_double * 1)()

            def dostep(n: int) -> None:
                for _ in range(n):
                    do_step(comp, t, ts, 1)
                    t.value += ts
                    fmu.t = t.value

            def empty_call(n: int) -> None:
                for _ in range(n):
                    set_real(comp, empty_vr, 0, empty_v)

            res = {
                "python_us": _per_step(python, args.steps, args.repeats),
                "fmu_period_us": _per_step(fmu_period, args.steps, args.repeats),
                "fmu_dostep_only_us": 0.0,
                "ctypes_call_us": _per_step(empty_call, args.steps, args.repeats),
            }
            t.value = fmu.t
            res["fmu_dostep_only_us"] = _per_step(dostep, args.steps, args.repeats)
    res["fmu_over_python"] = res["fmu_period_us"] / res["python_us"]
    doc = {"steps": args.steps, "repeats": args.repeats, "median_us_per_step": res}
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        for k, v in res.items():
            print(f"{k:22s} {v:8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
