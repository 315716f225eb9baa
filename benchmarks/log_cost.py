"""What recording costs: control-thread time per tick, read time, file size.

A 1 kHz loop (sleep to each deadline) records 8 messages per tick — plant state,
measurement, estimate, controller, disturbance, a received and a sent CAN frame, loop
timing — for ``--seconds`` (default 60) through :class:`pendhil.log.Recorder`, and times
the recording calls of each tick with ``perf_counter_ns``. That is the issue's "8 topics":
8 messages a tick on the 7 numeric topics (the received and the sent frame both go to
``/can/frames``; ``/events`` is not per tick). Two paths, alternating tick by tick in the
same run (so the machine's load hits both alike; the session holds all 8 messages of
every tick either way):

* ``loop`` (``tick_cost_us``, the target): what a control tick really costs — ONE call
  of the recorder's tick writer for the topics :class:`pendhil.loop.ControlLoop` records
  (plant state, measurement, estimate, controller: ``pendhil.loop.LOOP_TICK_TOPICS``), plus
  the calls the HIL runner makes itself (loop timing, disturbance, 2 CAN frames): 5 calls.
  ``loop_call_us`` is the ControlLoop's one call alone;
* ``per-topic`` (``per_topic_tick_us``): the 8 per-topic methods, one call each (the
  path before tick writers).

Then it reads one field (``/plant/state`` θ) of the finished session into numpy from
scratch (open + scan + gather) and reports the file size per minute.

    .venv/bin/python benchmarks/log_cost.py --seconds 10
    .venv/bin/python benchmarks/log_cost.py --json          # the full 60 s

``--json`` keys: tick_cost_us {p50, p99, p999, max} (the loop path), loop_call_us,
per_topic_tick_us, stalls_over_50us (loop path ticks), empty_tick_us (the timer's own
cost), noop_tick_us (8 no-op Python calls: the interpreter's floor after a 1 ms sleep,
measured first; ``--baseline 0`` skips it), per_call_us {p50, p99, p999, max} (each
per-topic call timed alone in a further ``--per-call`` s), read_field_s, open_s,
mb_per_min, messages, dropped, loop_lateness_us {p50, p99, max}, writer, wait (``--wait``:
``plain`` one time.sleep, the default; ``hil`` the HIL runner's own deadline wait — on a
loaded machine its sleep(0) polls hand the core to other processes right before the tick,
so the caches are colder and the figures worse; on a quiet one it keeps the core busy).

``--sim`` instead measures what recording costs a co-simulation: the wall time of the
``pendhil sim`` command (a fresh interpreter each time, as a user runs it, its bytecode
cached as an installed package's is: a warm-up run fills a private ``PYTHONPYCACHEPREFIX``
even where ``PYTHONDONTWRITEBYTECODE`` is set) recorded and with ``--no-log``,
alternating, ``--repeats`` times each, for the default scenario (8 s) and the same with
``duration = 60``; it reports the medians and the overhead (recorded / unrecorded − 1), of
wall time and of CPU time (the command and any writer process: what the machine spends,
less bent by other load than wall time), and the load average before and after. A
co-simulation records through the inline writer (``pendhil.log.record.inline``: no
writer process; the native loop hands its ticks to ``Recorder.tick_rows`` in bulk; issue
19's bound: ≤ 10 %). ``--against DIR`` runs another checkout's tree (e.g. a ``git
archive`` of main) in the same loop, alternating with this one: before and after in ONE
run. ``--installed`` runs the pendhil installed in this interpreter instead of this tree
(what a user runs: no git query, which only a checkout's sessions make), ``--plot`` adds
the default scenario with its figure (``default+figure``: the README's main job). Each
tree's command must import its own ``src/`` (checked: an editable install of another tree
in the interpreter takes ``pendhil`` from there whatever PYTHONPATH says).

    .venv/bin/python benchmarks/log_cost.py --sim --repeats 5 [--against /tmp/main-tree]
    .venv/bin/python benchmarks/log_cost.py --sim --repeats 15 --installed --plot
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from pendhil.jsonout import dumps
from pendhil.log import Recorder, open_session
from pendhil.loop import LOOP_TICK_TOPICS as TICK_TOPICS


def _stats(ns: np.ndarray) -> dict[str, float]:
    us = ns / 1e3
    return {"p50": float(np.percentile(us, 50)), "p99": float(np.percentile(us, 99)),
            "p999": float(np.percentile(us, 99.9)), "max": float(us.max())}


class _NoOps:
    """Python functions with the recorder's signatures that do nothing: the call floor."""

    def plant(self, t, x, x_dot, theta, theta_dot, F, F_dot, p_A, p_B, F_fr):  # noqa: N803
        pass

    def measurement(self, t, x, theta, F, valid):  # noqa: N803
        pass

    def estimate(self, t, x1, x2, x3, x4, x5, x6):
        pass

    def controller(self, t, u_req, u_applied, w, flags):
        pass

    def disturbance(self, t, F_dist, tau_dist):  # noqa: N803
        pass

    def can(self, t, can_id, data, rx, cls):
        pass

    def timing(self, t, lateness, cycle, latency, overrun):
        pass

    def event(self, t, level, name, message):
        pass

    def now(self):
        return time.monotonic()


def _wait_plain(deadline: float) -> None:
    now = time.perf_counter()
    if deadline > now:
        time.sleep(deadline - now)


def _waiter(how: str):
    """How the loop waits for each deadline: "hil" the HIL runner's own wait
    (``pendhil.hil.timing.sleep_until(deadline, 5e-5)``: sleep to 50 µs before, poll, spin
    the last 20 µs), "plain" one ``time.sleep`` (the core idles: the worst case for cold
    caches)."""
    if how == "plain":
        return _wait_plain
    from pendhil.hil.timing import sleep_until

    return lambda deadline: sleep_until(deadline, 5e-5)


def _loop(rec, n: int, wait=_wait_plain):
    """The 1 kHz loop; returns (cost ns, ControlLoop-call ns, timer-only ns, lateness s)
    per tick. Even ticks take the loop path, odd ticks the per-topic path."""
    pc = time.perf_counter
    pcn = time.perf_counter_ns
    cost = np.zeros(n, dtype=np.int64)
    call = np.zeros(n, dtype=np.int64)
    empty = np.zeros(n, dtype=np.int64)
    late = np.zeros(n, dtype=np.float64)
    plant, meas, est, ctrl = rec.plant, rec.measurement, rec.estimate, rec.controller
    dist, can, timing = rec.disturbance, rec.can, rec.timing
    tick = rec.tick_writer(*TICK_TOPICS) if hasattr(rec, "tick_writer") else None
    frame_rx, frame_tx = b"\x01\x02\x03\x04\x05\x06\x07\x08", b"\x10\x20\x30\x40"
    xhat = [0.0, 0.1, -0.01, 0.2, 3.0, 0.0]  # the estimator's list, updated in place
    period = 1e-3
    t_next = pc() + period
    for k in range(n):
        wait(t_next)
        late[k] = lk = pc() - t_next
        t = rec.now()
        x = 0.001 * (k % 1000)
        xhat[0] = x
        o = (x, 0.1, -0.01, 0.2, 3.0, 0.0, 2.1e5, 1.9e5, -1.5)  # FmuPlant.outputs()
        e0 = pcn()
        e1 = pcn()
        if tick is not None and k % 2 == 0:
            c0 = pcn()
            tick(t, o, t, x, -0.01, 3.0, True, xhat, 0.5, 0.5, 0.01, 0)
            c1 = pcn()
            dist(t, 0.0, 0.0)
            can(t, 0x101, frame_rx, True, 0)
            can(t, 0x201, frame_tx, False, 0)
            timing(t, lk, period, 2e-4, False)
            c2 = pcn()
            call[k] = c1 - c0
        else:
            c0 = pcn()
            plant(t, x, 0.1, -0.01, 0.2, 3.0, 0.0, 2.1e5, 1.9e5, -1.5)  # as before
            meas(t, x, -0.01, 3.0, True)
            est(t, x, 0.1, -0.01, 0.2, 3.0, 0.0)
            ctrl(t, 0.5, 0.5, 0.01, 0)
            dist(t, 0.0, 0.0)
            can(t, 0x101, frame_rx, True, 0)
            can(t, 0x201, frame_tx, False, 0)
            timing(t, lk, period, 2e-4, False)
            c2 = pcn()
        cost[k] = c2 - c0
        empty[k] = e1 - e0
        if k % 1000 == 999:
            rec.event(t, "info", "benchmark", f"{k + 1} ticks")
        t_next += period
    return cost, call, empty, late


def per_call(seconds: float, writer: str, out: Path, wait=_wait_plain) -> dict[str, float]:
    """Each hot-path call timed on its own (8 per tick at 1 kHz, timer included)."""
    n = int(round(seconds * 1000))
    rec = Recorder.create(out, scenario="log-cost-per-call", clock="wall", writer=writer)
    calls = [
        (rec.plant, (0.0, 0.1, -0.01, 0.2, 3.0, 0.0, 2.1e5, 1.9e5, -1.5)),
        (rec.measurement, (0.0, -0.01, 3.0, True)),
        (rec.estimate, (0.0, 0.1, -0.01, 0.2, 3.0, 0.0)),
        (rec.controller, (0.5, 0.5, 0.01, 0)),
        (rec.disturbance, (0.0, 0.0)),
        (rec.can, (0x101, b"\x01\x02\x03\x04\x05\x06\x07\x08", True, 0)),
        (rec.can, (0x201, b"\x10\x20\x30\x40", False, 0)),
        (rec.timing, (1e-5, 1e-3, 2e-4, False)),
    ]
    pc, pcn = time.perf_counter, time.perf_counter_ns
    cost = np.zeros((n, len(calls)), dtype=np.int64)
    t_next = pc() + 1e-3
    for k in range(n):
        wait(t_next)
        t = rec.now()
        row = cost[k]
        for j, (fn, args) in enumerate(calls):
            c0 = pcn()
            fn(t, *args)
            row[j] = pcn() - c0
        t_next += 1e-3
    rec.close("ok")
    return _stats(cost.reshape(-1))


def floor(seconds: float, wait=_wait_plain) -> dict[str, float]:
    """Per-tick cost of 8 no-op Python calls with the same arguments (same loop)."""
    cost, _c, _e, _l = _loop(_NoOps(), int(round(seconds * 1000)), wait)
    return _stats(cost)


def run(seconds: float, writer: str, out: Path, nslots: int | None = None,
        wait=_wait_plain) -> dict:
    n = int(round(seconds * 1000))
    kw = {"nslots": nslots} if nslots else {}
    rec = Recorder.create(out, scenario="log-cost", clock="wall", writer=writer,
                          metadata={"benchmark": "log_cost", "seconds": seconds}, **kw)
    cost, call, empty, late = _loop(rec, n, wait)
    pc = time.perf_counter
    dropped = rec.dropped
    path = rec.close("ok", {"ticks": n})
    size = path.stat().st_size
    t0 = pc()
    s = open_session(path)
    t1 = pc()
    theta = s.topic("plant")["theta"]
    t2 = pc()
    assert len(theta) == n, (len(theta), n)
    loop_cost, topic_cost = cost[0::2], cost[1::2]
    return {
        "seconds": seconds, "writer": writer, "ticks": n, "messages_per_tick": 8,
        "tick_cost_us": _stats(loop_cost), "loop_call_us": _stats(call[0::2]),
        "per_topic_tick_us": _stats(topic_cost), "empty_tick_us": _stats(empty),
        "stalls_over_50us": int(np.count_nonzero(loop_cost > 50_000)),
        "per_topic_stalls_over_50us": int(np.count_nonzero(topic_cost > 50_000)),
        "read_field_s": t2 - t0, "open_s": t1 - t0,
        "mb_per_min": size / 1e6 / (n / 1000.0) * 60.0, "file_bytes": size,
        "messages": s.message_count, "dropped": dropped,
        "loop_lateness_us": _stats(late * 1e9),
    }


ROOT = Path(__file__).resolve().parents[1]
DEFAULT_TOML = ROOT / "src" / "pendhil" / "scenario" / "scenarios" / "default.toml"


def _sim_env(root: Path | None, pycache: Path) -> dict[str, str]:
    """The environment of ``root``'s ``pendhil sim``: its src/ first, bytecode cached;
    ``root`` None: the pendhil installed in this interpreter (as a user runs it; checked:
    from a site-packages)."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPATH")}
    env.update(PYTHONPYCACHEPREFIX=str(pycache))
    if root is not None:
        env.update(PYTHONPATH=str(root / "src"))
    where = subprocess.run([sys.executable, "-c", "import pendhil; print(pendhil.__file__)"],
                           env=env, capture_output=True, text=True, check=True).stdout
    if root is None:
        if "site-packages" not in Path(where.strip()).parts:
            raise SystemExit(f"log_cost: --installed, but this interpreter imports pendhil "
                             f"from {where.strip()}, not an installed package")
        return env
    if not Path(where.strip()).resolve().is_relative_to((root / "src").resolve()):
        raise SystemExit(f"log_cost: with PYTHONPATH={root / 'src'} this interpreter imports "
                         f"pendhil from {where.strip()} (an editable install?), not {root}")
    return env


def _sim_wall(scenario: Path, out: Path, record: bool, env: dict[str, str],
              plot: bool = False) -> tuple[float, float]:
    """Wall time and CPU time (s; user + system of the command and its writer process, if
    any) of one ``pendhil sim`` command on ``scenario`` (``--no-plot`` unless ``plot``)."""
    cmd = [sys.executable, "-m", "pendhil", "sim", "--scenario", str(scenario), "--out",
           str(out), *([] if plot else ["--no-plot"]), *([] if record else ["--no-log"])]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def sim_cost(repeats: int, tmp: Path, against: Path | None = None,
             installed: bool = False, plot: bool = False) -> dict[str, Any]:
    """Median wall and CPU times of ``pendhil sim --no-plot`` recorded and not, default
    scenario and 60 s, for this tree (``now``; ``installed``: the pendhil installed in
    this interpreter) and, with ``against``, that one (``against``) in the same loop;
    ``plot``: also the default scenario with its figure (``default+figure``: the README's
    main job)."""
    long = tmp / "sixty.toml"
    long.write_text("\n".join("duration = 60.0" if ln.startswith("duration =") else ln
                              for ln in DEFAULT_TOML.read_text().splitlines()) + "\n")
    trees: dict[str, Path | None] = {"now": None if installed else ROOT,
                                     **({"against": against.resolve()} if against else {})}
    envs = {name: _sim_env(root, tmp / f"pycache-{name}") for name, root in trees.items()}
    out: dict[str, Any] = {"loadavg_before": list(os.getloadavg()), "installed": installed}
    cases = [("default", DEFAULT_TOML, False), ("60s", long, False)]
    if plot:
        cases.insert(1, ("default+figure", DEFAULT_TOML, True))
    for name, scenario, figure in cases:
        walls = {(tree, rec): [] for tree in trees for rec in (True, False)}
        cpus: dict[tuple[str, bool], list[float]] = {k: [] for k in walls}
        for tree in trees:  # the FMU build, the caches and the bytecode, not timed
            _sim_wall(scenario, tmp / "warm", True, envs[tree], figure)
        for _ in range(repeats):
            for tree in trees:
                for record in (False, True):
                    wall, cpu = _sim_wall(scenario, tmp / name, record, envs[tree], figure)
                    walls[(tree, record)].append(wall)
                    cpus[(tree, record)].append(cpu)
        for tree in trees:
            rec = statistics.median(walls[(tree, True)])
            plain = statistics.median(walls[(tree, False)])
            crec = statistics.median(cpus[(tree, True)])
            cplain = statistics.median(cpus[(tree, False)])
            key = name if tree == "now" else f"{name} (against)"
            out[key] = {"recorded_s": rec, "unrecorded_s": plain,
                        "overhead": rec / plain - 1.0, "repeats": repeats,
                        "recorded_all_s": walls[(tree, True)],
                        "unrecorded_all_s": walls[(tree, False)],
                        "recorded_cpu_s": crec, "unrecorded_cpu_s": cplain,
                        "cpu_overhead": crec / cplain - 1.0,
                        "tree": str(trees[tree] or "installed")}
    out["loadavg_after"] = list(os.getloadavg())
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="recording length (60 s)")
    ap.add_argument("--writer", choices=("process", "thread"), default="process",
                    help="the Recorder's writer host (default process)")
    ap.add_argument("--nslots", type=int, default=None,
                    help="ring slots (power of two; default the Recorder's)")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="write the session into DIR and keep it (default: a temp dir)")
    ap.add_argument("--baseline", type=float, default=10.0, metavar="SECONDS",
                    help="first run the same loop with no-op calls for this long: the "
                    "Python call floor (0 to skip; default 10 s)")
    ap.add_argument("--per-call", type=float, default=5.0, metavar="SECONDS",
                    help="then time each call on its own for this long (0 to skip; 5 s)")
    ap.add_argument("--wait", choices=("plain", "hil"), default="plain",
                    help="how the loop waits for each deadline: one time.sleep (default, as "
                    "the earlier figures) or the HIL runner's sleep_until (sleeps, polls with "
                    "sleep(0), spins the last 20 us)")
    ap.add_argument("--json", action="store_true", help="one JSON document on stdout")
    ap.add_argument("--sim", action="store_true",
                    help="measure `pendhil sim` recorded against --no-log instead")
    ap.add_argument("--repeats", type=int, default=3, help="--sim: runs of each (3)")
    ap.add_argument("--against", type=Path, default=None, metavar="DIR",
                    help="--sim: also run the checkout in DIR (its src/), alternating")
    ap.add_argument("--installed", action="store_true",
                    help="--sim: run the pendhil installed in this interpreter (as a user "
                    "runs it), not this tree's src/")
    ap.add_argument("--plot", action="store_true",
                    help="--sim: also the default scenario with its figure (the README's "
                    "main job)")
    args = ap.parse_args(argv)
    if args.sim:
        tmp = Path(tempfile.mkdtemp(prefix="pendhil-simcost-"))
        try:
            res = sim_cost(args.repeats, tmp, args.against, args.installed, args.plot)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        if args.json:
            print(dumps(res))
        else:
            print("load average before {:.2f} {:.2f} {:.2f}".format(*res["loadavg_before"]))
            for name, r in res.items():
                if not isinstance(r, dict):
                    continue
                print(f"{name}: recorded {r['recorded_s']:.2f} s, --no-log "
                      f"{r['unrecorded_s']:.2f} s (medians of {r['repeats']}): overhead "
                      f"{100 * r['overhead']:+.1f} %; CPU {r['recorded_cpu_s']:.2f} s "
                      f"against {r['unrecorded_cpu_s']:.2f} s "
                      f"({100 * r['cpu_overhead']:+.1f} %)")
            print("load average after {:.2f} {:.2f} {:.2f}".format(*res["loadavg_after"]))
        return 0
    wait = _waiter(args.wait)
    base = floor(args.baseline, wait) if args.baseline > 0 else None
    tmp = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="pendhil-logcost-"))
    try:
        res = run(args.seconds, args.writer, tmp, args.nslots, wait)
        res["per_call_us"] = (per_call(args.per_call, args.writer, tmp, wait)
                              if args.per_call > 0 else None)
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    res["wait"] = args.wait
    res["noop_tick_us"] = base
    if args.json:
        print(dumps(res))
        return 0
    tc, em = res["tick_cost_us"], res["empty_tick_us"]
    lc, pt = res["loop_call_us"], res["per_topic_tick_us"]
    print(f"{res['ticks']} ticks at 1 kHz, 8 messages per tick, writer {res['writer']}, "
          f"wait {res['wait']}; even ticks the loop path, odd ticks the per-topic path")
    print(f"control-thread cost per tick, loop path (1 tick-writer call + timing, "
          f"disturbance, 2 CAN = 5 calls): p50 {tc['p50']:.2f} us  p99 {tc['p99']:.2f} us  "
          f"p99.9 {tc['p999']:.2f} us  max {tc['max']:.1f} us  "
          f"({res['stalls_over_50us']} ticks > 50 us)")
    print(f"  the ControlLoop's one call (plant, measurement, estimate, controller): "
          f"p50 {lc['p50']:.2f} us  p99 {lc['p99']:.2f} us  max {lc['max']:.1f} us")
    print(f"  per-topic path (8 calls): p50 {pt['p50']:.2f} us  p99 {pt['p99']:.2f} us  "
          f"p99.9 {pt['p999']:.2f} us  max {pt['max']:.1f} us  "
          f"({res['per_topic_stalls_over_50us']} ticks > 50 us)")
    print(f"  (timer alone: p50 {em['p50']:.2f} us, p99 {em['p99']:.2f} us)")
    print(f"read one field into numpy: {res['read_field_s'] * 1e3:.1f} ms "
          f"(open + scan {res['open_s'] * 1e3:.1f} ms)")
    print(f"file: {res['mb_per_min']:.2f} MB per minute; {res['messages']} messages, "
          f"{res['dropped']} dropped")
    if res["per_call_us"] is not None:
        pcu = res["per_call_us"]
        print(f"each call timed alone: p50 {pcu['p50']:.2f} us  p99 {pcu['p99']:.2f} us  "
              f"p99.9 {pcu['p999']:.2f} us  max {pcu['max']:.1f} us (timer included)")
    if base is not None:
        print(f"  (8 no-op Python calls, same loop: p50 {base['p50']:.2f} us, p99 "
              f"{base['p99']:.2f} us, max {base['max']:.1f} us: the interpreter's floor)")
    ll = res["loop_lateness_us"]
    print(f"loop lateness (sleep-based, informational): p50 {ll['p50']:.0f} us, "
          f"p99 {ll['p99']:.0f} us, max {ll['max']:.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
