"""Resident memory of long sessions: lock-step HIL and co-simulation, faster than real time.

A child runs the real command (``pendhil hil --lockstep`` or ``pendhil sim`` of the
default scenario lengthened to the longest mark), with ``ControlLoop.tick`` wrapped so
that at each mark of *session* time (default 1, 5 and 20 min) the child writes its
resident set size (``VmRSS``) and its children's (the MCAP writer process when logging)
to a file. The parent also reports the child's peak RSS (``ru_maxrss``, which includes
the metrics computed at the end).

    python benchmarks/long_session.py [--minutes 1,5,20] [--mode sim|hil|both]
                                      [--log no|yes|both] [--json]

Memory is flat when the RSS at 20 min is about the RSS at 5 min. Lock-step runs at a few
thousand cycles per second here: the 20-minute marks take a while.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

#: the child: sample the RSS at each session-time mark, then run the CLI
CHILD = """
import os, sys
marks = [float(v) for v in sys.argv[2].split(",")]
out = open(sys.argv[1], "w", buffering=1)
def rss_kib(pid):
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0
def children(pid):
    try:
        return [int(p) for p in open(f"/proc/{pid}/task/{pid}/children").read().split()]
    except OSError:
        return []
import time
from pendhil.loop import ControlLoop
orig = ControlLoop.tick
nxt = [marks.pop(0)]
t0 = time.perf_counter()
def tick(self, t, truth=None):
    if t >= nxt[0]:
        me = os.getpid()
        kids = sum(rss_kib(c) for c in children(me))
        out.write(f"{t} {rss_kib(me)} {kids} {time.perf_counter() - t0}\\n")
        nxt[0] = marks.pop(0) if marks else float("inf")
    return orig(self, t, truth)
ControlLoop.tick = tick
from pendhil import cli
sys.exit(cli.main(sys.argv[3:]))
"""

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the default scenario made long: tests/helpers
from helpers.scenarios import long_scenario  # noqa: E402


def command(mode: str, scenario: Path, out: Path, log: bool, duration: float) -> list[str]:
    """The pendhil command line of one long session."""
    tail = ["--out", str(out)] if log else ["--no-log"]
    if mode == "sim":
        return ["sim", "--scenario", str(scenario), "--no-plot", "--json", *tail]
    return ["hil", "--lockstep", "--scenario", str(scenario), "--duration",
            f"{duration!r}", "--json", *tail]


def measure(mode: str, log: bool, minutes: list[float]) -> dict[str, Any]:
    """RSS (MiB) of one session at each mark, its peak, and the wall time."""
    marks = [60.0 * m for m in minutes]
    end = marks[-1] + 1.0  # a second past the last mark
    with tempfile.TemporaryDirectory(prefix="pendhil-long-") as tmp:
        where = Path(tmp)
        scenario = long_scenario(where, end)
        samples = where / "rss.txt"
        argv = [sys.executable, "-c", CHILD, str(samples), ",".join(map(str, marks)),
                *command(mode, scenario, where / "logs", log, end)]
        t0 = time.perf_counter()
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        _, _, usage = os.wait4(proc.pid, 0)
        wall = time.perf_counter() - t0
        out, err = proc.communicate()
        rows = [ln.split() for ln in samples.read_text().splitlines()]
    result: dict[str, Any] = {
        "mode": mode, "log": log, "wall_s": round(wall, 1),
        "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
        "at": [{"session_min": round(float(t) / 60, 3),
                "rss_mib": round(int(r) / 1024, 1),
                "writer_rss_mib": round(int(k) / 1024, 1),
                "wall_s": round(float(w), 1)} for t, r, k, w in rows]}
    try:
        doc = json.loads(out.decode())
        m = doc["metrics"] if "metrics" in doc else doc["runs"][0]["metrics"]
        result["samples"] = m.get("samples")
        result["balanced"] = m.get("balanced")
    except (ValueError, KeyError, IndexError, TypeError):
        result["stderr"] = err.decode()[-2000:]
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", default="1,5,20",
                    help="session-time marks in minutes, comma-separated (default 1,5,20)")
    ap.add_argument("--mode", choices=("sim", "hil", "both"), default="both")
    ap.add_argument("--log", choices=("no", "yes", "both"), default="both",
                    help="--no-log sessions, recorded ones, or both")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    minutes = sorted(float(v) for v in args.minutes.split(","))
    modes = ("sim", "hil") if args.mode == "both" else (args.mode,)
    logs = {"no": (False,), "yes": (True,), "both": (False, True)}[args.log]
    results = [measure(mode, log, minutes) for mode in modes for log in logs]
    if args.json:
        print(json.dumps({"minutes": minutes, "runs": results}, indent=1))
        return 0
    for r in results:
        at = ", ".join(f"{a['session_min']:g} min {a['rss_mib']:.0f} MiB"
                       + (f" (+writer {a['writer_rss_mib']:.0f})" if r["log"] else "")
                       for a in r["at"])
        print(f"{r['mode']:3} {'log   ' if r['log'] else 'no-log'}: {at}; "
              f"peak {r['peak_rss_mib']:.0f} MiB, {r['wall_s']:.0f} s wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())
