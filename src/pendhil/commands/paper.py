"""``pendhil paper --out DIR``: every number and figure of the paper, recomputed.

Writes DIR/report.md (tables: printed, recomputed, verdict, reason), DIR/report.json
(the same rows and the Ackermann/state-PI comparison) and the PNGs of Figs 1, 2, 6, 7, 8
on the linear model. With ``--json`` the report document is also printed on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import PendhilError
from ..paper import write_report


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", type=Path, default=Path("out/paper"), metavar="DIR",
                        help="output directory (created; default out/paper)")
    parser.add_argument("--json", action="store_true",
                        help="print report.json's document on stdout")


def run(args: argparse.Namespace) -> int:
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise PendhilError(f"--out {out} exists and is not a directory")
    try:
        rep = write_report(out)
    except OSError as exc:
        raise PendhilError(f"cannot write the report to {out}: {exc}") from None
    if args.json:
        print(json.dumps(json.loads((out / "report.json").read_text(encoding="utf-8")),
                         indent=2))
    else:
        counts: dict[str, int] = {}
        for r in rep.rows:
            counts[r.verdict] = counts.get(r.verdict, 0) + 1
        print(f"{len(rep.rows)} printed quantities: "
              + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), file=sys.stderr)
        print(f"wrote {out / 'report.md'}, {out / 'report.json'} and "
              f"{len(rep.figures)} figures", file=sys.stderr)
    return 0
