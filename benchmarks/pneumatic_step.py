"""Median µs per 1 ms ``fmi2DoStep`` of the plant FMU: the paper actuator against the
pneumatic one (docs/pneumatic-model.md), mid-stroke and near an end stop.

Each case drives one CS instance open loop for ``--steps`` communication steps of 1 ms
(set u, doStep, get the outputs, through the fmpy-loaded library's raw functions); the
figure is the median per-step time over all steps of ``--repeats`` runs (a fresh
instance each), and the 99th percentile beside it. The cases:

paper-mid        actuator 0, u = 0.6 V·sin(2π·2 t), θ0 = 0.01, Stribeck friction (the drive
                 of benchmarks/fmu_step.py)
pneumatic-mid    actuator 1, u = 0.1 V·sin(2π·2 t), θ0 = 0.01, Stribeck: the slider moves
                 about mid-stroke (V_A ≈ V_B ≈ 5e-5 m³)
pneumatic-stop   actuator 1, x0 = 0.245 m (V_B = V_dead + 0.9 cm³), u = 0.1 V·sin(2π·2 t)
                 + 0.05 V: the slider works 5 mm from the +x stop, hits it and leaves it
pneumatic-held   actuator 1, u = 1 V held: the slider runs into the +x stop and rests there
                 while chamber A fills to p_s and B empties to p_0 through the laminar tail
pneumatic-held-5V  the same with the valve fully open (the stiffest steady state: B's
                 dead volume exhausting through a fully open edge, λ ≈ 1.6e4 1/s)
pneumatic-held-5V-small-dead  the same with V_dead = 5e-7 m³ (λ ≈ 1.6e5 1/s)
pneumatic-square ±5 V square wave of 0.4 s: full strokes, stop to stop
pneumatic-random  random levels in ±5 V held 20 ms each (seeded), stick-slip and the stops
pneumatic-random-small-dead  the same with V_dead = 5e-7 m³

and each of them again with ``cs_solver = 1`` (the Rosenbrock solver, suffix " ros") and
``cs_solver = 2`` (the automatic choice, suffix " auto").

    .venv/bin/python benchmarks/pneumatic_step.py [--steps 2000] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import ctypes
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field

H = 1e-3
OUTPUTS = ("x", "x_dot", "theta", "p_A", "p_B", "F_a")


@dataclass(frozen=True)
class Case:
    name: str
    drive: Callable[[float], float]
    start: dict[str, float] = field(default_factory=dict)
    params: dict[str, int] = field(default_factory=dict)


def _sine(amp: float, bias: float = 0.0) -> Callable[[float], float]:
    return lambda t: bias + amp * math.sin(2.0 * math.pi * 2.0 * t)


CASES = (
    Case("paper-mid", _sine(0.6), {"theta": 0.01}),
    Case("pneumatic-mid", _sine(0.1), {"theta": 0.01}, {"actuator": 1}),
    Case("pneumatic-stop", _sine(0.1, 0.05), {"theta": 0.01, "x": 0.245}, {"actuator": 1}),
    Case("pneumatic-held", lambda t: 1.0, {"theta": 0.0}, {"actuator": 1}),
    Case("pneumatic-held-5V", lambda t: 5.0, {"theta": 0.0}, {"actuator": 1}),
    Case("pneumatic-held-5V-small-dead", lambda t: 5.0, {"theta": 0.0, "V_dead": 5e-7},
         {"actuator": 1}),
    Case("pneumatic-square", lambda t: 5.0 if (t % 0.4) < 0.2 else -5.0, {"theta": 0.0},
         {"actuator": 1}),
)
def _random_levels(seed: int) -> Callable[[float], float]:
    import random

    gen = random.Random(seed)
    levels = [gen.uniform(-5.0, 5.0) for _ in range(1000)]
    return lambda t: levels[int(t / 0.02) % len(levels)]


CASES = CASES + (
    Case("pneumatic-random", _random_levels(1), {"theta": 0.01}, {"actuator": 1}),
    Case("pneumatic-random-small-dead", _random_levels(1), {"theta": 0.01, "V_dead": 5e-7},
         {"actuator": 1}),
)
#: the same cases with the Rosenbrock solver (cs_solver = 1) and the automatic choice (2)
CASES = CASES + tuple(Case(f"{c.name} {tag}", c.drive, c.start, {**c.params, "cs_solver": k})
                      for tag, k in (("ros", 1), ("auto", 2)) for c in CASES)


def bench_case(fmu: str, unzipped: str, case: Case, steps: int,
               repeats: int) -> dict[str, float]:
    """Per-step µs (median, p99) and the range of x the drive covered."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    times: list[float] = []
    x_lo, x_hi, p_hi = math.inf, -math.inf, 0.0
    for rep in range(repeats):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier="PneumaticPendulum", instanceName=f"b{rep}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        for name, ival in case.params.items():
            s.setInteger([vr[name]], [ival])
        for name, value in case.start.items():
            s.setReal([vr[name]], [value])
        s.enterInitializationMode()
        s.exitInitializationMode()
        lib, comp = s.dll, s.component
        c_vin = (ctypes.c_uint * 1)(vr["u"])
        c_vout = (ctypes.c_uint * len(OUTPUTS))(*(vr[n] for n in OUTPUTS))
        c_in = (ctypes.c_double * 1)()
        c_out = (ctypes.c_double * len(OUTPUTS))()
        set_real, do_step, get_real = lib.fmi2SetReal, lib.fmi2DoStep, lib.fmi2GetReal
        c_h = ctypes.c_double(H)
        t = 0.0
        for _ in range(steps):
            c_in[0] = case.drive(t)
            set_real(comp, c_vin, 1, c_in)
            t0 = time.perf_counter()
            rc = do_step(comp, ctypes.c_double(t), c_h, 1)
            times.append(time.perf_counter() - t0)
            if rc != 0:
                raise SystemExit(f"{case.name}: doStep failed at t={t}")
            get_real(comp, c_vout, len(OUTPUTS), c_out)
            x_lo, x_hi = min(x_lo, c_out[0]), max(x_hi, c_out[0])
            p_hi = max(p_hi, c_out[3], c_out[4])
            t += H
        s.terminate()
        s.freeInstance()
    times.sort()
    return {"median_us": 1e6 * statistics.median(times),
            "p99_us": 1e6 * times[int(0.99 * (len(times) - 1))],
            "x_min": x_lo, "x_max": x_hi, "p_max": p_hi}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=2000, help="doStep calls per repeat")
    parser.add_argument("--repeats", type=int, default=5, help="runs per case")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    args = parser.parse_args(argv)

    import tempfile

    import fmpy

    from pendhil.fmu import fmu_path
    from pendhil.jsonout import dumps

    fmu = str(fmu_path())
    with tempfile.TemporaryDirectory(prefix="pendhil-pneu-bench-") as work:
        unzipped = fmpy.extract(fmu, unzipdir=work)
        result = {c.name: bench_case(fmu, unzipped, c, args.steps, args.repeats)
                  for c in CASES}
    if args.json:
        print(dumps({"fmu": fmu, "step_s": H, "steps": args.steps, "repeats": args.repeats,
                     "cases": result}))
        return 0
    print(f"FMU {fmu}")
    print(f"µs per fmi2DoStep of {H * 1e3:g} ms, {args.repeats}×{args.steps} steps per case:")
    print(f"  {'case':28s} {'median':>8s} {'p99':>8s}   x range (m)           max p (bar)")
    for name, r in result.items():
        print(f"  {name:28s} {r['median_us']:8.2f} {r['p99_us']:8.2f}   "
              f"[{r['x_min']:+.4f}, {r['x_max']:+.4f}]   {r['p_max'] / 1e5:6.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
