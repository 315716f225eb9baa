"""A recording session SIGKILLed with its whole process group, then recovered: the
session time lost (tests/log/test_log_crash.py; benchmarks/crash_loss.py prints it over
many kills).

A child runs the real command (``pendhil sim`` of a long co-simulation, or
``pendhil hil --lockstep`` of a long lock-step session), its recorder's tick writer wrapped
so that after each recorded tick (the native loop's bulk ``Recorder.tick_rows``: as
its ticks are handed over) the child writes that tick's session time into a shared
16-byte file (``mmap``): what the child had *produced*. The parent kills the child's whole
process group (the command and, in lock-step HIL, its MCAP writer process) with SIGKILL, runs
``pendhil log recover`` on the ``.mcap.part`` and compares the last ``/controller`` sample
time it recovered with what the child had produced: loss = produced − recovered (s of
session time).
"""

from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .cli import cli_env, run_cli
from .scenarios import long_scenario

#: the child: report each recorded tick's t in an mmap'd file, then run the CLI
CHILD = """
import mmap, struct, sys
f = open(sys.argv[1], "r+b")
mm = mmap.mmap(f.fileno(), 16)
pack = struct.Struct("<dQ").pack_into
import pendhil.log
Recorder = pendhil.log.Recorder
orig = Recorder.tick_writer
def tick_writer(self, *keys):
    fn = orig(self, *keys)
    n = [0]
    def record(t, *args):
        fn(t, *args)
        n[0] += 1
        pack(mm, 0, t, n[0])
    return record
Recorder.tick_writer = tick_writer
# the native loop records in bulk: its ticks count as produced once they are handed to
# the recorder, BEFORE it records them (the inline writer of a co-simulation writes chunks
# during the call; the process writer's ring gets them in pieces)
rows = Recorder.tick_rows
done = [0]
def tick_rows(self, keys, t, parts):
    if len(t):
        done[0] += len(t)
        pack(mm, 0, float(t[-1]), done[0])
    rows(self, keys, t, parts)
Recorder.tick_rows = tick_rows
from pendhil import cli
sys.exit(cli.main(sys.argv[2:]))
"""


def command(mode: str, scenario: Path, out: Path) -> list[str]:
    """The pendhil command line of a long session of ``mode`` ("sim" or "hil")."""
    if mode == "sim":
        return ["sim", "--scenario", str(scenario), "--out", str(out), "--no-plot"]
    return ["hil", "--lockstep", "--scenario", str(scenario), "--out", str(out)]


def read_progress(path: Path) -> tuple[float, int]:
    """(session time of the last tick the child recorded, number of ticks recorded)."""
    t, n = struct.unpack("<dQ", path.read_bytes()[:16])
    return t, n


def kill_once(mode: str, work: Path, delay: float, timeout: float = 120.0) -> dict[str, Any]:
    """Run one long session, SIGKILL its process group once ``delay`` s (wall) after its
    first tick, recover the ``.part``; the produced and recovered session times (s)."""
    out = work / f"{mode}-{time.monotonic_ns()}"
    out.mkdir()
    prog = out / "progress.bin"
    prog.write_bytes(bytes(16))
    scenario = long_scenario(out)
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(prog),
                             *command(mode, scenario, out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True, env=cli_env())
    try:
        deadline = time.monotonic() + timeout
        while read_progress(prog)[1] == 0:
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the child never recorded a tick: "
                                   f"{proc.stderr.read().decode() if proc.stderr else ''}")
            time.sleep(0.01)
        time.sleep(delay)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    produced, ticks = read_progress(prog)
    parts = list(out.glob("*.mcap.part"))
    if len(parts) != 1:
        raise RuntimeError(f"expected one .mcap.part in {out}, found {parts}")
    rc = run_cli("log", "recover", str(parts[0]))
    if rc.returncode != 0:
        raise RuntimeError(f"pendhil log recover failed: {rc.stderr}")
    from pendhil.log import open_session

    (final,) = out.glob("*.mcap")
    recovered = float(open_session(final).topic("controller")["t"][-1])
    return {"mode": mode, "out": str(out), "delay_s": delay, "produced_t": produced, "ticks": ticks,
            "recovered_t": recovered, "loss_s": produced - recovered}
