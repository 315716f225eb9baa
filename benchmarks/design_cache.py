"""CPU time of the default scenario's two designs: computed, and from the design cache.

For the state-PI gains (``statepi_gains``, the default scenario's poles, member
integrate:0, discrete at 1 ms) and the Kalman filter (``Estimator.kalman``), the best of
``--repeats`` (``time.process_time``, ms) of:

computed  the cache off (``PENDHIL_NO_CACHE=1``): the LAPACK work itself;
memory    a hit in the process's memory (what a sweep worker's repeated design costs);
disk      a hit from the file (the memory emptied first: a warm ``pendhil sim``);
miss      new inputs each time (Ts moved by one ulp): computed, written, read back —
          what a sweep of distinct designs pays;
overhead  the same miss with the design's result at hand (``designcache.cached`` with a
          function returning it): the key, the failed read, the encoding, the write and
          the read-back — the cache's own cost of a miss, without the design's noise.

The files go to a temporary ``XDG_CACHE_HOME`` (removed after).

    .venv/bin/python benchmarks/design_cache.py [--repeats 30] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def _best(f: Callable[[], Any], repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        f()
        best = min(best, time.process_time() - t0)
    return best * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    home = tempfile.mkdtemp(prefix="pendhil-design-cache-")
    os.environ["XDG_CACHE_HOME"] = home
    os.environ.pop("PENDHIL_NO_CACHE", None)
    from pendhil import designcache
    from pendhil.control import Estimator
    from pendhil.design import PoleAccuracy, statepi_gains
    from pendhil.plant import PendulumParams, linear_model

    plant = PendulumParams(friction="viscous", td_coupling="consistent")
    A, B, _ = linear_model(plant)
    poles = np.array([-9 + 6j, -9 - 6j, -3 + 4.5j, -3 - 4.5j, -15, -15, -50])
    ts = [1e-3]

    def statepi(t: float = 1e-3) -> Any:
        return statepi_gains(A, B, poles, member="integrate:0", ts=t)

    def kalman(t: float = 1e-3) -> Any:
        return Estimator.kalman(plant, t, force_noise=5.0, torque_noise=0.003)

    doc: dict[str, Any] = {"repeats": args.repeats, "load_1min": os.getloadavg()[0]}
    try:
        for name, design in (("statepi", statepi), ("kalman", kalman)):
            design()  # scipy imported, the file written
            os.environ["PENDHIL_NO_CACHE"] = "1"
            doc[f"{name}_computed_ms"] = _best(design, args.repeats)
            del os.environ["PENDHIL_NO_CACHE"]
            doc[f"{name}_memory_ms"] = _best(design, args.repeats)

            def from_disk(d: Callable[[], Any] = design) -> None:
                designcache.forget()
                d()
            doc[f"{name}_disk_ms"] = _best(from_disk, args.repeats)

            def miss(d: Callable[..., Any] = design) -> None:
                ts[0] = float(np.nextafter(ts[0], 1.0))
                d(ts[0])
            doc[f"{name}_miss_ms"] = _best(miss, args.repeats)
            value = design()  # its result, stored again under new keys
            stored = value if name == "statepi" else {
                "Ad": value.Ad, "Bd": value.Bd, "C": value.C, "M": value.M,
                "C_init": value.C, "Q": value.Q, "R": value.R}
            types = (type(value), PoleAccuracy) if name == "statepi" else ()

            def overhead(v: Any = stored, kind: str = name, t: Any = types) -> None:
                ts[0] = float(np.nextafter(ts[0], 1.0))
                designcache.cached(f"bench-{kind}", {"plant": plant, "ts": ts[0]},
                                   lambda: v, code=[os.path.dirname(designcache.__file__)],
                                   types=t)
            doc[f"{name}_overhead_ms"] = _best(overhead, args.repeats)
    finally:
        shutil.rmtree(home, ignore_errors=True)
    doc["load_1min_after"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(doc, indent=2))
        return
    for name in ("statepi", "kalman"):
        print(f"{name:8s} computed {doc[f'{name}_computed_ms']:.3f} ms  memory "
              f"{doc[f'{name}_memory_ms']:.3f} ms  disk {doc[f'{name}_disk_ms']:.3f} ms  "
              f"miss {doc[f'{name}_miss_ms']:.3f} ms  overhead "
              f"{doc[f'{name}_overhead_ms']:.3f} ms")
    print(f"(best of {args.repeats}, CPU time; load {doc['load_1min']:.2f} -> "
          f"{doc['load_1min_after']:.2f})")


if __name__ == "__main__":
    main()
