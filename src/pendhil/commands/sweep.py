"""``pendhil sweep``: a robustness study — many co-simulations of one scenario, varied.

Reads a sweep spec (a shipped name, see ``--list``, or a .toml path), checks every run,
executes the runs on a local process pool (``--workers N``, default the CPU count) or on
a Dask cluster (``--scheduler tcp://HOST:PORT``), writes ``<out>/<name>.parquet`` (one
row per run, appended as runs finish; ``--resume`` runs only what is missing) and the
figure ``<out>/<name>.png`` (balanced fraction per design over the spec's two summary
axes, metric distributions). ``--json`` prints counts and the balanced fraction per
design. A progress bar (runs/s, ETA) shows on a terminal unless ``--quiet``.

Bounded by the machine: local workers are min(``--workers``, runs, CPUs) (a capped request
is noted on stderr); a sweep of more than ``--max-runs`` runs (default 100000) is refused
before a row is built, naming the count; ``--dry-run`` prints the count and the estimated
time (one run measured here) and writes nothing. One sweep at a time writes into an
``--out`` directory (a second gets an error at once). With ``--scheduler``, a Dask
scheduler must connect and answer within 10 s.

Exit status: 0 when the sweep ran (falls and FMU errors of single runs are results, in
the table), 2 on bad input (or a results file that cannot be written), 130 on Ctrl-C or
SIGTERM (the workers are ended and the finished runs merged into the table: ``--resume``
runs the rest).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pendhil sweep``."""
    parser.add_argument("spec", nargs="?", default=None, metavar="SPEC",
                        help="shipped sweep name or path to a sweep .toml (see --list)")
    parser.add_argument("--out", default="logs", metavar="DIR",
                        help="directory for the results table and figure (default: logs/)")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="local worker processes (default: the CPU count)")
    where.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on the Dask cluster of this scheduler (tcp://HOST:PORT; "
                       "needs pendhil[dask])")
    parser.add_argument("--resume", action="store_true",
                        help="keep the existing results and run only the missing runs")
    parser.add_argument("--max-runs", type=int, default=None, metavar="N",
                        help="refuse a sweep of more than N runs (default: "
                        "100000); the count is checked before anything is built")
    parser.add_argument("--dry-run", action="store_true",
                        help="print the run count and the estimated time (a few runs measured "
                        "here) and exit; nothing is written")
    parser.add_argument("--fmu", default=None, metavar="PATH", help="plant FMU to use")
    parser.add_argument("--loop", choices=("native", "python"), default="native",
                        help="who steps each run's loop: the C loop (default; the same "
                        "numbers as the Python loop, bit for bit) or the Python reference "
                        "loop")
    parser.add_argument("--no-plot", action="store_true", help="do not write the figure")
    parser.add_argument("--json", action="store_true",
                        help="print counts and the balanced fraction per design as JSON")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--list", action="store_true", help="list the shipped sweeps")


def run(args: argparse.Namespace) -> int:
    """Run the sweep; 0 when it ran, 2 (a PendhilError) on bad input."""
    from ..jsonout import dumps
    from ..sweep import load_sweep, run_sweep, shipped_sweeps
    from ..sweep.results import read_table
    from ..sweep.runner import DEFAULT_MAX_RUNS
    from ..sweep.spec import SweepError
    from ..sweep.summary import summarize, write_figure

    if args.list:
        names = shipped_sweeps()
        if args.json:
            print(dumps({"sweeps": names}))
        else:
            for n in names:
                print(f"{n}  {' '.join(load_sweep(n).description.split())[:90]}")
        return 0
    if args.spec is None:
        raise SweepError("give a sweep spec (a shipped name, see --list, or a .toml path)")
    spec = load_sweep(args.spec)
    max_runs = DEFAULT_MAX_RUNS if args.max_runs is None else args.max_runs
    if args.dry_run:
        return _dry_run(args, spec, max_runs)
    bar: Any = None
    show = not args.quiet and sys.stderr.isatty()

    def start(n: int) -> None:
        nonlocal bar
        if show:
            from tqdm import tqdm

            bar = tqdm(total=n, unit="run", desc=spec.name, file=sys.stderr,
                       mininterval=0.5, smoothing=0.1)

    try:
        outcome = run_sweep(spec, Path(args.out), workers=args.workers,
                            scheduler=args.scheduler, resume=args.resume, fmu=args.fmu,
                            max_runs=max_runs, on_start=start, loop=args.loop,
                            progress=(lambda n: bar.update(n)) if show else None)
    finally:
        if bar is not None:
            bar.close()
    table = read_table(outcome.path)
    doc = summarize(table)
    doc.update(sweep=spec.name, results=outcome.path, total=outcome.total, ran=outcome.ran,
               skipped=outcome.skipped, wall_s=outcome.wall, executor=outcome.executor,
               workers=outcome.workers if outcome.executor == "pool" else None,
               figure=None)
    if not args.no_plot:
        doc["figure"] = write_figure(table, spec, outcome.path.with_suffix(".png"))
    if args.json:
        print(dumps(doc))
        return 0
    print(f"sweep {spec.name}: {outcome.ran} run(s) in {outcome.wall:.1f} s "
          f"({outcome.skipped} already done), {doc['runs']} in {outcome.path}")
    for d, b in doc["designs"].items():
        print(f"  {d:<14} balanced {b['balanced']:>5} of {b['runs']:<5} "
              f"({b['balanced_fraction']:.3f})  fell {b['status']['fell']}, "
              f"errors {b['status']['error']}")
    if doc["figure"] is not None:
        print(f"figure: {doc['figure']}")
    return 0


def _dry_run(args: argparse.Namespace, spec: Any, max_runs: int) -> int:
    """``--dry-run``: the count, the measured per-run time, the estimate; 0, or 2 when
    the count is over ``--max-runs`` (the sweep would be refused)."""
    from ..jsonout import dumps
    from ..sweep.runner import PROBE_RUNS, dry_run
    from ..sweep.spec import SweepError

    d = dry_run(spec, Path(args.out), workers=args.workers, scheduler=args.scheduler,
                resume=args.resume, fmu=args.fmu, max_runs=max_runs, loop=args.loop)
    if args.json:
        print(dumps({"sweep": spec.name, "runs": d.total, "todo": d.todo,
                     "executor": d.executor, "workers": d.workers,
                     "per_run_s": d.per_run_s, "estimate_s": d.estimate_s,
                     "max_runs": max_runs, "over_max_runs": d.over_limit}))
    else:
        who = (f"{d.workers} worker(s)" if d.executor == "pool"
               else "one Dask worker (divide by the cluster's workers)")
        print(f"sweep {spec.name}: {d.total} run(s), {d.todo} to do; a run takes "
              f"{d.per_run_s:.3f} s here (mean of {min(PROBE_RUNS, d.total)} measured); "
              f"estimated "
              f"{_duration(d.estimate_s)} on {who}")
    if d.over_limit:
        raise SweepError(f"sweep {spec.name!r}: {d.total} runs is more than --max-runs "
                         f"{max_runs}: the sweep would be refused")
    return 0


def _duration(s: float) -> str:
    """``42.0 s``, ``12.5 min``, ``3.2 h``, ``4.1 days``."""
    if s < 120:
        return f"{s:.1f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    if s < 172800:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"
