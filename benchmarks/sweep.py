"""Sweep throughput: runs per minute and efficiency on the local pool; Dask 2 vs 1 worker.

The sweep: the default scenario with 10 s runs (its Kalman filter on the wire's sensors),
two designs (integrate:0, ackermann) × Monte Carlo ±20 % on m_s and b, ``--runs`` runs.

- ``closed_loop_us``: median µs per step of ``SimSession.run`` (the closed loop: tick +
  FMU step + the result arrays, no recording) over rows of the same sweep, run serially
  in this process on one core; ``bare_fmu_us`` the same FMU stepped with that run's u
  sequence replayed (set inputs, doStep, read outputs) — the loop's floor;
- ``pool``: ``run_sweep(workers=2)`` ``--repeats`` times: ``runs_per_min`` and
  ``efficiency`` = (Σ steps of the rows × the loop's µs/step) ÷ (wall × workers), i.e.
  the share of the workers' time spent in the loop itself (1.0: the sweep machinery —
  process start, building, metrics, the table — costs nothing); the µs/step of each
  repeat is measured just before and just after it (one row per design, serially, one
  core) so it sees the same load. Medians over repeats; ``pool_1`` the same on one
  worker (the machinery's own cost, without two workers contending for shared cores);
  ``loop_share`` = Σ of the rows' step-loop wall times measured inside the workers ÷
  (wall × workers): the same ratio with the loop timed under the sweep's own load;
  ``cpu_ms_per_run``: the CPU time (user+system) the sweep's processes spent per run —
  the pool's workers (``RUSAGE_CHILDREN`` once they are joined) and this process (the
  table) — and ``cpu_runs_per_min`` = workers × 60 s ÷ that: the throughput of
  ``workers`` cores that were the sweep's alone, which a shared machine's wall-clock
  figure cannot show (it is not a measured wall-clock rate);
- ``pool_speedup`` = runs/min of ``pool`` ÷ runs/min of ``pool_1`` and ``parallel_efficiency``
  = speedup ÷ workers: the classic parallel efficiency (1.0: two workers do twice the
  runs of one), beside the loop-time ``efficiency`` above (which also charges the sweep
  machinery of a single worker);
- ``breakdown``: where one worker's time per run goes, µs per run by phase (row
  resolved, run built from the cached design, FMU reset with the run's parameters, the
  loop's set-up and result arrays, the step loop, metrics, table row, the pool's pickling
  both ways, the parent's table) over up to 400 rows run serially here (``--breakdown``:
  only this, over ``--runs`` rows);
- ``dask``: loopback LocalClusters of 1 and of 2 workers (processes, one thread each),
  one at a time, each warmed by a sweep of a few runs before its measured one, sweeps
  alternating between them; ``speedup`` = median of wall(1) ÷ wall(2).

The machine may be shared: the load average before and after is recorded beside the
figures. ``--json`` prints one document.

    .venv/bin/python benchmarks/sweep.py [--runs 120] [--repeats 3] [--no-dask] [--json]
                                         [--breakdown]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SPEC = """
name = "bench"
scenario = "default"
seed = 1
samples = {samples}
[set]
duration = 10.0
[grid]
design = ["integrate:0", "ackermann"]
[random]
"plant.m_s" = {{ dist = "uniform", rel = 0.2 }}
"plant.b" = {{ dist = "uniform", rel = 0.2 }}
"""


def loop_cost(spec: Any, n: int) -> tuple[float, float]:
    """Median µs per step of the closed loop and of the bare FMU (u replayed), over the
    first ``n`` rows of each design, serially in this process."""
    from pendhil.cosim.plant import FmuPlant
    from pendhil.cosim.session import SimSession
    from pendhil.sweep import resolve, rows
    from pendhil.sweep.worker import build

    closed, bare = [], []
    all_rows = rows(spec)
    pick = all_rows[:n] + all_rows[spec.samples:spec.samples + n]
    with FmuPlant() as plant, FmuPlant() as twin:
        for row in pick:
            res = resolve(spec, row)
            built = build(res)
            session = SimSession(built, plant=plant, delay=res.delay)
            t0 = time.perf_counter()
            out = session.run()
            closed.append((time.perf_counter() - t0) / len(out.t) * 1e6)
            run = res.world.runs[0]
            twin.reset(run.plant, dict(zip(("x", "x_dot", "theta", "theta_dot", "F",
                                            "F_dot"), run.x0, strict=True)))
            step, inputs, ts = twin.step, twin.inputs, built.ts
            us = out.u.tolist()
            t0 = time.perf_counter()
            for u in us[:-1]:
                inputs[0] = u
                step(ts)
            bare.append((time.perf_counter() - t0) / max(1, len(us) - 1) * 1e6)
    return statistics.median(closed), statistics.median(bare)


def breakdown(spec: Any, n: int) -> dict[str, Any]:
    """µs per run of each phase of a worker's runs, ``n`` rows (half of each design) run
    here serially in chunks as a one-worker pool gets them, after a first chunk has loaded
    the FMU instance and the designs: the worker's phases (``PHASES`` of
    pendhil.sweep.worker, timed inside ``run_chunk``), ``ipc`` (the pool's pickling of each
    task and of its result rows, both ways, per run), ``table`` (the parent's
    ResultsWriter: rows queued, part files, the final merge, per run) and ``other`` (the
    chunks' wall time not in a phase); ``loop_fraction`` = loop ÷ the sum of all. The rows
    are checked first, as ``run_sweep`` checks them before its pool forks (the workers
    inherit the resolved rows: ``resolve`` is then a look-up)."""
    import pickle
    from multiprocessing.reduction import ForkingPickler

    from pendhil.sweep import rows
    from pendhil.sweep.columns import metric_keys
    from pendhil.sweep.executors import chunked
    from pendhil.sweep.results import ResultsWriter
    from pendhil.sweep.sampling import check_rows
    from pendhil.sweep.worker import PhaseClock, run_chunk, warm

    all_rows = rows(spec)
    half = max(1, n // 2)
    pick = all_rows[:half] + all_rows[spec.samples:spec.samples + half]
    check_rows(spec, all_rows)  # as run_sweep does before its pool starts
    warm(spec, pick)
    run_chunk(spec, pick[:2])  # the FMU instance, the imports
    clock = PhaseClock()
    chunks = chunked(pick, 1)
    t0 = time.perf_counter()
    results = [run_chunk(spec, c, clock=clock) for c in chunks]
    wall = time.perf_counter() - t0
    t0 = time.perf_counter()
    for c, r in zip(chunks, results, strict=True):
        pickle.loads(ForkingPickler.dumps((run_chunk, (spec.digest(), c, None, "native"))))
        pickle.loads(ForkingPickler.dumps(r))
    ipc = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        warm_writer = ResultsWriter(Path(d) / "warm.parquet", spec, metric_keys())
        warm_writer.add(results[0])
        warm_writer.finish()  # the imports, pyarrow's first use
        t0 = time.perf_counter()
        writer = ResultsWriter(Path(d) / "bench.parquet", spec, metric_keys())
        for r in results:
            writer.add(r)
        writer.finish()
        table = time.perf_counter() - t0
    us = clock.us_per_run()
    runs = clock.runs
    us["other"] = max(0.0, wall / runs * 1e6 - sum(us.values()))
    us["ipc"] = ipc / runs * 1e6
    us["table"] = table / runs * 1e6
    total = sum(us.values())
    return {"runs": runs, "chunks": len(chunks), "us_per_run": us, "total_us": total,
            "share": {k: v / total for k, v in us.items()},
            "loop_fraction": us["loop"] / total}


def _steps(path: Path) -> tuple[int, float]:
    """Σ steps of the rows and Σ of their step loops' wall time (s, in the workers)."""
    import pyarrow.parquet as pq

    t = pq.read_table(path, columns=["samples", "loop_s"])
    return (int(sum(t.column("samples").to_pylist())),
            float(sum(t.column("loop_s").to_pylist())))


def pool(spec: Any, repeats: int, workers: int) -> dict[str, Any]:
    """``run_sweep`` on a local pool ``repeats`` times, each between two measurements of
    the loop's µs/step (their mean is that repeat's reference: the load of the moment);
    medians of runs/min and efficiency over the repeats."""
    import resource

    from pendhil.sweep import run_sweep

    def cpu(who: int) -> float:
        r = resource.getrusage(who)
        return r.ru_utime + r.ru_stime

    walls, rpm, eff, ref, share, cpu_ms = [], [], [], [], [], []
    for _ in range(repeats):
        before = loop_cost(spec, 1)[0]
        with tempfile.TemporaryDirectory() as d:
            c0 = cpu(resource.RUSAGE_CHILDREN) + cpu(resource.RUSAGE_SELF)
            o = run_sweep(spec, Path(d), workers=workers)
            c1 = cpu(resource.RUSAGE_CHILDREN) + cpu(resource.RUSAGE_SELF)
            steps, loops = _steps(o.path)
        cpu_ms.append((c1 - c0) / o.ran * 1e3)
        us = 0.5 * (before + loop_cost(spec, 1)[0])
        ref.append(us)
        walls.append(o.wall)
        rpm.append(o.ran / o.wall * 60)
        eff.append(steps * us * 1e-6 / (o.wall * workers))
        share.append(loops / (o.wall * workers))
    return {"workers": workers, "wall_s": walls, "loop_us": ref,
            "runs_per_min": statistics.median(rpm), "efficiency": statistics.median(eff),
            "efficiency_all": eff, "loop_share": statistics.median(share),
            "loop_share_all": share, "cpu_ms_per_run": statistics.median(cpu_ms),
            "cpu_ms_per_run_all": cpu_ms,
            "cpu_runs_per_min": workers * 60e3 / statistics.median(cpu_ms)}


def dask(spec: Any, repeats: int) -> dict[str, Any]:
    """The sweep on loopback LocalClusters of 1 and of 2 workers (processes, one thread
    each), alternately ``repeats`` times; ``speedup`` is the median of the per-repeat
    ratios wall(1) / wall(2). One cluster at a time: each is started, warmed by a sweep of
    a few runs (the workers' imports, FMU instance and designs, as in a cluster's steady
    state) and closed after its measured sweep, so no idle cluster's scheduler (in this
    process) and workers take CPU from the measured one."""
    from distributed import LocalCluster

    from pendhil.sweep import run_sweep, sweep_from_text

    kw: dict[str, Any] = {"threads_per_worker": 1, "processes": True,
                          "host": "127.0.0.1", "dashboard_address": None}
    few = sweep_from_text(SPEC.format(samples=4), name="bench")
    walls: dict[int, list[float]] = {1: [], 2: []}
    for _ in range(repeats):
        for n in (1, 2):
            with LocalCluster(n_workers=n, **kw) as c:
                for sweep, keep in ((few, False), (spec, True)):
                    with tempfile.TemporaryDirectory() as d:
                        wall = run_sweep(sweep, Path(d), scheduler=c.scheduler_address).wall
                    if keep:
                        walls[n].append(wall)
    ratios = [a / b for a, b in zip(walls[1], walls[2], strict=True)]
    return {"wall_1_s": walls[1], "wall_2_s": walls[2], "ratios": ratios,
            "median_wall_1_s": statistics.median(walls[1]),
            "median_wall_2_s": statistics.median(walls[2]),
            "speedup": statistics.median(ratios)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=120, help="runs per sweep (even)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--no-dask", action="store_true")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--breakdown", action="store_true",
                    help="only the per-run breakdown of a worker's time (µs per phase)")
    args = ap.parse_args(argv)
    import logging

    logging.getLogger("distributed").setLevel(logging.ERROR)
    from pendhil.sweep import sweep_from_text

    spec = sweep_from_text(SPEC.format(samples=max(1, args.runs // 2)), name="bench")
    load0 = os.getloadavg()
    if args.breakdown:
        doc0 = {"load_avg_before": load0, "breakdown": breakdown(spec, spec.n_runs),
                "load_avg_after": os.getloadavg()}
        print(json.dumps(doc0, indent=2) if args.json else _breakdown_text(doc0))
        return 0
    us, bare = loop_cost(spec, 3)
    doc: dict[str, Any] = {"runs": spec.n_runs, "duration_s": 10.0, "ts": 1e-3,
                           "repeats": args.repeats, "cpu_count": os.cpu_count(),
                           "load_avg_before": load0, "closed_loop_us": us,
                           "bare_fmu_us": bare, "closed_over_bare": us / bare}
    doc["pool"] = pool(spec, args.repeats, args.workers)
    if args.workers != 1:  # the machinery's own cost, without contention for the cores
        doc["pool_1"] = pool(spec, args.repeats, 1)
    if "pool_1" in doc:  # classic parallel efficiency: speed-up ÷ workers
        speedup = doc["pool"]["runs_per_min"] / doc["pool_1"]["runs_per_min"]
        doc["pool_speedup"] = speedup
        doc["parallel_efficiency"] = speedup / args.workers
    doc["breakdown"] = breakdown(spec, min(spec.n_runs, 400))
    if not args.no_dask:
        doc["dask"] = dask(spec, args.repeats)
    doc["load_avg_after"] = os.getloadavg()
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        p = doc["pool"]
        print(f"closed loop {us:.2f} µs/step, bare FMU {bare:.2f} µs/step "
              f"(ratio {us / bare:.2f})")
        for key in ("pool", "pool_1"):
            if key in doc:
                p = doc[key]
                print(f"pool, {p['workers']} worker(s): {p['runs_per_min']:.0f} runs/min, "
                      f"efficiency {p['efficiency']:.2f}, loop share {p['loop_share']:.2f} "
                      f"(medians of {args.repeats}; walls "
                      f"{', '.join(f'{w:.2f}' for w in p['wall_s'])} s); CPU "
                      f"{p['cpu_ms_per_run']:.2f} ms per run: {p['cpu_runs_per_min']:.0f} "
                      f"runs/min on {p['workers']} core(s) of its own")
        if "pool_speedup" in doc:
            print(f"speed-up {args.workers} workers vs 1: {doc['pool_speedup']:.2f}, parallel "
                  f"efficiency (speed-up ÷ workers) {doc['parallel_efficiency']:.2f}")
        print(_breakdown_text(doc))
        if "dask" in doc:
            d = doc["dask"]
            print(f"dask LocalCluster: 2 vs 1 worker speed-up {d['speedup']:.2f} (median wall "
                  f"{d['median_wall_1_s']:.2f} s vs {d['median_wall_2_s']:.2f} s)")
        print(f"load average {load0} -> {doc['load_avg_after']}")
    return 0


def _breakdown_text(doc: dict[str, Any]) -> str:
    b = doc["breakdown"]
    parts = ", ".join(f"{k} {v:.0f}" for k, v in b["us_per_run"].items())
    return (f"one worker's run, µs per run ({b['runs']} runs in {b['chunks']} chunks): "
            f"{parts}; total {b['total_us']:.0f}, loop {b['loop_fraction']:.1%} of it")


if __name__ == "__main__":
    sys.exit(main())
