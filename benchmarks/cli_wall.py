"""Wall time of the main job, ``pendhil sim``, as a user starts it from a shell.

One run measures, interleaved so that a change of machine load hits every command alike,
the median wall time over ``--repeats`` fresh processes of:

(floor)  ``python -c "import numpy"``: the interpreter's start-up with numpy, below which
         no Python command line can go;
(bare)   ``pendhil sim --no-log --no-plot``: the co-simulation of the ``default`` scenario;
(full)   ``pendhil sim``: the same with its MCAP session and its figure (into a temporary
         directory), the README's main job.

Also the user+system CPU time of each (``resource.getrusage`` of the children), which a
loaded machine inflates less than the wall time, and the ratios bare ÷ floor and
full ÷ floor of both medians (issue 19's start-up target: bare within 4× of the floor).
``--json`` prints one document.

``--compare DIR``: also (before) the bare run of the pendhil in the source tree DIR (e.g. an
older commit exported with ``git archive``), interleaved with the others; then the bare
runs of both trees start alike, ``python -c`` importing ``pendhil.cli`` from its src/ with
the editable install's import hook removed (instead of the console script).

    .venv/bin/python benchmarks/cli_wall.py [--repeats 5] [--scenario default] [--json]
                                            [--compare DIR]
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _tree import LAUNCH


def _pendhil() -> list[str]:
    exe = Path(sys.executable).with_name("pendhil")
    return [str(exe)] if exe.is_file() else [sys.executable, "-m", "pendhil"]




def _from_tree(src: Path) -> list[str]:
    """The command line of ``pendhil`` imported from the source tree ``src`` (its src/)."""
    return [sys.executable, "-c", LAUNCH.format(src=str(src.resolve() / "src"))]


def _pyc_present(tree: Path) -> bool:
    """Whether the tree's ``pendhil/cli.py`` has its bytecode cached (where a process that
    may not write bytecode, PYTHONDONTWRITEBYTECODE, still reads it)."""
    return Path(importlib.util.cache_from_source(str(tree / "src" / "pendhil" / "cli.py"))
                ).is_file()


def _time(cmd: list[str]) -> tuple[float, float]:
    """(wall s, user+sys CPU s) of one run of cmd, which must exit 0."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--scenario", default="default")
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--compare", type=Path, metavar="DIR",
                    help="also the bare run of the pendhil source tree DIR (before)")
    args = ap.parse_args()
    out = tempfile.mkdtemp(prefix="pendhil-cli-wall-")
    me = _from_tree(Path(__file__).resolve().parents[1]) if args.compare else _pendhil()
    bare = ["sim", "--scenario", args.scenario, "--no-log", "--no-plot"]
    cmds = {
        "floor": [sys.executable, "-c", "import numpy"],
        **({"before": [*_from_tree(args.compare), *bare]} if args.compare else {}),
        "bare": [*me, *bare],
        "full": [*me, "sim", "--scenario", args.scenario, "--out", out],
    }
    load0 = os.getloadavg()[0]
    try:
        for cmd in cmds.values():  # the page cache, Python's bytecode cache, each tree's
            _time(cmd)             # FMUs and designs
        samples: dict[str, list[tuple[float, float]]] = {k: [] for k in cmds}
        for _ in range(args.repeats):
            for name, cmd in cmds.items():
                samples[name].append(_time(cmd))
    finally:
        shutil.rmtree(out, ignore_errors=True)
    doc = {
        "repeats": args.repeats,
        "scenario": args.scenario,
        "cores": os.cpu_count(),
        "load_1min": load0,
        **{f"{k}_wall_s": statistics.median(w for w, _ in v) for k, v in samples.items()},
        **{f"{k}_cpu_s": statistics.median(c for _, c in v) for k, v in samples.items()},
    }
    doc["bytecode_written"] = not sys.flags.dont_write_bytecode
    doc["pyc_present"] = _pyc_present(Path(__file__).resolve().parents[1])
    if args.compare:
        doc["before_tree"] = str(args.compare)
    for k in [k for k in cmds if k != "floor"]:
        for what in ("wall", "cpu"):
            doc[f"{k}_over_floor_{what}"] = doc[f"{k}_{what}_s"] / doc[f"floor_{what}_s"]
    doc["load_1min_after"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(doc, indent=2))
        return
    for k in cmds:
        ratio = "" if k == "floor" else (f"  (× floor: wall {doc[f'{k}_over_floor_wall']:.2f}, "
                                         f"cpu {doc[f'{k}_over_floor_cpu']:.2f})")
        print(f"{k:6s} wall {doc[f'{k}_wall_s']:.3f} s  cpu {doc[f'{k}_cpu_s']:.3f} s{ratio}")
    print(f"(median of {args.repeats}; load {doc['load_1min']:.2f} -> "
          f"{doc['load_1min_after']:.2f} on {doc['cores']} cores; bytecode "
          f"{'written' if doc['bytecode_written'] else 'not written (PYTHONDONTWRITEBYTECODE)'}"
          f", {'present' if doc['pyc_present'] else 'absent'})")


if __name__ == "__main__":
    main()
