"""``pendhil sweep``: a robustness study — many co-simulations of one scenario, varied.

Reads a sweep spec (a shipped name, see ``--list``, or a .toml path), checks every run,
executes the runs on a local process pool (``--workers N``, default the CPU count) or on
a Dask cluster (``--scheduler tcp://HOST:PORT``), writes ``<out>/<name>.parquet`` (one
row per run, appended as runs finish; ``--resume`` runs only what is missing) and the
figure ``<out>/<name>.png`` (balanced fraction per design over the spec's two summary
axes, metric distributions). ``--json`` prints counts and the balanced fraction per
design. A progress bar (runs/s, ETA) shows on a terminal unless ``--quiet``.

Exit status: 0 when the sweep ran (falls and FMU errors of single runs are results, in
the table), 2 on bad input.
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
    parser.add_argument("--fmu", default=None, metavar="PATH", help="plant FMU to use")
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
                            on_start=start,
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
