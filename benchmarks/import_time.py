"""Median import time of ``pendhil.design`` + ``pendhil.control`` (fresh interpreters).

Each run starts ``python -X importtime -c "import pendhil.design, pendhil.control"`` and
adds the two cumulative figures (µs; everything they pull in: numpy, scipy.linalg …);
also reports whether scipy.signal / scipy.optimize were imported. ``--src DIR`` imports
pendhil from another source tree (e.g. an older commit exported with ``git archive``)
instead of the installed one.

    .venv/bin/python benchmarks/import_time.py [--runs 7] [--src DIR] [--json]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys

_CODE = """
import sys
src = {src!r}
if src:
    sys.meta_path[:] = [f for f in sys.meta_path if 'editable' not in repr(f).lower()
                        and 'skbc' not in repr(f).lower()]
    sys.path.insert(0, src)
import pendhil.design, pendhil.control
assert not src or pendhil.__file__.startswith(src), pendhil.__file__
print(int('scipy.signal' in sys.modules), int('scipy.optimize' in sys.modules))
"""


def one_run(src: str) -> tuple[int, bool, bool]:
    """(µs of pendhil.design + pendhil.control, scipy.signal imported, scipy.optimize)."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-c", _CODE.format(src=src)],
                          capture_output=True, text=True, check=True)
    total = 0
    for line in proc.stderr.splitlines():
        m = re.match(r"import time:\s*\d+\s*\|\s*(\d+)\s*\|\s?(\S+)$", line)
        if m and m.group(2) in ("pendhil.design", "pendhil.control"):
            total += int(m.group(1))
    sig, opt = proc.stdout.split()
    return total, sig == "1", opt == "1"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--src", default="", help="import pendhil from this source directory")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    runs = [one_run(args.src) for _ in range(args.runs)]
    doc = {"median_us": statistics.median(r[0] for r in runs),
           "min_us": min(r[0] for r in runs), "runs": args.runs,
           "scipy_signal_imported": runs[0][1], "scipy_optimize_imported": runs[0][2],
           "src": args.src or "installed"}
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(f"import pendhil.design, pendhil.control: median {doc['median_us'] / 1e3:.0f} ms "
              f"(min {doc['min_us'] / 1e3:.0f} ms, {args.runs} runs); scipy.signal imported: "
              f"{doc['scipy_signal_imported']}, scipy.optimize: {doc['scipy_optimize_imported']}")


if __name__ == "__main__":
    main()
