"""Session time lost when the whole process group of a recording session is SIGKILLed.

The harness is tests/helpers/crash.py (tests/log/test_log_crash.py asserts one kill per
mode with it). A child runs the real command (``pendhil sim`` of a long co-simulation, or
``pendhil hil --lockstep`` of a long lock-step session), its recorder's tick writer wrapped
so that after each recorded tick (the native loop's bulk ``Recorder.tick_rows``: as
its ticks are handed over) the child writes that tick's session time into a shared
16-byte file (``mmap``): what the child had *produced*. The parent kills the child's whole
process group (the command and, in lock-step HIL, its MCAP writer process) with
SIGKILL after a random delay, runs ``pendhil log recover`` on the ``.mcap.part`` and
compares the last ``/controller`` sample time it recovered with what the child had
produced: loss = produced − recovered (s of session time).

    python benchmarks/crash_loss.py [--kills N] [--mode sim|hil|both] [--json]

Prints the median and maximum loss over N kills per mode (promise: ≤ 1 s).
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "tests"))  # the harness is the crash test's (tests/helpers)
from helpers.crash import kill_once  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=5, help="kills per mode (default 5)")
    ap.add_argument("--mode", choices=("sim", "hil", "both"), default="both")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rnd = random.Random(args.seed)
    modes = ("sim", "hil") if args.mode == "both" else (args.mode,)
    report: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="pendhil-crash-") as tmp:
        for mode in modes:
            # the long co-simulation (4000 s of session) ends ~4 s after its first tick
            # since the writer thread compresses its chunks: its kills come before
            hi = 3.0 if mode == "sim" else 6.0
            runs = [kill_once(mode, Path(tmp), rnd.uniform(0.5 if mode == "sim" else 1.0, hi))
                    for _ in range(args.kills)]
            loss = np.array([r["loss_s"] for r in runs])
            report[mode] = {"kills": len(runs), "loss_median_s": float(np.median(loss)),
                            "loss_max_s": float(loss.max()),
                            "produced_median_s": float(np.median(
                                [r["produced_t"] for r in runs])),
                            "runs": runs}
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for mode, r in report.items():
            print(f"{mode}: {r['kills']} kills, session time lost median "
                  f"{r['loss_median_s']:.3f} s, max {r['loss_max_s']:.3f} s "
                  f"(killed at a median {r['produced_median_s']:.1f} s of session)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
