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
runs afterwards. Two more loops, interleaved the same way, break (a) − (b) down: the
state-PI block alone on the FMU (no loop, no recording) and the ControlLoop without a
recorder (``breakdown_us`` in the JSON). Each figure is the median over blocks of 100
steps (per-step time = block time / 100); ``closed_over_fast_blocks`` is the median of
the per-block ratios.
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
from typing import Any

BLOCK = 100


def _blocks(samples: list[float]) -> float:
    return statistics.median(samples) / BLOCK * 1e6


def interleaved(steps: int, out_dir: str) -> dict[str, Any]:
    """(a), (b) and the two breakdown loops, block by block, on four FMU instances.

    Returns the medians (µs per step) ``closed``, ``bare``, ``block`` (the state-PI block
    stepped on the FMU's state and its u set, no loop, no recording), ``norec`` (the
    ControlLoop without a recorder), the median of the per-block ratios (a)/(b), the u
    sequence of (a) and the run.
    """
    from pendhil.cosim.plant import STATES, FmuPlant
    from pendhil.cosim.rig import FmuRig
    from pendhil.log import Recorder
    from pendhil.loop import ControlLoop
    from pendhil.scenario import build_controller, load_scenario

    sc = load_scenario("default")
    run = sc.runs[0]
    ts = sc.ts

    def block_():  # type: ignore[no-untyped-def]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return build_controller(run, ts)[0]

    start = dict(zip(STATES, run.x0, strict=True))
    plant = FmuPlant(run.plant, start=start)
    bare = FmuPlant(run.plant, start=start, instance_name="bare")
    p_blk = FmuPlant(run.plant, start=start, instance_name="block")
    p_nr = FmuPlant(run.plant, start=start, instance_name="norec")
    rec = Recorder.create(out_dir, scenario="bench-cosim", clock="virtual")
    loop = ControlLoop(FmuRig(plant), block_(), None, rec)
    loop_nr = ControlLoop(FmuRig(p_nr), block_(), None, None)
    blk = block_()
    us: list[float] = []
    times: dict[str, list[float]] = {"closed": [], "bare": [], "block": [], "norec": []}
    perf = time.perf_counter
    tick, step = loop.tick, plant.step
    bset, bstep = bare.set_input, bare.step
    kstep, kset, kpstep = blk.step, p_blk.set_input, p_blk.step
    ntick, nstep = loop_nr.tick, p_nr.step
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
        for _ in range(BLOCK):  # breakdown: the block alone on the FMU
            kset(kstep(p_blk.last[:6], None))
            kpstep(ts)
        t3 = perf()
        for j in range(k0, k0 + BLOCK):  # breakdown: the loop without recording
            ntick(j * ts, p_nr.last)
            nstep(ts)
        t4 = perf()
        for name, dt in (("closed", t1 - t0), ("bare", t2 - t1), ("block", t3 - t2),
                         ("norec", t4 - t3)):
            times[name].append(dt)
    assert bare.last == plant.last, "the bare replay must follow the closed loop exactly"
    for p in (plant, bare, p_blk, p_nr):
        p.close()
    rec.close(counts={"steps": k})
    out: dict[str, Any] = {name: _blocks(v) for name, v in times.items()}
    out["ratio"] = statistics.median(
        a / b for a, b in zip(times["closed"], times["bare"], strict=True))
    out["us"] = us
    out["run"] = run
    return out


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
        r = interleaved(steps, tmp)
    a, b, ratio = r["closed"], r["bare"], r["ratio"]
    c = fmpy_api(r["us"], r["run"], 1e-3)
    doc = {"steps": steps, "closed_loop_us": a, "fast_fmu_us": b, "fmpy_api_us": c,
           "closed_loop_over_fast": a / b, "closed_over_fast_blocks": ratio,
           "fmpy_over_fast": c / b, "target_closed_loop_over_fast": 1.5,
           "breakdown_us": {"block_on_fmu": r["block"], "loop_without_recording":
                            r["norec"], "closed_loop": a, "bare_fmu": b}}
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
        print(f"  where (a) − (b) goes: state-PI block {r['block'] - b:.2f} µs, "
              f"loop (read, write, bookkeeping) {r['norec'] - r['block']:.2f} µs, "
              f"recording (one tick record) {a - r['norec']:.2f} µs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
