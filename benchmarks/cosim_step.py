"""Median µs per 1 ms co-simulation step: closed loop vs bare FMU (fast path vs fmpy API).

(a) closed loop: FmuPlant + FmuRig + ControlLoop with the state-PI block (no estimator)
    + MCAP recording of plant, measurement and controller (pendhil.log.Recorder), the
    per-step calls of the co-simulation master: ``u = loop.tick(t, plant.last)`` (the
    tick records the plant state too, in one recorder call) then ``plant.step(ts)``;
(b) the bare FMU through the same fast ctypes path (set inputs, doStep, get 9 outputs),
    replaying the u sequence of (a) so the FMU's solver does the same work;
(c) the same steps through fmpy's FMU2Slave.setReal/doStep/getReal.

(a) and (b) run interleaved, block by block (100 closed-loop steps, then the same 100
steps bare on a second FMU instance), so load from other processes hits both alike; (c)
runs afterwards. Each figure is the median over blocks of 100 steps (per-step time =
block time / 100); ``closed_over_fast_blocks`` is the median of the per-block ratios.
Target: (a) ≤ 1.5 × (b). ``--json`` prints one document with closed_loop_us, fast_fmu_us,
fmpy_api_us and the ratios.

    .venv/bin/python benchmarks/cosim_step.py [--steps 5000] [--json]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
import warnings

BLOCK = 100


def _blocks(samples: list[float]) -> float:
    return statistics.median(samples) / BLOCK * 1e6


def interleaved(steps: int, out_dir: str) -> tuple[float, float, float, list[float], object]:
    """(a) and (b) block by block; returns (a µs, b µs, median block ratio, us, run)."""
    from pendhil.cosim.master import build_controller
    from pendhil.cosim.plant import STATES, FmuPlant
    from pendhil.cosim.rig import FmuRig
    from pendhil.cosim.scenarios import load_scenario
    from pendhil.log import Recorder
    from pendhil.loop import ControlLoop

    sc = load_scenario("default")
    run = sc.runs[0]
    ts = sc.ts
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        block, _ = build_controller(run, ts)
    start = dict(zip(STATES, run.x0, strict=True))
    plant = FmuPlant(run.plant, start=start)
    bare = FmuPlant(run.plant, start=start, instance_name="bare")
    rig = FmuRig(plant)
    rec = Recorder.create(out_dir, scenario="bench-cosim", clock="virtual")
    loop = ControlLoop(rig, block, None, rec)
    us: list[float] = []
    ta: list[float] = []
    tb: list[float] = []
    perf = time.perf_counter
    tick, step = loop.tick, plant.step
    bset, bstep = bare.set_input, bare.step
    add = us.append
    k = 0
    for _ in range(steps // BLOCK):
        k0 = k
        t0 = perf()
        for _ in range(BLOCK):  # (a): the master's per-step calls
            add(tick(k * ts, plant.last))
            step(ts)
            k += 1
        t1 = perf()
        for j in range(k0, k0 + BLOCK):  # (b): the same inputs, bare
            bset(us[j])
            bstep(ts)
        t2 = perf()
        ta.append(t1 - t0)
        tb.append(t2 - t1)
    assert bare.last == plant.last, "the bare replay must follow the closed loop exactly"
    plant.close()
    bare.close()
    rec.close(counts={"steps": k})
    ratio = statistics.median(a / b for a, b in zip(ta, tb, strict=True))
    return _blocks(ta), _blocks(tb), ratio, us, run


def fmpy_api(us: list[float], run: object, ts: float) -> float:
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    from pendhil.cosim.plant import INPUTS, OUTPUTS, STATES
    from pendhil.fmu import fmu_path
    from pendhil.plant import FRICTION_MODELS, TD_COUPLINGS

    path = str(fmu_path())
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = fmpy.extract(path)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    for name, value in run.plant.as_dict().items():  # type: ignore[attr-defined]
        if name == "friction":
            s.setInteger([vr[name]], [FRICTION_MODELS.index(value)])
        elif name == "td_coupling":
            s.setInteger([vr[name]], [TD_COUPLINGS.index(value)])
        else:
            s.setReal([vr[name]], [float(value)])
    for name, value in zip(STATES, run.x0, strict=True):  # type: ignore[attr-defined]
        s.setReal([vr[name]], [value])
    s.enterInitializationMode()
    s.exitInitializationMode()
    vin = [vr[n] for n in INPUTS]
    vout = [vr[n] for n in OUTPUTS]
    times: list[float] = []
    perf = time.perf_counter
    it = iter(us)
    t = 0.0
    for _ in range(len(us) // BLOCK):
        t0 = perf()
        for _ in range(BLOCK):
            s.setReal(vin, [next(it), 0.0, 0.0])
            s.doStep(currentCommunicationPoint=t, communicationStepSize=ts)
            t += ts
            s.getReal(vout)
        times.append(perf() - t0)
    s.terminate()
    s.freeInstance()
    return _blocks(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=5000, help="1 ms steps per measurement")
    ap.add_argument("--json", action="store_true", help="one JSON document on stdout")
    args = ap.parse_args(argv)
    steps = max(BLOCK, args.steps // BLOCK * BLOCK)
    with tempfile.TemporaryDirectory() as tmp:
        a, b, ratio, us, run = interleaved(steps, tmp)
    c = fmpy_api(us, run, 1e-3)
    doc = {"steps": steps, "closed_loop_us": a, "fast_fmu_us": b, "fmpy_api_us": c,
           "closed_loop_over_fast": a / b, "closed_over_fast_blocks": ratio,
           "fmpy_over_fast": c / b, "target_closed_loop_over_fast": 1.5}
    if args.json:
        from pendhil.jsonout import dumps

        print(dumps(doc))
    else:
        print(f"median per 1 ms step over {steps} steps (blocks of {BLOCK}):")
        print(f"  (a) closed loop (FMU + state-PI + recording): {a:7.2f} µs")
        print(f"  (b) bare FMU, fast ctypes path:               {b:7.2f} µs")
        print(f"  (c) bare FMU, fmpy FMU2Slave methods:         {c:7.2f} µs")
        print(f"  (a)/(b) = {a / b:.2f} (target ≤ 1.5; median of block ratios {ratio:.2f})"
              f"   (c)/(b) = {c / b:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
