"""The same closed loop under every master we have, in one run: µs per closed-loop step.

The loop: the ``default`` scenario's plant FMU and its state-PI design at Ts = 1 ms.

(floor)           both FMUs of the SSP export (controller FMU on the plant's 6 states,
                  plant FMU) stepped from a small C driver, nothing between the FMI calls
                  (``native/floor.c``, built with ``pendhil.cosim.native.build(floor=True)``)
(native)          ``pendhil sim`` of the default scenario with the native loop: the C loop
                  with the Kalman estimator on the wire-quantised sensors, state-PI in C
(native-fmu)      the same with ``--controller fmu`` (the controller FMU stepped from C)
(python)          the default scenario with ``--loop python`` (the reference loop)
(python-fmu)      ``--loop python --controller fmu``
(ecos)            Ecos (ecospy) running the SSP export, ``sim.step(n)``
(libcosim)        libcosim (libcosimpy) running the SSP export, ``ex.step(n)``
(fmpy)            a plain fmpy loop of the SSP's two FMUs: 2 × ``FMU2Slave``,
                  getReal/setReal/doStep per step

The pendhil rows time the step loop alone (``RunResult.loop_s``: ticks and FMU steps, not
building or metrics); the others time ``step`` calls after initialisation. Each master is
timed ``--repeats`` times (mean µs per step of a whole run, wall clock): ``best`` is the
fastest repeat, the least disturbed by other processes on a shared machine (there the
wall time of a run includes the time it waits for a core), ``median`` the median; the
ratio to the floor and the targets use ``best`` of both. Ecos and libcosim exchange values
in Jacobi order (the controller's u acts one period later); the cost per step is what is
compared. ``--json`` prints one document.

    .venv/bin/python benchmarks/masters.py [--steps 10000] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

STATES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")


def _samples(fn: Callable[[], float], repeats: int) -> list[float]:
    return [fn() for _ in range(repeats)]


def _pendhil(steps: int, loop: str, controller: str) -> Callable[[], float]:
    from pendhil.cosim.master import prepare
    from pendhil.cosim.session import simulate
    from pendhil.export.fmu_controller import fmu_plan
    from pendhil.scenario import load_scenario

    sc = load_scenario("default")
    sc = dataclasses.replace(sc, duration=steps * sc.ts)

    def once() -> float:
        with fmu_plan(prepare(sc), controller) as plan:
            res = simulate(plan.runs[0], loop=loop)  # type: ignore[arg-type]
        return res.loop_s / max(res.samples, 1) * 1e6
    return once


def _ssp_parts(ssp: Path, into: Path) -> dict[str, Any]:
    """Unzip the SSP's FMUs; their model descriptions and the plant's parameter set."""
    import fmpy

    with zipfile.ZipFile(ssp) as z:
        z.extractall(into)
    out: dict[str, Any] = {}
    for name in ("PneumaticPendulum", "StatePIController"):
        fmu = into / "resources" / f"{name}.fmu"
        md = fmpy.read_model_description(str(fmu))
        out[name] = (fmu, md, Path(fmpy.extract(str(fmu))))
    ssv = ET.parse(into / "resources" / "plant.ssv").getroot()
    params = {}
    for p in ssv.iter():
        if p.tag.endswith("Parameter"):
            kind = p[0].tag.rsplit("}", 1)[-1]
            params[p.get("name")] = (kind, p[0].get("value"))
    out["plant_params"] = params
    return out


def _floor(parts: dict[str, Any], steps: int) -> Callable[[], float]:
    from pendhil.cosim import native

    driver = native.library_path().parent / "pendhil_floor"
    if not driver.is_file():
        native.build(floor=True)
    _, pmd, pdir = parts["PneumaticPendulum"]
    _, cmd, cdir = parts["StatePIController"]
    pv = {v.name: v for v in pmd.modelVariables}
    cv = {v.name: v for v in cmd.modelVariables}
    sets = []
    for name, (kind, value) in parts["plant_params"].items():
        v = pv.get(name) or pv.get(name.removesuffix("_start"))
        if v is None:
            continue
        sets.append(f"{'i' if kind in ('Integer', 'Enumeration') else 'r'}:"
                    f"{v.valueReference}={value}")
    argv = [str(driver), str(pdir), pmd.coSimulation.modelIdentifier, pmd.guid, str(cdir),
            cmd.coSimulation.modelIdentifier, cmd.guid, str(steps), "0.001",
            ",".join(str(pv[s].valueReference) for s in STATES), str(pv["u"].valueReference),
            ",".join(str(cv[s].valueReference) for s in STATES), str(cv["u"].valueReference),
            *sets]

    def once() -> float:
        out = subprocess.run(argv, capture_output=True, text=True, check=True).stdout
        return float(json.loads(out)["us_per_step"])
    return once


def _ecos(ssp: Path, steps: int) -> Callable[[], float]:
    from ecospy import EcosSimulation

    from pendhil.export.ssp import PARAMETER_SET

    def once() -> float:
        # Ecos unpacks the SSP into $TMPDIR/ecos_ssp_<uuid> and never removes it
        before = os.environ.get("TMPDIR")
        with tempfile.TemporaryDirectory(prefix="pendhil-ecos-") as scratch:
            os.environ["TMPDIR"] = scratch
            sim = EcosSimulation(ssp_path=str(ssp), step_size=1e-3)
            try:
                sim.init(parameter_set=PARAMETER_SET)
                t0 = time.perf_counter()
                sim.step(steps)
                dt = time.perf_counter() - t0
                sim.terminate()
            finally:
                sim.free()
                if before is None:
                    os.environ.pop("TMPDIR", None)
                else:
                    os.environ["TMPDIR"] = before
        return dt / steps * 1e6
    return once


def _libcosim(ssp: Path, steps: int) -> Callable[[], float]:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

    log_output_level(CosimLogLevel.ERROR)

    def once() -> float:
        ex = CosimExecution.from_ssp_file(str(ssp), step_size=1_000_000)
        t0 = time.perf_counter()
        ex.step(steps)
        return (time.perf_counter() - t0) / steps * 1e6
    return once


def _fmpy(parts: dict[str, Any], steps: int) -> Callable[[], float]:
    from fmpy.fmi2 import FMU2Slave

    _, pmd, pdir = parts["PneumaticPendulum"]
    _, cmd, cdir = parts["StatePIController"]
    pv = {v.name: v for v in pmd.modelVariables}
    cv = {v.name: v for v in cmd.modelVariables}

    def once() -> float:
        plant = FMU2Slave(guid=pmd.guid, unzipDirectory=str(pdir),
                          modelIdentifier=pmd.coSimulation.modelIdentifier, instanceName="p")
        ctrl = FMU2Slave(guid=cmd.guid, unzipDirectory=str(cdir),
                         modelIdentifier=cmd.coSimulation.modelIdentifier, instanceName="c")
        for f in (plant, ctrl):
            f.instantiate()
            f.setupExperiment(startTime=0.0)
        for name, (kind, value) in parts["plant_params"].items():
            v = pv.get(name) or pv.get(name.removesuffix("_start"))
            if v is None:
                continue
            if kind in ("Integer", "Enumeration"):
                plant.setInteger([v.valueReference], [int(value)])
            else:
                plant.setReal([v.valueReference], [float(value)])
        for f in (plant, ctrl):
            f.enterInitializationMode()
            f.exitInitializationMode()
        out_vr = [pv[s].valueReference for s in STATES]
        in_vr = [cv[s].valueReference for s in STATES]
        u_vr, cu_vr = [pv["u"].valueReference], [cv["u"].valueReference]
        t = 0.0
        t0 = time.perf_counter()
        for _ in range(steps):
            ctrl.setReal(in_vr, plant.getReal(out_vr))
            ctrl.doStep(t, 1e-3)
            plant.setReal(u_vr, ctrl.getReal(cu_vr))
            plant.doStep(t, 1e-3)
            t += 1e-3
        dt = time.perf_counter() - t0
        for f in (plant, ctrl):
            f.terminate()
            f.freeInstance()
        return dt / steps * 1e6
    return once


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from pendhil.export.ssp import export_system

    rows: dict[str, float | str] = {}
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="pendhil-masters-") as tmp:
        ssp, _ = export_system("default", None, Path(tmp) / "default.ssp")
        parts = _ssp_parts(ssp, Path(tmp) / "ssp")
        cases: list[tuple[str, Callable[[], Callable[[], float]]]] = [
            ("floor", lambda: _floor(parts, args.steps)),
            ("native", lambda: _pendhil(args.steps, "native", "python")),
            ("native-fmu", lambda: _pendhil(args.steps, "native", "fmu")),
            ("python", lambda: _pendhil(args.steps, "python", "python")),
            ("python-fmu", lambda: _pendhil(args.steps, "python", "fmu")),
            ("ecos", lambda: _ecos(ssp, args.steps)),
            ("libcosim", lambda: _libcosim(ssp, args.steps)),
            ("fmpy", lambda: _fmpy(parts, args.steps)),
        ]
        for name, make in cases:
            try:
                fn = make()
                fn()  # warm-up: loads, extraction, first-call costs
                got = _samples(fn, args.repeats)
                rows[name] = statistics.median(got)
                best[name] = min(got)
            except Exception as exc:  # a master that is not installed here
                rows[name] = f"unavailable: {type(exc).__name__}: {exc}"
    floor = best.get("floor")
    doc: dict[str, Any] = {
        "steps": args.steps, "repeats": args.repeats,
        "load_average": list(os.getloadavg()),
        "us_per_step": rows,
        "best_us_per_step": best,
        "ratio_to_floor": {k: v / floor for k, v in best.items() if floor},
    }
    if floor and "native" in best:
        nat = best["native"]
        doc["targets"] = {"native_le_3x_floor": nat <= 3.0 * floor}
        if "ecos" in best:
            doc["targets"]["native_3x_faster_than_ecos"] = 3.0 * nat <= best["ecos"]
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"{args.steps} steps of 1 ms, median of {args.repeats}; load average "
          + " ".join(f"{v:.2f}" for v in doc["load_average"]))
    print(f"{'master':<12} {'best µs':>9} {'median µs':>10} {'× floor':>8}")
    for name, v in rows.items():
        if isinstance(v, float):
            r = doc["ratio_to_floor"].get(name)
            print(f"{name:<12} {best[name]:>9.3f} {v:>10.3f} "
                  f"{'' if r is None else f'{r:>8.1f}'}")
        else:
            print(f"{name:<12} {v}")
    for k, ok in doc.get("targets", {}).items():
        print(f"target {k}: {'met' if ok else 'missed'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
