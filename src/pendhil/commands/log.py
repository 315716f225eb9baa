"""``pendhil log``: the session files — list, info, recover.

Examples::

    pendhil log list                      # sessions in ./logs: scenario, duration, status,
                                          # outcome (balanced / fell)
    pendhil log list runs/ --json         # another directory (also --dir runs/)
    pendhil log info logs/20261212-120000-paper-fig6.mcap
    pendhil log recover logs/20261212-120000-paper-fig6.mcap.part   # after a crash
    pendhil log export FILE --format candump        # the bus for CAN tools (also asc, blf,
                                                    # csv, trc, mf4)
    pendhil log export FILE --format parquet --topic /plant/state   # a topic as a table
    pendhil log export FILE --format parquet --topic session        # one row per tick
    pendhil log export FILE --format csv --topic all --out DIR/     # every numeric topic
    pendhil log export FILE --format ros2           # a ROS 2 bag directory (ros2 bag)
    pendhil log export FILE --format foxglove       # the session's Foxglove layout

``pendhil log`` alone is ``pendhil log list`` (as ``pendhil fmu`` alone is ``fmu path``).

A damaged file (a chunk whose CRC does not match or that does not decompress, a data
section CRC that does not match) shows as ``damaged`` in ``log list``; ``log info`` names
the damaged chunks and the messages lost and exits 1; ``log recover`` copies every intact
chunk into ``NAME-recovered.mcap``.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import Any

from ..jsonout import dumps
from ..log import LogError, open_session, recover
from ..log.export.canfiles import (
    CAN_FORMATS,
    TABLE_FORMATS,
    default_path,
    export_can,
    export_table,
    numeric_topics,
)
from ..log.export.canfiles import written as export_written
from ..log.export.layout import layout_text, session_layout
from ..log.export.ros2 import export_ros2
from ..log.mcap.reader import Session
from ..log.record.livelock import is_live
from ..log.topics import topic_name


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="log_command", metavar="ACTION")
    # no action = `list` (as `pendhil fmu` alone is `fmu path`)
    parser.set_defaults(log_command="list", dir="logs", json=False)
    p = sub.add_parser("list", help="sessions in a directory (default ./logs); "
                       "'incomplete' = did not close cleanly (a .part or a cut .mcap)")
    p.add_argument("dir_arg", nargs="?", default=None, metavar="DIR",
                   help="directory to list (default logs; the same as --dir)")
    p.add_argument("--dir", default="logs", help="directory to list (default logs)")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")
    p = sub.add_parser("info", help="topics, metadata, attachments of one session")
    p.add_argument("file", help="a .mcap (or .mcap.part) session file")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")
    p = sub.add_parser("recover", help="rebuild a readable .mcap from a .part (or cut file); "
                       "a session still being recorded (its writer holds the .part's lock) "
                       "is refused")
    p.add_argument("file", help="the .mcap.part (or truncated .mcap) file")
    p.add_argument("--out", default=None, help="output path (default: NAME.mcap next to it)")
    p.add_argument("--delete", action="store_true",
                   help="delete the .part once the recovered file verified")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")
    p = sub.add_parser("export", help="the CAN frames for CAN tools (candump, asc, blf, csv, "
                       "trc, mf4) "
                       "or numeric topics as tables (parquet, csv with --topic)")
    p.add_argument("file", help="a .mcap (or .mcap.part) session file")
    p.add_argument("--format", required=True,
                   choices=sorted(set(CAN_FORMATS) | set(TABLE_FORMATS)
                                  | {"ros2", "foxglove"}),
                   help="candump|asc|blf|csv|trc|mf4: /can/frames through python-can's "
                   "writers (mf4 needs asammdf); "
                   "parquet|csv with --topic: a topic's fields as columns, t in s; "
                   "ros2: the session as a ROS 2 bag (MCAP profile ros2) for rosbags; "
                   "foxglove: the session's Foxglove/Lichtblick layout (its u limit, "
                   "stroke and disturbances)")
    p.add_argument("--topic", action="append", default=None,
                   help="a numeric topic (/plant/state or plant), /events, 'session' (one "
                   "row per control tick, keyed by cycle), repeatable, or 'all' (every "
                   "numeric topic; parquet's default)")
    p.add_argument("--out", default=None,
                   help="output file, or a directory (an existing one, or a path ending in "
                   "'/', or whenever several topics are written): the default name "
                   "inside it; default beside the session, named after it")
    p.add_argument("--channel", type=_channel, default=None,
                   help="CAN channel written into the frames: a number or an interface "
                   "name (default: the session's bus channel, e.g. vcan0; candump writes "
                   "the name, asc/blf/trc its number)")
    p.add_argument("--json", action="store_true", help="one JSON document on stdout")


def _channel(text: str) -> int | str:
    """--channel: a number, or an interface name such as vcan0."""
    return int(text) if text.isdigit() else text


def outcome(s: Session) -> str:
    """'balanced', 'fell', 'not balanced', 'error' or '-' from the session's end record.

    The co-simulation writes the run's status in ``end.counts.status`` ("ok" = did not
    fall → balanced, "fell", "error"); a HIL session writes ``end.counts.balanced``.
    """
    end = s.end
    counts = end.get("counts") if isinstance(end, dict) else None
    if not isinstance(counts, dict):
        return "-"
    st = counts.get("status")
    if st in ("fell", "error"):
        return str(st)
    if st == "ok":
        return "balanced"
    if isinstance(counts.get("balanced"), bool):
        return "balanced" if counts["balanced"] else "not balanced"
    return "-"


def _summary(s: Session) -> dict[str, Any]:
    return {"path": str(s.path), "scenario": s.scenario, "status": s.status,
            "outcome": outcome(s), "damaged": s.damaged,
            "messages_lost": sum(sum(d["lost"].values()) for d in s.damage),
            "complete": s.complete, "duration": s.duration, "messages": s.message_count,
            "start_utc": s.metadata.get("session", {}).get("start_utc", ""),
            "size_bytes": s.path.stat().st_size,
            "recording": s.path.name.endswith(".part") and is_live(s.path)}


def _list(args: argparse.Namespace) -> int:
    d = Path(getattr(args, "dir_arg", None) or args.dir)
    if not d.is_dir():
        raise LogError(f"no such directory: {d}")
    files = sorted(list(d.glob("*.mcap")) + list(d.glob("*.mcap.part")))
    rows: list[dict[str, Any]] = []
    for f in files:
        try:
            rows.append(_summary(open_session(f)))
        except LogError as exc:
            rows.append({"path": str(f), "scenario": "", "status": "unreadable",
                         "outcome": "-", "complete": False, "duration": None, "messages": 0,
                         "error": str(exc)})
    cut = [r for r in rows if r["status"] != "unreadable" and not r["complete"]
           and not r.get("recording")]
    if args.json:
        print(dumps({"dir": str(d), "sessions": rows, "incomplete": len(cut),
                     "damaged": sum(1 for r in rows if r.get("damaged"))}))
        return 0
    if not rows:
        print(f"no sessions in {d}")
        return 0
    w = max(len(Path(r["path"]).name) for r in rows)
    shown = [_status_cell(r) for r in rows]
    ws = max(8, *(len(r["scenario"]) for r in rows))
    wst = max(6, *(len(c) for c in shown))
    wo = max(7, *(len(r["outcome"]) for r in rows))
    print(f"{'file':<{w}}  {'scenario':<{ws}}  {'duration':>9}  {'status':<{wst}}  "
          f"{'outcome':<{wo}}  messages")
    for r, st in zip(rows, shown, strict=True):
        dur = f"{r['duration']:.2f} s" if r.get("duration") is not None else "-"
        print(f"{Path(r['path']).name:<{w}}  {r['scenario']:<{ws}}  {dur:>9}  "
              f"{st:<{wst}}  {r['outcome']:<{wo}}  {r['messages']}")
    if cut:
        print(f"{len(cut)} incomplete session(s) (did not close cleanly: a .part left by a "
              "crash or a cut .mcap, read from their data): `pendhil log recover FILE` "
              "rebuilds a complete file", file=sys.stderr)
    damaged = sum(1 for r in rows if r.get("damaged"))
    if damaged:
        print(f"{damaged} damaged session(s) (chunks whose CRC does not match: "
              "`pendhil log info FILE` names them, `pendhil log recover FILE` copies the "
              "intact ones)", file=sys.stderr)
    unreadable = sum(1 for r in rows if r["status"] == "unreadable")
    if unreadable:
        print(f"{unreadable} unreadable file(s): not MCAP or damaged beyond reading",
              file=sys.stderr)
    return 0


def _status_cell(r: dict[str, Any]) -> str:
    """The status column: "incomplete" exactly for the readable files that did not close
    cleanly (no MCAP summary: what `log recover` rebuilds), with the end record's status in
    parentheses when the cut came after it; otherwise the end record's status ("no end
    record" for a complete file without one). So the footer's count of incomplete
    sessions is the number of rows that say "incomplete"."""
    st = str(r["status"])
    if st == "unreadable":
        return st
    if r.get("recording"):  # its writer holds the lock (pendhil.log.record.livelock)
        return "recording"
    if r.get("damaged"):
        return f"damaged ({st}, {r['messages_lost']} lost)"
    if r["complete"]:
        return "no end record" if st == "incomplete" else st
    return st if st == "incomplete" else f"incomplete ({st})"


def _info(args: argparse.Namespace) -> int:
    s = open_session(args.file)
    doc = _summary(s)
    doc["topics"] = {n: {"schema": i.schema_name, "encoding": i.message_encoding,
                         "count": i.count} for n, i in s.topics.items()}
    doc["metadata"] = s.metadata
    doc["attachments"] = {n: {"media_type": s.attachment_media.get(n, ""), "bytes": len(b)}
                          for n, b in s.attachments.items()}
    doc["problems"] = s.problems
    doc["damage"] = s.damage
    failed = 1 if s.damaged else 0  # a failed check: part of the file is unreadable
    if args.json:
        print(dumps(doc))
        return failed
    print(f"{s.path}")
    print(f"  scenario {doc['scenario'] or '-'}, status {doc['status']}, "
          f"{doc['duration']:.3f} s, {doc['messages']} messages, {doc['size_bytes']} bytes")
    for p in s.problems:
        print(f"  problem: {p}")
    for d in s.damage:
        lost = ", ".join(f"{n} {k}" for k, n in d["lost"].items()) or "number unknown"
        print(f"  damaged: chunk at byte {d['offset']}, t = {d['t0']:.3f}…{d['t1']:.3f} s: "
              f"{d['why']}; lost {lost}")
    if s.damaged:
        print(f"  DAMAGED: {len(s.damage)} chunk(s) unreadable, {doc['messages_lost']} "
              f"messages lost; `pendhil log recover {s.path}` copies the intact ones")
    print("  topics:")
    for n, i in doc["topics"].items():
        print(f"    {n:<18} {i['count']:>8}  {i['schema']} ({i['encoding']})")
    print("  metadata:")
    for name, rec in s.metadata.items():
        print(f"    [{name}]")
        for k, v in rec.items():  # the whole value (full-precision gains), wrapped
            head = f"      {k} = "
            lines = textwrap.wrap(v, width=max(40, 100 - len(head)), break_on_hyphens=False,
                                  break_long_words=True) or [""]
            print(head + lines[0])
            for line in lines[1:]:
                print(" " * len(head) + line)
    if s.attachments:
        print("  attachments:")
        for n, a in doc["attachments"].items():
            print(f"    {n} ({a['media_type']}, {a['bytes']} bytes)")
    return failed


def _recover(args: argparse.Namespace) -> int:
    out, sr = recover(args.file, args.out, keep=not args.delete)
    s = open_session(out)
    doc = {"input": args.file, "output": str(out), "messages": s.message_count,
           "duration": s.duration, "cut": sr.problems, "input_deleted": args.delete}
    if args.json:
        print(dumps(doc))
    else:
        print(f"recovered {s.message_count} messages ({s.duration:.3f} s) into {out}")
        for p in sr.problems:
            print(f"  input: {p}")
    return 0


def _out_path(out: str | None, default: Path, *, directory: bool = False) -> Path:
    """Where one export goes: ``default`` (beside the session) without ``--out``; inside
    ``--out`` under the default name when it is a directory (it exists as one, ends in a
    path separator, or ``directory``: several files are written); else ``--out`` itself."""
    if out is None:
        return default
    p = Path(out)
    if directory or p.is_dir() or out.endswith(("/", "\\")):
        p.mkdir(parents=True, exist_ok=True)
        return p / default.name
    return p


def _export(args: argparse.Namespace) -> int:
    s = open_session(args.file)
    written: list[dict[str, Any]] = []
    topics = args.topic
    stem = s.path.name.removesuffix(".part").removesuffix(".mcap")
    if topics is None and args.format == "parquet":
        topics = ["all"]
    if args.format == "ros2":
        out = _out_path(args.out, s.path.with_name(stem + ".ros2"))
        n = export_ros2(s, out)
        written.append({"topic": "*", "path": str(out), "rows": n})
    elif args.format == "foxglove":
        out = _out_path(args.out, s.path.with_name(stem + ".foxglove-layout.json"))
        with export_written(out):
            out.write_text(layout_text(session_layout(s)), encoding="utf-8")
        written.append({"topic": "layout", "path": str(out), "rows": 1})
    elif topics is None:
        out = _out_path(args.out, default_path(s, args.format))
        n = export_can(s, out, args.format, args.channel)
        written.append({"topic": "/can/frames", "path": str(out), "rows": n})
    else:
        names = numeric_topics(s) if "all" in topics else \
            [topic_name(t) for t in topics]
        for name in names:
            out = _out_path(args.out, default_path(s, args.format, name),
                            directory=len(names) > 1)
            n = export_table(s, name, out, args.format)
            written.append({"topic": name, "path": str(out), "rows": n})
    if args.json:
        print(dumps({"input": args.file, "format": args.format, "written": written}))
    else:
        for w in written:
            print(f"{w['topic']}: {w['rows']} rows → {w['path']}")
    return 1 if s.damaged else 0


def run(args: argparse.Namespace) -> int:
    if args.log_command == "list":
        return _list(args)
    if args.log_command == "info":
        return _info(args)
    if args.log_command == "export":
        return _export(args)
    return _recover(args)
