"""Trips per 100 s of real-time HIL, the rig in-process or in its own process
(``benchmarks/hil_timing.py --trips``; see its doc). Not a test: prints figures."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers.remote_bus import remote_server  # noqa: E402

#: each session runs this long (s; after a trip it runs on in the safe state, so the
#: time to the trip counts as operation, the rest does not)
SESSION = 10.0


def _start_rig(prof: Path, scenario: str, tmp: Path) -> subprocess.Popen[str]:
    rig = subprocess.Popen([sys.executable, "-m", "pendhil", "rig", "--profile", str(prof),
                            "--scenario", scenario, "--no-log", "--json"],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           env={**os.environ, "PYTHONUNBUFFERED": "1"})
    assert rig.stderr is not None
    while True:
        line = rig.stderr.readline()
        if not line:
            raise RuntimeError(f"pendhil rig ended: {rig.wait()}")
        if line.startswith("rig: ready"):
            return rig


def trips_main(args: argparse.Namespace) -> int:
    from pendhil import jsonout
    from pendhil.can.secoc import published_key_file
    from pendhil.hil.runner import RunnerTiming
    from pendhil.hil.session import SessionConfig, run_session

    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
            for _ in range(args.busy)]
    sessions: list[dict[str, Any]] = []
    rig_late: list[dict[str, Any]] = []
    load = [os.getloadavg()[0]]
    total = 0.0
    with tempfile.TemporaryDirectory() as tmpd, ExitStack() as servers:
        tmp = Path(tmpd)
        scenario = args.scenario
        if scenario is None:
            from hil_timing import FALLBACK_SCENARIO

            p = tmp / "hil-benchmark.toml"
            p.write_text(FALLBACK_SCENARIO)
            scenario = str(p)
        prof = None
        if args.rig == "external":
            prof = servers.enter_context(remote_server()).profile(
                tmp / "remote-external.toml", name="remote-external", rig="external",
                key_file=published_key_file())
        try:
            while total < args.seconds - 1e-9 and len(sessions) < args.max_sessions:
                rig = _start_rig(prof, scenario, tmp) if prof is not None else None
                try:
                    res, _ = run_session(SessionConfig(
                        profile=prof if prof is not None else "virtual", scenario=scenario,
                        lockstep=False, duration=min(SESSION, args.seconds - total),
                        record=False,
                        rig=args.rig, timing=RunnerTiming(
                            rt_priority=0 if args.no_fifo else 50)))
                finally:
                    if rig is not None:
                        rig.terminate()
                        out, _ = rig.communicate(timeout=60)
                        rig_late.append(json.loads(out)["lateness_us"])
                d = res.to_dict()
                ev = d["safety_events"][0] if d["safety_events"] else None
                ran = ev["t"] if ev is not None else d["duration"]
                total += max(ran, 0.05)
                if args.rig == "internal":
                    rig_late.append(d["rig_lateness_us"])
                sessions.append({"ran_s": ran, "trip": None if ev is None else {
                    "reason": ev["reason"], "host_stall": ev["host_stall"],
                    "message": ev["message"][:200]},
                    "lateness_us": d["lateness_us"], "latency_us": d["latency_us"]})
                load.append(os.getloadavg()[0])
        finally:
            for b in busy:
                b.kill()
                b.wait()
    trips = sum(1 for s in sessions if s["trip"])
    late_p99 = [r["p99"] for r in rig_late if r and r.get("p99") is not None]
    doc = {"rig": args.rig, "busy_loops": args.busy, "seconds": total,
           "sessions": len(sessions), "trips": trips,
           "trips_per_100s": trips / total * 100.0 if total else None,
           "rig_lateness_p99_us_median": float(np.median(late_p99)) if late_p99 else None,
           "rig_lateness_max_us": max((r["max"] for r in rig_late if r and r.get("max")),
                                      default=None),
           "load_average": {"during": load, "cpus": os.cpu_count()},
           "runs": sessions}
    if args.json:
        print(jsonout.dumps(doc))
        return 0
    print(f"rig {args.rig}, {args.busy} busy loops: {trips} trips in {total:.1f} s of "
          f"session time ({doc['trips_per_100s']:.1f} per 100 s), {len(sessions)} sessions; "
          f"rig wake-up lateness p99 (median over sessions) "
          f"{doc['rig_lateness_p99_us_median']} µs, max {doc['rig_lateness_max_us']} µs; "
          f"load {min(load):.2f}…{max(load):.2f}")
    for s in sessions:
        t = s["trip"]
        print(f"  {s['ran_s']:7.3f} s  "
              + ("no trip" if t is None else f"{t['reason']} (host_stall {t['host_stall']})"))
    return 0
