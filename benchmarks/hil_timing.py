"""Timing of the 1 kHz HIL loop: a real-time run on the virtual bus with logging on.

    .venv/bin/python benchmarks/hil_timing.py [--seconds 60] [--scenario NAME|FILE] [--json]
    .venv/bin/python benchmarks/hil_timing.py --trips [--rig internal|external] [--busy 1]

The second form counts safety trips per 100 s of real-time HIL with the real watchdog,
the rig in this process or in its own (``pendhil rig`` over the ``remote`` profile), with
N competing busy loops, and the rig's wake-up lateness (benchmarks/_rig_bench.py).

Reports the loop's lateness against its absolute deadlines (p50/p99/max), the
sensor-to-command latency (the encoder's sample time, its SampleTime on the loop clock →
valve frame sent, p50/p99; before 26c0b17 it was from the frame's arrival),
overruns, missed deadlines and the CPU use of the process (all its threads: the loop,
which also drains the bus, and the virtual rig; the MCAP writer is a separate process and
not included). Targets (issue 5): p99 lateness ≤ 100 µs without real-time priority,
latency p99 ≤ 300 µs. ``--json`` prints the keys of ``pendhil hil --json`` plus
``cpu_percent``, ``load_average`` (the machine's 1-minute load before and after),
``process`` (major page faults, involuntary context switches, hypervisor steal during the
run) and ``settings`` — what it takes to judge a run on a shared machine. ``--slice-us``,
``--margin-us``, ``--spin-us``, ``--rig-lead-us`` and ``--record-every`` vary the timing
measures one at a time (drivers/README.md, "Timing").

The watchdog is relaxed (stale/overrun streaks of 1000 cycles, rig command timeout 50 ms)
so a stall on a shared machine is measured rather than ending the run; everything else is
``pendhil hil``. ``stalls`` counts cycles that started more than 1 ms late.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers.scenarios import hil_scenario_text  # noqa: E402  (the HIL test scenario)

#: The scenario timed when --scenario is not given: the HIL tests' state-P loop that
#: balances the FMU over the bus without saturating for the whole run, so the figures
#: measure timing, not control (``--scenario default`` times the shipped main job instead).
FALLBACK_SCENARIO = hil_scenario_text("hil-benchmark", 60.0, wire_sensors=False)


def _steal_ms() -> float | None:
    """Time the hypervisor ran something else instead of this VM's CPUs (ms, all CPUs;
    the ``steal`` column of /proc/stat), None where there is none."""
    try:
        with open("/proc/stat") as f:
            fields = f.readline().split()
        return int(fields[8]) * 1000.0 / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


class LatencyProbe:
    """``--breakdown``: perf_counter stamps at every hand-over of one sample on its way from
    the rig's thread to the valve frame, per loop cycle, installed around the real methods
    for the run (class attributes; :meth:`remove` puts them back). Each wrapper costs
    ~1 µs, so the instrumented run's latency is a few µs above an uninstrumented one."""

    #: the stages in order: (name, from stamp, to stamp)
    STAGES = (("rig thread wake (send − scheduled send)", "sched", "rig_send"),
              ("rig send → encoder frame on the bus", "rig_send", "enc_bus"),
              ("frame waits on the bus (→ loop cycle start)", "enc_bus", "cycle"),
              ("cycle start → drain (rig check, history, tick)", "cycle", "poll0"),
              ("drain: recv + E2E + decode (listener)", "poll0", "poll1"),
              ("measurement decode (SensorDecoder)", "poll1", "read1"),
              ("watchdog + estimator + controller", "read1", "write0"),
              ("encode + AES-CMAC sign", "write0", "sign1"),
              ("valve frame onto the bus (send)", "sign1", "valve_bus"),
              ("sent → t_send stamped", "valve_bus", "t_send"))

    def __init__(self) -> None:
        import can
        from can.interfaces.virtual import VirtualBus

        from pendhil.can.contract import load_contract
        from pendhil.can.controller_node import ControllerNode
        from pendhil.can.secoc import CommandSigner
        from pendhil.can.virtual_rig import VirtualRig
        from pendhil.hil.runner import HilRunner

        c = load_contract()
        enc_id, valve_id = c.encoder.frame_id, c.valve.frame_id
        perf = time.perf_counter
        self.rig_send: dict[int, float] = {}  # rig cycle → send_frames entered
        self.enc_bus: dict[int, float] = {}  # rig cycle → encoder frame on the bus
        self.rows: list[dict[str, float]] = []
        self.ts = c.valve.cycle_time
        cur: dict[str, float] = {}
        rig_k = [0]
        undo: list[tuple[type, str, object]] = []
        probe = self

        def wrap(cls: type, name: str, make):  # type: ignore[no-untyped-def]
            orig = getattr(cls, name)
            undo.append((cls, name, orig))
            setattr(cls, name, make(orig))

        def send_frames(orig):  # type: ignore[no-untyped-def]
            def w(self, frames):  # type: ignore[no-untyped-def]
                k = self.cycles
                rig_k[0] = k
                probe.rig_send[k] = perf()
                return orig(self, frames)
            return w

        def bus_send(orig):  # type: ignore[no-untyped-def]
            def w(self, msg: can.Message, timeout=None):  # type: ignore[no-untyped-def]
                r = orig(self, msg, timeout)
                if msg.arbitration_id == enc_id:
                    probe.enc_bus[rig_k[0]] = perf()
                elif msg.arbitration_id == valve_id:
                    cur.setdefault("valve_bus", perf())
                return r
            return w

        def stamp(tag: str, at_end: bool):  # type: ignore[no-untyped-def]
            def make(orig):  # type: ignore[no-untyped-def]
                def w(self, *a, **kw):  # type: ignore[no-untyped-def]
                    if not at_end:
                        cur.setdefault(tag, perf())
                    r = orig(self, *a, **kw)
                    if at_end:
                        cur.setdefault(tag, perf())
                    return r
                return w
            return make

        def cycle(orig):  # type: ignore[no-untyped-def]
            def w(self, k, t):  # type: ignore[no-untyped-def]
                cur.clear()
                cur["cycle"] = perf()
                orig(self, k, t)
                lat = self.cycle_latency
                m = self.loop.measurement
                if lat == lat and m is not None and self.clock.t0 is not None:
                    row = dict(cur)
                    row["t0"] = self.clock.t0
                    row["k"] = k
                    row["m_t"] = m.t
                    row["latency"] = lat
                    node = getattr(self, "controller_node", None) or self.can_rig
                    row["t_send"] = self.clock.t0 + node.t_send
                    probe.rows.append(row)
            return w

        # (``_send_frames`` before the rig's real-time thread had its own driver: the
        # probe times older trees too, for a before/after in one run)
        wrap(VirtualRig, "send_frames" if hasattr(VirtualRig, "send_frames")
             else "_send_frames", send_frames)
        wrap(VirtualBus, "send", bus_send)
        wrap(ControllerNode, "poll", stamp("poll0", False))
        wrap(ControllerNode, "read", stamp("read1", True))
        wrap(ControllerNode, "write", stamp("write0", False))
        wrap(CommandSigner, "sign", stamp("sign1", True))
        wrap(HilRunner, "cycle", cycle)
        # the drain's end: the listener's last frame of the cycle (stamped after each)
        from pendhil.can.listener import RigListener
        orig_rx = RigListener.on_message_received
        undo.append((RigListener, "on_message_received", orig_rx))

        def on_rx(self, msg):  # type: ignore[no-untyped-def]
            orig_rx(self, msg)
            cur["poll1"] = perf()
        RigListener.on_message_received = on_rx  # type: ignore[method-assign]
        self._undo = undo

    def remove(self) -> None:
        for cls, name, orig in reversed(self._undo):
            setattr(cls, name, orig)

    def table(self, lead: float) -> list[tuple[str, float, float]]:
        """(stage, p50 µs, p99 µs) per stage, then the total and the reported latency."""
        import numpy as np

        ts = self.ts
        cols: dict[str, list[float]] = {name: [] for name, _, _ in self.STAGES}
        total: list[float] = []
        lat: list[float] = []
        for r in self.rows:
            # the sample this cycle used: its rig cycle from its SampleTime on our clock
            ks = round((r["m_t"] + lead) / ts)
            if ks not in self.rig_send or ks not in self.enc_bus or "valve_bus" not in r:
                continue
            r = dict(r, sched=r["t0"] + ks * ts - lead, rig_send=self.rig_send[ks],
                     enc_bus=self.enc_bus[ks])
            if any(k not in r for _, a, b in self.STAGES for k in (a, b)):
                continue
            for name, a, b in self.STAGES:
                cols[name].append(r[b] - r[a])
            total.append(r["t_send"] - r["sched"])
            lat.append(r["latency"])
        out = [(n, float(np.percentile(v, 50)) * 1e6, float(np.percentile(v, 99)) * 1e6)
               for n, v in cols.items() if v]
        out.append(("total: scheduled rig send → t_send",
                    float(np.percentile(total, 50)) * 1e6, float(np.percentile(total, 99)) * 1e6))
        out.append(("reported latency (t_send − SampleTime)",
                    float(np.percentile(lat, 50)) * 1e6, float(np.percentile(lat, 99)) * 1e6))
        out.append(("cycles in the table", float(len(lat)), float(len(self.rows))))
        return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="run length (default 60)")
    ap.add_argument("--scenario", default=None, help="scenario name or .toml")
    ap.add_argument("--no-fifo", action="store_true",
                    help="do not ask for SCHED_FIFO (the target's 'without RT priority')")
    ap.add_argument("--no-log", action="store_true", help="run without the MCAP recorder")
    ap.add_argument("--cmd-timeout", type=float, default=0.05,
                    help="the virtual rig's command timeout, s (default 0.05 here, 0.020 in "
                         "pendhil hil: a stall of the host is measured, not a rig fault)")
    ap.add_argument("--slice-us", type=float, default=100.0,
                    help="scheduler slice asked for by the loop and rig threads, µs (0: the "
                         "kernel's default; Linux >= 6.12)")
    ap.add_argument("--margin-us", type=float, default=100.0,
                    help="wake up this long before the deadline, then poll (µs)")
    ap.add_argument("--spin-us", type=float, default=20.0,
                    help="spin on the clock (GIL held) for the last µs before the deadline")
    ap.add_argument("--rig-lead-us", type=float, default=None,
                    help="the virtual rig samples this long before the loop's deadline (µs)")
    ap.add_argument("--record-every", type=int, default=1,
                    help="hand CAN frames to the recorder every N cycles (default 1)")
    ap.add_argument("--rig", choices=("internal", "external"), default="internal",
                    help="internal: the rig thread in this process (virtual bus); external: "
                         "`pendhil rig` in its own process over the remote profile (a "
                         "python-can-remote server started here on 127.0.0.1)")
    ap.add_argument("--busy", type=int, default=0, metavar="N",
                    help="N competing busy-loop processes during the run")
    ap.add_argument("--trips", action="store_true",
                    help="the real watchdog and rig timeout (pendhil hil's): sessions are "
                         "repeated until --seconds of session time ran; reports the trips "
                         "per 100 s (instead of one relaxed session)")
    ap.add_argument("--max-sessions", type=int, default=15,
                    help="--trips: at most this many 10 s sessions (default 15)")
    ap.add_argument("--breakdown", action="store_true",
                    help="stamp every hand-over of a sample (rig thread → bus → loop → "
                         "decode → estimator/controller → sign → send) and print p50/p99 "
                         "per stage (adds ~1 µs per stamp)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.trips or args.rig == "external" or args.busy:
        from _rig_bench import trips_main

        return trips_main(args)

    from pendhil import jsonout
    from pendhil.hil.runner import RunnerTiming
    from pendhil.hil.session import SessionConfig, run_session
    from pendhil.hil.watchdog import WatchdogConfig

    with tempfile.TemporaryDirectory() as tmp:
        scenario = args.scenario
        if scenario is None:
            p = Path(tmp) / "hil-benchmark.toml"
            p.write_text(FALLBACK_SCENARIO)
            scenario = str(p)
        load_before = os.getloadavg()[0]
        steal0 = _steal_ms()
        ru0 = resource.getrusage(resource.RUSAGE_SELF)
        timing = RunnerTiming(
            rt_priority=0 if args.no_fifo else 50, slice_ns=int(args.slice_us * 1000),
            margin=args.margin_us * 1e-6, spin=args.spin_us * 1e-6,
            record_every=args.record_every,
            **({} if args.rig_lead_us is None else {"rig_lead": args.rig_lead_us * 1e-6}))
        probe = LatencyProbe() if args.breakdown else None
        cpu0, wall0 = time.process_time(), time.perf_counter()
        try:
            result, _ = run_session(SessionConfig(
                scenario=scenario, lockstep=False, duration=args.seconds, out=tmp,
                record=not args.no_log,
                watchdog=WatchdogConfig(stale_cycles=1000, overrun_streak=1000),
                cmd_timeout=args.cmd_timeout, timing=timing))
        finally:
            if probe is not None:
                probe.remove()
        cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0) * 100.0
        load_after = os.getloadavg()[0]
        ru1 = resource.getrusage(resource.RUSAGE_SELF)
        steal1 = _steal_ms()
    d = result.to_dict()
    d["cpu_percent"] = cpu
    d["stalls"] = {"over_1ms": result.extra.get("stalls_1ms"),
                   "over_3ms": result.extra.get("stalls_3ms")}
    d["load_average"] = {"before": load_before, "after": load_after,
                         "cpus": os.cpu_count()}
    d["seconds"] = args.seconds
    # what else happened to the process: page faults that went to disk, preemptions
    d["process"] = {"major_faults": ru1.ru_majflt - ru0.ru_majflt,
                    "involuntary_switches": ru1.ru_nivcsw - ru0.ru_nivcsw,
                    "steal_ms": (None if steal0 is None or steal1 is None
                                 else steal1 - steal0)}
    d["settings"] = {"slice_us": args.slice_us, "margin_us": args.margin_us,
                     "spin_us": args.spin_us, "record_every": args.record_every,
                     "rig_lead_us": args.rig_lead_us,
                     "fifo_requested": not args.no_fifo, "log": not args.no_log}
    d.pop("log", None)
    if probe is not None:
        d["breakdown_us"] = [{"stage": n, "p50": p50, "p99": p99}
                             for n, p50, p99 in probe.table(timing.rig_lead)]
    if args.json:
        print(jsonout.dumps(d))
        return 0
    lt, lc = d["lateness_us"], d["latency_us"]
    rt = d.get("rt") or {}
    print(f"HIL timing, {args.seconds:g} s real time on the virtual bus, logging "
          f"{'off' if args.no_log else 'on'}, SCHED_FIFO {'yes' if rt.get('fifo') else 'no'}"
          f" ({rt.get('reason') or 'granted'}), scheduler slice {rt.get('slice_ns')} ns, timer "
          f"slack {rt.get('timer_slack_ns')} ns")
    print(f"  balanced            {d['balanced']}")
    print(f"  lateness  p50 {lt['p50']:8.1f} µs   p99 {lt['p99']:8.1f} µs   max "
          f"{lt['max']:8.1f} µs   (target p99 ≤ 100 µs)")
    print(f"  latency   p50 {lc['p50']:8.1f} µs   p99 {lc['p99']:8.1f} µs   "
          f"(target p99 ≤ 300 µs)")
    print(f"  overruns {d['overruns']}, missed deadlines {d['missed_deadlines']}, cycles "
          f"{d['cycles']}, safety events {len(d['safety_events'])}, cycles > 1 ms late "
          f"{d['stalls']['over_1ms']} (> 3 ms: {d['stalls']['over_3ms']})")
    print(f"  CPU {cpu:.1f} % of one core; load average {load_before:.2f} → {load_after:.2f}"
          f" on {os.cpu_count()} CPUs")
    pr = d["process"]
    print(f"  major page faults {pr['major_faults']}, involuntary context switches "
          f"{pr['involuntary_switches']}, hypervisor steal {pr['steal_ms']} ms")
    for row in d.get("breakdown_us", []):
        print(f"  {row['stage']:<48} p50 {row['p50']:8.1f}   p99 {row['p99']:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
