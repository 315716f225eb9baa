"""Median import time of ``pendhil.design`` + ``pendhil.control`` (fresh interpreters).

Each run starts ``python -X importtime -c "import pendhil.design, pendhil.control"`` and
adds the two cumulative figures (µs; everything they pull in: numpy, scipy.linalg …);
also reports whether scipy.signal / scipy.optimize were imported. ``--src DIR`` imports
pendhil from another source tree (e.g. an older commit exported with ``git archive``)
instead of the installed one.

    .venv/bin/python benchmarks/import_time.py [--runs 7] [--src DIR] [--json]

``--sim``: instead, the start-up of ``pendhil sim --no-log --no-plot`` against the floor
``python -c "import numpy"`` (issue 19: within 4×), each under ``-X importtime`` in
``--runs`` fresh processes, interleaved: the median wall and CPU (user+system) time of
each, their ratios, and the median import time (µs, cumulative, as ``-X importtime``
counts it: its own overhead included) of every top-level package the sim imports,
largest first — which imports the start-up spends its time on. The installed pendhil
(``PYTHONPATH`` decides which source tree), or with ``--src DIR`` the one of that source
directory (``pendhil.cli`` imported from it by ``python -c``, the editable install's import
hook removed).

    .venv/bin/python benchmarks/import_time.py --sim [--runs 7] [--top 12] [--json] [--src DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import time

from _tree import LAUNCH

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


def _timed(cmd: list[str]) -> tuple[float, float, str]:
    """(wall s, user+sys CPU s, stderr) of one run of ``cmd``, which must exit 0."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), \
        proc.stderr


def _top_level(stderr: str) -> dict[str, int]:
    """µs per top-level package, each import counted once: for a package that pendhil
    (or the interpreter's start) imports, the cumulative time of those imports
    (everything it pulls in, e.g. numpy.testing under scipy); for ``pendhil``, the self
    time of its own modules."""
    lines = []
    for line in stderr.splitlines():
        m = re.match(r"import time:\s*(\d+)\s*\|\s*(\d+)\s*\|( *)(\S+)$", line)
        if m:
            lines.append((int(m.group(1)), int(m.group(2)), len(m.group(3)),
                          m.group(4).split(".")[0]))
    out: dict[str, int] = {}
    stack: list[tuple[int, str]] = []  # the parents: a child is printed before them
    for own, cum, depth, pkg in reversed(lines):
        while stack and stack[-1][0] >= depth:
            stack.pop()
        parent = stack[-1][1] if stack else None
        stack.append((depth, pkg))
        if pkg == "pendhil":
            out[pkg] = out.get(pkg, 0) + own
        elif parent in (None, "pendhil"):
            out[pkg] = out.get(pkg, 0) + cum
    return out




def _pyc_present(src: str) -> bool:
    """Whether pendhil's ``cli.py`` (of ``src``, else of the package found) has its bytecode
    cached: a process that may not write bytecode (PYTHONDONTWRITEBYTECODE) still reads
    it, else it compiles every module on every start."""
    import importlib.util
    from pathlib import Path

    if src:
        cli = Path(src) / "pendhil" / "cli.py"
    else:
        spec = importlib.util.find_spec("pendhil")
        if spec is None or spec.origin is None:
            return False
        cli = Path(spec.origin).with_name("cli.py")
    return Path(importlib.util.cache_from_source(str(cli))).is_file()


def sim_startup(runs: int, top: int, src: str = "") -> dict[str, object]:
    """See ``--sim`` in the module doc."""
    start = (["-c", LAUNCH.format(src=os.path.abspath(src))] if src
             else ["-m", "pendhil"])
    cmds = {"floor": [sys.executable, "-X", "importtime", "-c", "import numpy"],
            "sim": [sys.executable, "-X", "importtime", *start, "sim", "--no-log",
                    "--no-plot"]}
    _timed(cmds["sim"])  # the bytecode and page caches, the wire snapshot, the FMU build
    load0 = os.getloadavg()[0]
    got: dict[str, list[tuple[float, float, dict[str, int]]]] = {k: [] for k in cmds}
    for _ in range(runs):
        for k, cmd in cmds.items():
            wall, cpu, err = _timed(cmd)
            got[k].append((wall, cpu, _top_level(err)))
    doc: dict[str, object] = {"runs": runs, "load_1min_before": load0,
                              "load_1min_after": os.getloadavg()[0], "src": src or "installed",
                              "bytecode_written": not sys.flags.dont_write_bytecode,
                              "pyc_present": _pyc_present(src)}
    for k, v in got.items():
        doc[f"{k}_wall_s"] = statistics.median(w for w, _, _ in v)
        doc[f"{k}_cpu_s"] = statistics.median(c for _, c, _ in v)
    doc["ratio_wall"] = float(doc["sim_wall_s"]) / float(doc["floor_wall_s"])  # type: ignore[arg-type]
    doc["ratio_cpu"] = float(doc["sim_cpu_s"]) / float(doc["floor_cpu_s"])  # type: ignore[arg-type]
    pkgs = {p for _, _, t in got["sim"] for p in t}
    imports = {p: statistics.median(t.get(p, 0) for _, _, t in got["sim"]) for p in pkgs}
    doc["imports_us"] = dict(sorted(imports.items(), key=lambda kv: -kv[1])[:top])
    return doc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--src", default="", help="import pendhil from this source directory")
    ap.add_argument("--sim", action="store_true",
                    help="the start-up of `pendhil sim --no-log --no-plot` vs import numpy")
    ap.add_argument("--top", type=int, default=12)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.sim:
        doc = sim_startup(args.runs, args.top, args.src)
        if args.json:
            print(json.dumps(doc, indent=2))
            return
        print(f"pendhil sim --no-log --no-plot: wall {doc['sim_wall_s']:.3f} s, cpu "
              f"{doc['sim_cpu_s']:.3f} s; import numpy: wall {doc['floor_wall_s']:.3f} s, "
              f"cpu {doc['floor_cpu_s']:.3f} s; ratio wall {doc['ratio_wall']:.2f}, cpu "
              f"{doc['ratio_cpu']:.2f} (medians of {args.runs}, -X importtime on; load "
              f"{doc['load_1min_before']:.2f} -> {doc['load_1min_after']:.2f}; "
              f"{doc['src']}; bytecode {'written' if doc['bytecode_written'] else 'not written'}, "
              f"{'present' if doc['pyc_present'] else 'absent'})")
        for pkg, us in doc["imports_us"].items():  # type: ignore[attr-defined]
            print(f"  {pkg:24s} {us / 1e3:8.1f} ms")
        return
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
