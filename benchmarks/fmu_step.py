"""Median µs per ``fmi2DoStep`` of the plant FMU at a 1 ms communication step.

One run measures, on the same FMU binary and the same drive (u = 0.6 V·sin(2π·2 t),
Stribeck friction with stick-slip, θ0 = 0.01; each cycle = set 3 inputs, doStep, get 9
outputs):

(c)   from C: ``fmu_bench`` (fmu/bench/fmu_bench.c), built from the FMU's sources with
      CMake into a temporary directory, dlopen()s the FMU's shared library;
(py)  through fmpy's documented FMU2Slave.setReal / doStep / getReal;
(raw) through the same fmpy-loaded functions called directly (ctypes, pre-built arrays).

Per-cycle times; the figure is the median. ``--json`` prints one document.

    .venv/bin/python benchmarks/fmu_step.py [--steps 5000] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

INPUTS = ("u", "F_dist", "tau_dist")
OUTPUTS = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot", "p_A", "p_B", "F_fr")
H = 1e-3


def _drive(t: float) -> float:
    return 0.6 * math.sin(2.0 * math.pi * 2.0 * t)


def bench_c(unzipped: str, steps: int, repeats: int, work: str) -> dict[str, float]:
    """Build fmu_bench from the FMU's sources and run it on the extracted FMU."""
    from pendhil.fmu import build

    build(work, bench=True)
    driver = Path(work) / "fmu_bench"
    if not driver.is_file():
        raise SystemExit("fmu_bench was not built (needs a POSIX system with dlopen)")
    out = subprocess.run([str(driver), unzipped, str(steps), str(repeats), str(H)],
                         capture_output=True, text=True, check=True)
    result: dict[str, float] = json.loads(out.stdout)
    return result


def bench_fmpy(fmu: str, unzipped: str, steps: int, repeats: int) -> dict[str, float]:
    """fmpy's FMU2Slave API, and the raw ctypes functions of the same loaded library."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    vin = [vr[n] for n in INPUTS]
    vout = [vr[n] for n in OUTPUTS]
    api: list[float] = []
    raw: list[float] = []
    for rep in range(repeats):
        s = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier="PneumaticPendulum", instanceName=f"bench{rep}")
        s.instantiate()
        s.setupExperiment(startTime=0.0)
        s.setReal([vr["theta"]], [0.01])
        s.enterInitializationMode()
        s.exitInitializationMode()
        t = 0.0
        times = []
        for _ in range(steps):
            t0 = time.perf_counter()
            s.setReal(vin, [_drive(t), 0.0, 0.0])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=H)
            s.getReal(vout)
            times.append(time.perf_counter() - t0)
            t += H
        api.append(statistics.median(times))
        # raw: the loaded library's functions, no argtypes, arrays built once
        lib = s.dll
        comp = s.component
        n_in, n_out = len(vin), len(vout)
        c_vin = (ctypes.c_uint * n_in)(*vin)
        c_vout = (ctypes.c_uint * n_out)(*vout)
        c_in = (ctypes.c_double * n_in)()
        c_out = (ctypes.c_double * n_out)()
        set_real, do_step, get_real = lib.fmi2SetReal, lib.fmi2DoStep, lib.fmi2GetReal
        c_h = ctypes.c_double(H)
        times = []
        for _ in range(steps):
            t0 = time.perf_counter()
            c_in[0] = _drive(t)
            set_real(comp, c_vin, n_in, c_in)
            if do_step(comp, ctypes.c_double(t), c_h, 1) != 0:
                raise SystemExit(f"doStep failed at t={t}")
            get_real(comp, c_vout, n_out, c_out)
            times.append(time.perf_counter() - t0)
            t += H
        raw.append(statistics.median(times))
        s.terminate()
        s.freeInstance()
    return {"fmpy_api_us": 1e6 * statistics.median(api),
            "fmpy_ctypes_us": 1e6 * statistics.median(raw)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="doStep calls per repeat")
    parser.add_argument("--repeats", type=int, default=5, help="repeats (median of medians)")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")
    args = parser.parse_args(argv)

    import fmpy

    from pendhil.fmu import fmu_path
    from pendhil.jsonout import dumps

    fmu = str(fmu_path())
    with tempfile.TemporaryDirectory(prefix="pendhil-fmu-bench-") as work:
        unzipped = fmpy.extract(fmu, unzipdir=str(Path(work) / "fmu"))
        c = bench_c(unzipped, args.steps, args.repeats, str(Path(work) / "build"))
        py = bench_fmpy(fmu, unzipped, args.steps, args.repeats)
    result = {"fmu": fmu, "step_s": H, "steps": args.steps, "repeats": args.repeats,
              "c_us": c["median_us"], "c_p99_us": c["p99_us"], **py,
              "fmpy_overhead_x": py["fmpy_api_us"] / c["median_us"]}
    if args.json:
        print(dumps(result))
    else:
        print(f"FMU {fmu}")
        print(f"µs per doStep at {H * 1e3:g} ms (set 3 inputs, doStep, get 9 outputs), "
              f"median of {args.repeats}×{args.steps}:")
        print(f"  C driver (dlopen)          {c['median_us']:8.3f}   (p99 {c['p99_us']:.3f})")
        print(f"  fmpy ctypes, raw functions {py['fmpy_ctypes_us']:8.3f}")
        print(f"  fmpy FMU2Slave API         {py['fmpy_api_us']:8.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
