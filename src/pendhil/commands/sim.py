"""``pendhil sim``: closed-loop co-simulation of a scenario with the plant FMU.

Runs every run of the scenario (shipped name or TOML file) at the controller's period,
records each into an MCAP session (``logs/`` or ``--out``), prints a summary — or with
``--json`` one document — and then writes ONE paper-style PNG of states and u with every
run overlaid (named after the scenario when it has several runs, after the session of its
only run otherwise).

JSON: the top-level keys (``SUMMARY_KEYS``, ``fell_at``, ``status``, ``run``, ``log``) are
run 1's, as before; ``runs`` lists every run (label, status, message, metrics, gains, and
its session path under ``log``); ``logs`` is every session path in run order; ``figure``
the PNG (null with ``--no-plot``, or when it could not be written: then ``figure_error``
says why and the command exits 2 after printing the document).

Exit status: 0 when every run completed — a fall is a result, not an error — 1 on an FMU
error, or with ``--strict`` when any run fell; 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

from ..names import free_path, slug

#: The metrics every summary shows, in this order (keys of response_metrics).
SUMMARY_KEYS = ("balanced", "max_abs_theta", "max_abs_x", "settling_time", "overshoot",
                "residual_x", "max_abs_u", "rms_du", "time_saturated")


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
    parser.add_argument("--map", default=None, metavar="NAME=VAR[*SCALE][+OFFSET],...",
                        help="drive any plant FMU: the loop's signal NAME (inputs u, F_dist, "
                        "tau_dist; outputs x, x_dot, theta, theta_dot, F, F_dot, p_A, p_B, "
                        "F_fr; SI units) is the FMU's Real VAR as NAME = VAR*SCALE+OFFSET "
                        "(inputs are sent as (NAME-OFFSET)/SCALE), e.g. "
                        "u=valve_cmd,theta=pend.phi*0.0174533; unmapped names are looked "
                        "up as they are; F_dist, tau_dist, p_A, p_B, F_fr may be absent. "
                        "Parameters the FMU lacks are not written")
    parser.add_argument("--controller", choices=("python", "fmu"), default="python",
                        help="the control block: the Python block (default) or the "
                        "controller FMU exported from each run's own design (StatePIController"
                        ".fmu, C code; the estimator stays in Python)")
    parser.add_argument("--loop", choices=("native", "python"), default="native",
                        help="who steps the loop: the C loop (default; the same numbers as "
                        "the Python loop, bit for bit) or the Python reference loop")
    parser.add_argument("--no-log", action="store_true",
                        help="do not record MCAP sessions (figure and summary only)")
    parser.add_argument("--no-plot", action="store_true", help="do not write the PNG figure")
    parser.add_argument("--list", action="store_true",
                        help="list the shipped scenarios and exit")
    parser.add_argument("--from-sweep", default=None, metavar="FILE",
                        help="run one row of a sweep's results table again (with --row), "
                        "recorded like any run; the JSON says whether every metric matches")
    parser.add_argument("--row", type=int, default=None, metavar="N",
                        help="the run index of the --from-sweep row")
    parser.add_argument("--strict", action="store_true",
                        help="exit status 1 when any run fell (default: 0 — a fall is a "
                        "result, reported in the summary, not an error)")


def _fmt(v: Any) -> str:
    """A summary cell: yes/no, 4 significant digits, "—" for no value (None or NaN: a
    run that starts fallen has no response to measure)."""
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return "—" if v != v else f"{v:.4g}"
    return str(v)


def _cell(r: Any, key: str) -> str:
    """The summary cell of metric ``key`` for run ``r``: a run that ended in an error was
    not seen to the end, so whether it balanced is unknown ("—", never "yes")."""
    if key == "balanced" and r.status == "error":
        return "—"
    return _fmt(r.metrics.get(key))


def _list(names: list[str], load: Any) -> None:
    """Name and description of each shipped scenario, wrapped at word boundaries."""
    width = max(len(n) for n in names) + 2
    for name in names:
        text = " ".join(load(name).description.split())
        lines = textwrap.wrap(text, width=max(40, 100 - width)) or [""]
        print(name.ljust(width) + lines[0])
        for line in lines[1:]:
            print(" " * width + line)


def _check_out_dir(out_dir: Path) -> None:
    """Make ``out_dir`` or raise a PendhilError naming it — before anything runs."""
    from ..errors import PendhilError

    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise PendhilError(f"--out {out_dir}: cannot create the directory: "
                           f"{exc.strerror or exc}") from None
    if not os.access(out_dir, os.W_OK | os.X_OK):
        raise PendhilError(f"--out {out_dir}: the directory is not writable")


def run(args: argparse.Namespace) -> int:
    """Run the scenario; 0 when every run completed (balanced or not), 1 on an FMU error
    or (``--strict``) a fall; the summary is printed before the figure is written."""
    from ..jsonout import dumps
    from ..scenario import load_scenario, shipped_scenarios

    if args.list:
        names = shipped_scenarios()
        if args.json:
            print(dumps({"scenarios": names}))
        else:
            _list(names, load_scenario)
        return 0
    from ..cosim.master import describe

    out_dir = Path(args.out) if args.out is not None else Path("logs")
    replayed: dict[str, Any] | None = None
    controller = getattr(args, "controller", "python")
    if args.from_sweep is not None or args.row is not None:
        scenario, results, replayed = _from_sweep(args, out_dir)
    else:
        scenario = load_scenario(args.scenario)
        results = _run_scenario(scenario, args, out_dir)
    status = 1 if any(r.status == "error" for r in results) else 0
    if args.strict and any(r.status == "fell" for r in results):
        status = 1
    first = results[0]
    doc: dict[str, Any] = {k: first.metrics.get(k) for k in SUMMARY_KEYS}
    doc.update(fell_at=first.metrics.get("fell_at"), status=first.status,
               scenario=scenario.name, run=first.label, figure=None, log=first.log_path,
               logs=[r.log_path for r in results], runs=describe(results))
    if controller != "python":
        doc["controller"] = controller
    if replayed is not None:
        doc["sweep"] = replayed
    if not args.json:  # the summary first: a figure that cannot be written loses nothing
        _print_summary(scenario, results)
        if replayed is not None:
            print(f"sweep row {replayed['row']} of {replayed['file']}: "
                  + ("every metric matches the table" if replayed["matches"]
                     else f"differs from the table in {', '.join(replayed['differs'])}"))
    from ..errors import PendhilError

    error: PendhilError | None = None
    if not args.no_plot:
        try:
            doc["figure"] = _figure(scenario, results, out_dir)
        except PendhilError as exc:
            error = exc
            doc["figure_error"] = str(exc)
    if args.json:
        print(dumps(doc))
    elif doc["figure"] is not None:
        print(f"figure: {doc['figure']}")
    if error is not None:
        raise error
    return status


class StepCount:
    """A run's progress counted, not shown: what stands in for tqdm's bar off a terminal
    and with ``--quiet`` (where the CLI disables tqdm anyway), so that tqdm, ≈ 10 ms to
    import, is imported only to show a bar. ``n`` steps so far."""

    def __init__(self) -> None:
        self.n = 0

    def update(self, n: int = 1) -> None:
        """n more steps done."""
        self.n += n

    def __enter__(self) -> StepCount:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def _progress(total: int, desc: str, args: argparse.Namespace) -> Any:
    """tqdm's bar on stderr when it is a terminal (and not ``--quiet``), else a
    :class:`StepCount`; either is a context manager with ``update(n)``."""
    if getattr(args, "quiet", False) or getattr(args, "sub_quiet", False) or \
            not sys.stderr.isatty():
        return StepCount()
    from tqdm import tqdm

    return tqdm(total=total, file=sys.stderr, unit="step", unit_scale=True, desc=desc,
                leave=False, mininterval=0.25)


def _run_scenario(scenario: Any, args: argparse.Namespace, out_dir: Path) -> list[Any]:
    """Every run of the scenario, with a progress bar on stderr (a terminal's)."""
    import contextlib

    from ..cosim.master import map_fmu, prepare, run_plan

    if not args.no_log:  # the sessions' git revision, asked while the runs are built
        from ..log.record.metadata import prefetch_git_revision

        prefetch_git_revision()
    mapping = getattr(args, "map", None)
    fmu = args.fmu if mapping is None else map_fmu(args.fmu, mapping)
    plan = prepare(scenario, fmu)  # every needed variable, every run built, first
    controller = getattr(args, "controller", "python")
    planned: Any = contextlib.nullcontext(plan)
    if controller != "python":  # the export machinery only when a controller FMU runs
        from ..export.fmu_controller import fmu_plan

        planned = fmu_plan(plan, controller)
    total = scenario.steps * len(scenario.runs)
    if not (args.no_log and args.no_plot):
        _check_out_dir(out_dir)
    with _progress(total, scenario.name, args) as bar, planned as plan:
        return run_plan(plan, out_dir=out_dir, record=not args.no_log,
                        progress=bar.update, loop=getattr(args, "loop", "native"))


def _from_sweep(args: argparse.Namespace,
                out_dir: Path) -> tuple[Any, list[Any], dict[str, Any]]:
    """Row ``--row`` of the ``--from-sweep`` results run again (``pendhil.sweep``)."""
    from ..errors import PendhilError

    if args.from_sweep is None or args.row is None:
        raise PendhilError("--from-sweep FILE and --row N go together")
    if args.scenario is not None:
        raise PendhilError("--from-sweep takes its scenario from the results file; "
                           "drop --scenario")
    from ..sweep.replay import replay_row

    if not (args.no_log and args.no_plot):
        _check_out_dir(out_dir)
    scenario, result, info = replay_row(args.from_sweep, args.row, out_dir=out_dir,
                                        record=not args.no_log, fmu=args.fmu)
    return scenario, [result], info


def figure_path(scenario_name: str, results: list[Any], out_dir: Path,
                when: float | None = None) -> Path:
    """Where the scenario's figure goes: next to its sessions, ``<stamp>-<scenario>.png``
    for several runs (the stamp of run 1's session), ``<session stem>.png`` for one run,
    ``<stamp>-<scenario>.png`` (the time now) when nothing was recorded. Never the name of
    an existing file: ``-1``, ``-2``… is appended as for sessions."""
    first = results[0]
    name = slug(scenario_name)
    if first.log_path is None:
        stem = f"{time.strftime('%Y%m%d-%H%M%S', time.localtime(when))}-{name}"
    elif len(results) == 1:
        stem = first.log_path.name.removesuffix(".mcap")
    else:
        m = re.match(r"\d{8}-\d{6}", first.log_path.name)
        stem = f"{m.group(0)}-{name}" if m else name
    return free_path(out_dir, stem, ".png")


def _figure(scenario: Any, results: list[Any], out_dir: Path) -> Path:
    from ..plots import plot_response

    first = results[0]
    events: list[tuple[float, str]] = []
    for spec in scenario.runs:  # every run's disturbances, each once
        for d in spec.disturbances:
            if all(abs(d.t - t) > 1e-9 for t, _ in events):
                events.append((d.t, f"{d.kind} pulse"))
    overlays = [(r.label, r.t, r.X, r.u) for r in results[1:]]
    title = scenario.name
    if len(results) > 1:
        title += f" ({len(results)} runs)"
    elif first.label and first.label != scenario.name:
        title += f": {first.label}"
    return plot_response(first.t, first.X, first.u,
                         figure_path(scenario.name, results, out_dir), title=title,
                         events=events, overlays=overlays or None,
                         u_limits=first.u_limit, label=first.label)


def _print_summary(scenario: Any, results: list[Any]) -> None:
    print(f"scenario {scenario.name}: {scenario.duration:g} s at ts = {scenario.ts:g} s, "
          f"{len(results)} run(s)")
    header = ["run", "status", *SUMMARY_KEYS]
    rows = [[r.label, r.status, *(_cell(r, k) for k in SUMMARY_KEYS)] for r in results]
    widths = [max(len(h), *(len(row[i]) for row in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    for row in rows:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)))
    print("units: theta rad, x m, settling s (band: the larger of 2 % of the peak and 6× "
          "the residual RMS; pendhil.metrics), overshoot fraction of the peak, u V, "
          "rms_du V per step, saturated s")
    for r in results:
        if r.message:
            print(f"{r.label}: {r.message}")
        if r.metrics.get("limit_cycle"):
            m = r.metrics
            print(f"{r.label}: limit cycle over the last 2 s: x ±{_fmt(m.get('x_amplitude'))} m, "
                  f"theta ±{_fmt(m.get('theta_amplitude'))} rad, "
                  f"period {_fmt(m.get('limit_cycle_period'))} s")
        if r.log_path is not None:
            print(f"log: {r.log_path}" + (f"  ({r.dropped} records dropped)" if r.dropped
                                          else ""))
