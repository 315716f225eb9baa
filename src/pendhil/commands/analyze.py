"""``pendhil analyze``: metrics of recorded sessions, side by side, and paper-style plots.

Examples::

    pendhil analyze logs/20261212-120000-paper-fig6.mcap
    pendhil analyze statepi.mcap --compare ackermann.mcap --plot compare.png
    pendhil analyze sim.mcap --compare hil.mcap --json

Every metric is defined in :mod:`pendhil.metrics` (response) and
:mod:`pendhil.log.analysis.summary` (session: timing, CAN, events). ``--json`` prints one document
keyed by session path.

A session that cannot be read (not MCAP, missing …) among several is reported with status
``unreadable`` and its reason under ``session.problems`` (in ``--json`` too); the others
are reported as usual, then one ``pendhil: error: cannot read FILE: REASON`` line per
unreadable file goes to stderr and the exit status is 2 (bad input). A single unreadable
file is the same error, without a report.

Options are checked before any file is read: ``--theta-fall`` must be a finite angle in
(0, π] rad, and ``--plot`` must name a ``.png``, ``.pdf`` or ``.svg`` file (written in that
format; a missing parent directory is created, as ``pendhil sim --out DIR`` does).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import PendhilError
from ..jsonout import dumps
from ..log import LogError, open_session
from ..log.analysis.summary import session_metrics, state_response
from ..log.mcap.reader import Session
from ..loop import THETA_FALL

#: (label, group, key, unit, scale): the rows of the summary table
ROWS: tuple[tuple[str, str, str, str, float], ...] = (
    ("status", "session", "status", "", 1.0),
    ("duration", "session", "duration", "s", 1.0),
    ("balanced", "response", "balanced", "", 1.0),
    ("fell at", "response", "fell_at", "s", 1.0),
    ("max |theta|", "response", "max_abs_theta", "mrad", 1e3),
    ("settling theta", "response", "settling_time", "s", 1.0),
    ("overshoot theta", "response", "overshoot", "% of peak theta", 100.0),
    ("settling x", "response", "settling_time_x", "s", 1.0),
    ("overshoot x", "response", "overshoot_x", "% of peak x", 100.0),
    ("max |x|", "response", "max_abs_x", "mm", 1e3),
    ("residual x", "response", "residual_x", "mm", 1e3),
    ("IAE theta", "response", "iae_theta", "mrad*s", 1e3),
    ("ISE theta", "response", "ise_theta", "mrad^2*s", 1e6),
    ("max |u|", "response", "max_abs_u", "V", 1.0),
    ("rms du (chatter)", "response", "rms_du", "mV/step", 1e3),
    ("control effort", "response", "control_effort", "V^2*s", 1.0),
    ("time saturated", "response", "time_saturated", "s", 1.0),
    ("time saturated (flag)", "response", "time_saturated_flag", "s", 1.0),
    ("lateness p99", "timing", "lateness.p99", "us", 1e6),
    ("lateness max", "timing", "lateness.max", "us", 1e6),
    ("latency p99", "timing", "latency.p99", "us", 1e6),
    ("overruns", "timing", "overruns", "", 1.0),
    ("CAN rx", "can", "rx", "", 1.0),
    ("CAN tx", "can", "tx", "", 1.0),
    ("events", "events", "count", "", 1.0),
    ("safety/warn events", "events", "safety", "", 1.0),
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="a session file (.mcap, or .mcap.part)")
    parser.add_argument("--compare", nargs="+", default=[], metavar="FILE2",
                        help="more sessions shown side by side (and overlaid in --plot)")
    parser.add_argument("--plot", default=None, metavar="OUT.png",
                        help="write a paper-style figure (states and u; disturbances "
                        "marked) in the format the suffix names: .png, .pdf or .svg; a "
                        "missing parent directory is created (as sim's --out DIR is)")
    parser.add_argument("--theta-fall", type=float, default=THETA_FALL, metavar="RAD",
                        help="|theta| above which the pendulum counts as fallen, in (0, pi] "
                        f"(default {THETA_FALL:g} rad, pendhil.loop.THETA_FALL)")
    parser.add_argument("--json", action="store_true", help="one JSON document on stdout")


def _get(doc: dict[str, Any], group: str, key: str) -> Any:
    v: Any = doc.get(group)
    for part in key.split("."):
        if not isinstance(v, dict):
            return None
        v = v.get(part)
    return v


def _cell(v: Any, scale: float) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "NO"
    if isinstance(v, list):
        return str(len(v))
    if isinstance(v, (int, float)):
        if isinstance(v, float) and math.isnan(v):
            return "-"
        x = v * scale
        return f"{x:.4g}" if isinstance(v, float) else str(int(x))
    return str(v)


def table(docs: dict[str, dict[str, Any]]) -> str:
    """The summary table: one column per session."""
    names = [Path(p).name for p in docs]
    w0 = max(len(f"{r[0]} [{r[3]}]") for r in ROWS) + 2
    widths = [max(12, len(n) + 2) for n in names]
    lines = ["".ljust(w0) + "".join(n.rjust(w) for n, w in zip(names, widths, strict=True))]
    for label, group, key, unit, scale in ROWS:
        head = f"{label} [{unit}]" if unit else label
        cells = [_cell(_get(d, group, key), scale).rjust(w)
                 for d, w in zip(docs.values(), widths, strict=True)]
        lines.append(head.ljust(w0) + "".join(cells))
    return "\n".join(lines)


def _num(v: Any, scale: float = 1.0, fmt: str = ".4g") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v * scale, fmt)


def segments_table(docs: dict[str, dict[str, Any]]) -> str:
    """Settling time, settling band and overshoot of θ and x for each segment (start, then
    each disturbance) of each session."""
    lines = ["", "per segment (from the start and from each disturbance): ts = settling time "
             "into ± band,", "os = overshoot past the final value in % of the peak "
             "deviation (definitions: pendhil.metrics)",
             f"{'session':<34} {'from [s]':>9} {'ts theta [s]':>13} {'band [mrad]':>12} "
             f"{'os theta [%]':>13} {'ts x [s]':>9} {'band [mm]':>10} {'os x [%]':>9}"]
    for p, d in docs.items():
        r = d.get("response")
        if not r:
            why = "(unreadable)" if d["session"].get("status") == "unreadable" else \
                "(no state)"
            lines.append(f"{Path(p).name:<34} {why:>9}")
            continue
        for seg in r["segments"]:
            th, x = seg["theta"], seg["x"]
            lines.append(
                f"{Path(p).name:<34} {_num(seg['start'], fmt='.3f'):>9} "
                f"{_num(th['settling_time']):>13} {_num(th.get('band'), 1e3, '.3g'):>12} "
                f"{_num(th['overshoot'], 100):>13} "
                f"{_num(x['settling_time']):>9} {_num(x.get('band'), 1e3, '.3g'):>10} "
                f"{_num(x['overshoot'], 100):>9}")
    return "\n".join(lines)


def run_label(s: Session) -> str:
    """'scenario / run' from the session's metadata (the file stem when it has neither)."""
    name = s.meta("scenario", "name") or s.scenario
    run = s.meta("scenario", "run")
    if name and run and run != name:
        return f"{name} / {run}"
    return str(name or s.path.name.removesuffix(".part").removesuffix(".mcap"))


def _plot(sessions: dict[str, Session], out: str) -> Path:
    from ..plots import plot_response

    paths = list(sessions)
    labels: list[str] = []
    for p in paths:  # scenario/run labels, made unique with the file's time stamp
        lab = run_label(sessions[p])
        if lab in labels or any(run_label(sessions[q]) == lab for q in paths if q != p):
            lab = f"{lab} ({Path(p).name[:15]})"
        labels.append(lab)
    main = state_response(sessions[paths[0]])
    overlays = []
    for p, lab in zip(paths[1:], labels[1:], strict=True):
        r = state_response(sessions[p])
        overlays.append((lab, r["t"], r["X"], r["u"]))
    events = [(t, "disturbance") for t in main["disturbance_times"]]
    events += [(e["t"], e["name"]) for e in sessions[paths[0]].events()
               if e["level"] in ("warning", "error", "fatal")]
    title = f"{labels[0]} ({main['source']})" if not overlays else \
        f"{len(paths)} sessions ({main['source']})"
    return plot_response(main["t"], main["X"], main["u"], out, title=title, events=events,
                         overlays=overlays or None, u_limits=main["u_limit"],
                         label=labels[0])


def _unreadable(exc: PendhilError) -> dict[str, Any]:
    return {"session": {"status": "unreadable", "complete": False, "problems": [str(exc)]},
            "response": None}


class AnalyzeOptionError(PendhilError):
    """An option of ``pendhil analyze`` has a value it cannot use."""


def check_options(args: argparse.Namespace) -> None:
    """Raise :class:`AnalyzeOptionError` naming the option for a value that cannot be used
    (before any file is read): ``--theta-fall`` finite in (0, π] rad, ``--plot`` a
    .png/.pdf/.svg name."""
    tf = args.theta_fall
    if not (math.isfinite(tf) and 0.0 < tf <= math.pi):
        raise AnalyzeOptionError(
            f"--theta-fall {tf:g}: the fall threshold |theta| must be a finite angle in "
            f"(0, pi] rad (default {THETA_FALL:g})")
    if args.plot is not None:
        from ..plots import FIGURE_FORMATS

        suffix = Path(args.plot).suffix.lower()
        if suffix not in FIGURE_FORMATS:
            got = f"'{suffix}' is not a figure type pendhil writes" if suffix else "no suffix"
            raise AnalyzeOptionError(f"--plot {args.plot}: {got} (use "
                                     f"{', '.join(FIGURE_FORMATS)}: written in that format)")


def run(args: argparse.Namespace) -> int:
    check_options(args)
    paths = [args.file, *args.compare]
    docs: dict[str, dict[str, Any]] = {}
    sessions: dict[str, Session] = {}
    errors: dict[str, str] = {}
    for p in paths:  # each on its own: one bad file does not hide the others' report
        try:
            s = open_session(p)
            docs[p] = session_metrics(s, theta_fall=args.theta_fall)
        except PendhilError as exc:
            if len(paths) == 1:
                raise LogError(f"cannot read {p}: {exc}") from exc
            docs[p] = _unreadable(exc)
            errors[p] = str(exc)
            continue
        sessions[p] = s
    if args.json:
        print(dumps(docs))
    else:
        print(table(docs))
        print(segments_table(docs))
        for p, d in docs.items():
            if p in errors:  # said once, as an error line, below
                continue
            for prob in d["session"]["problems"]:
                print(f"{Path(p).name}: {prob}", file=sys.stderr)
            ev = d.get("events") or {}
            for e in ev.get("safety", [])[:20]:
                print(f"{Path(p).name}: t={e['t']:.3f} s {e['level']} {e['name']}: "
                      f"{e['message']}")
    for p, reason in errors.items():  # bad input: the readable ones are reported above
        print(f"pendhil: error: cannot read {p}: {reason}", file=sys.stderr)
    if args.plot and sessions:  # after the report: nothing is lost if the plot fails
        try:
            plot_path = _plot(sessions, args.plot)
        except LogError as exc:
            raise LogError(f"cannot plot {args.plot}: {exc}") from exc
        print(f"plot: {plot_path}", file=sys.stderr if args.json else sys.stdout)
    if errors:
        return 2
    # a damaged file (chunks whose CRC fails) was measured from what is intact: a failed
    # check, as `pendhil log info` says it
    return 1 if any(s.damaged for s in sessions.values()) else 0
