"""``pendhil sim``: closed-loop co-simulation of a scenario with the plant FMU.

Runs every run of the scenario (shipped name or TOML file) at the controller's period,
records each into an MCAP session (``logs/`` or ``--out``), writes a paper-style PNG of
states and u (runs overlaid), and prints a summary — or with ``--json`` one document with
the first run's metrics under stable keys plus every run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

HELP = "closed-loop co-simulation with the plant FMU"

#: The metrics every summary shows, in this order (keys of response_metrics).
SUMMARY_KEYS = ("balanced", "max_abs_theta", "settling_time", "overshoot", "residual_x",
                "max_abs_u", "time_saturated")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``pendhil sim``."""
    parser.add_argument("--scenario", default=None, metavar="NAME|FILE",
                        help="shipped scenario name or path to a scenario .toml "
                        "(default: 'default'; see --list)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory for the MCAP session(s) and the figure "
                        "(default: logs/)")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON document with the metrics on stdout")
    parser.add_argument("--fmu", default=None, metavar="PATH",
                        help="plant FMU to use (default: the built one, or $PENDHIL_FMU)")
    parser.add_argument("--no-log", action="store_true",
                        help="do not record MCAP sessions (figure and summary only)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNG figure")
    parser.add_argument("--list", action="store_true",
                        help="list the shipped scenarios and exit")


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "—" if v != v else f"{v:.4g}"
    return str(v)


def run(args: argparse.Namespace) -> int:
    """Run the scenario; 0 when every run completed (balanced or not), 1 on an FMU error."""
    from ..cosim.scenarios import load_scenario, shipped_scenarios
    from ..jsonout import dumps

    if args.list:
        names = shipped_scenarios()
        if args.json:
            print(dumps({"scenarios": names}))
        else:
            for name in names:
                print(f"{name:18s} {load_scenario(name).description.splitlines()[0][:78]}")
        return 0
    scenario = load_scenario(args.scenario)
    from tqdm import tqdm

    from ..cosim.master import check_fmu, describe, run_scenario

    check_fmu(scenario, args.fmu)  # every needed variable, before anything runs
    total = scenario.steps * len(scenario.runs)
    out_dir = Path(args.out) if args.out is not None else Path("logs")
    with tqdm(total=total, file=sys.stderr, unit="step", unit_scale=True,
              desc=scenario.name, leave=False, mininterval=0.25) as bar:
        results = run_scenario(scenario, out_dir=out_dir, fmu=args.fmu,
                               record=not args.no_log, progress=bar.update)
    figure = None
    if not args.no_plot:
        figure = _figure(scenario, results, out_dir)
    first = results[0]
    doc: dict[str, Any] = {k: first.metrics.get(k) for k in SUMMARY_KEYS}
    doc.update(fell_at=first.metrics.get("fell_at"), status=first.status,
               scenario=scenario.name, run=first.label, figure=figure, log=first.log_path,
               runs=describe(results))
    if args.json:
        print(dumps(doc))
    else:
        _print_summary(scenario, results, figure)
    return 1 if any(r.status == "error" for r in results) else 0


def _figure(scenario: Any, results: list[Any], out_dir: Path) -> Path:
    from ..plots import plot_response

    first = results[0]
    stem = first.log_path.name[:-5] if first.log_path is not None else scenario.name
    path = out_dir / f"{stem}.png"
    events = [(d.t, f"{d.kind} pulse") for d in scenario.runs[0].disturbances]
    overlays = [(r.label, r.t, r.X, r.u) for r in results[1:]]
    return plot_response(first.t, first.X, first.u, path, title=scenario.name,
                         events=events, overlays=overlays or None,
                         u_limits=first.u_limit, label=first.label)


def _print_summary(scenario: Any, results: list[Any], figure: Path | None) -> None:
    print(f"scenario {scenario.name}: {scenario.duration:g} s at ts = {scenario.ts:g} s, "
          f"{len(results)} run(s)")
    header = ["run", "status", *SUMMARY_KEYS]
    rows = [[r.label, r.status, *(_fmt(r.metrics.get(k)) for k in SUMMARY_KEYS)]
            for r in results]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))
    print("units: theta rad, settling s (2 %), overshoot fraction, x m, u V, saturated s")
    for r in results:
        if r.message:
            print(f"{r.label}: {r.message}")
        if r.log_path is not None:
            print(f"log: {r.log_path}" + (f"  ({r.dropped} records dropped)" if r.dropped
                                          else ""))
    if figure is not None:
        print(f"figure: {figure}")
