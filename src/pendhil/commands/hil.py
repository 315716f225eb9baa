"""``pendhil hil``: the controller over CAN against the (virtual) rig, 1 kHz."""

from __future__ import annotations

import argparse
from typing import Any

from ..can.contract import ROLES
from ..hil.spec import keys_help


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..can.profiles import add_bus_arguments

    add_bus_arguments(parser, key_help="that authenticates the valve commands")
    parser.add_argument("--reset-rig", action="store_true",
                        help="an external rig found in FAULT gets the reset handshake "
                             "whatever it latched (by default only a lone CmdTimeout is "
                             "reset; any other fault is an error)")
    parser.add_argument("--lockstep", action="store_true",
                        help="deterministic lock-step (the rig answers within the cycle; "
                             "faster than real time); default: real time at 1 kHz")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="seconds to run (default: the scenario's duration)")
    parser.add_argument("--scenario", default=None, metavar="NAME",
                        help="scenario name or .toml (as for pendhil sim)")
    parser.add_argument("--run", default=None, metavar="LABEL",
                        help="which of the scenario's runs (its [[runs]] label; default: the "
                             "first, named in the summary)")
    parser.add_argument("--fault", action="extend", nargs="+", default=[], metavar="SPEC",
                        help="inject a fault: KIND[:FRAME]@START[-END][,key=value...] with "
                             "START/END in s on the session clock; FRAME one of "
                             f"{', '.join(ROLES)} (all the rig's frames — encoder, pressure, "
                             "status — when omitted: the valve frames are hit only when "
                             "named); several SPECs after one --fault or --fault repeated. "
                             "KIND [its keys] one of: "
                             f"{keys_help()}. E.g. silence@1.0, drop:encoder@2-4,p=0.3, "
                             "delay:pressure@1,d=0.0025")
    parser.add_argument("--rig", choices=("internal", "external"), default=None,
                        help="internal: the virtual rig runs in this process (the default "
                             "of the in-process virtual profile); external: drive a rig this "
                             "command did not start (`pendhil rig` in another terminal, or "
                             "a real node); default: the profile's rig")
    parser.add_argument("--status-timeout", type=float, default=None, metavar="S",
                        help="the rig's heartbeat (RigStatus, every 10 ms) older than this "
                             "trips status-timeout (default 0.035; an emulated host needs "
                             "more)")
    parser.add_argument("--lockstep-wait", type=float, default=None, metavar="S",
                        help="lock-step over a bus between processes: how long a cycle "
                             "waits for the rig's frames (default 0.005 s for the rig in "
                             "this process, 1 s for an external one)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the fault injection")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory for the MCAP session (default: logs/)")
    parser.add_argument("--no-log", action="store_true", help="do not record a session")
    parser.add_argument("--fmu", default=None, metavar="PATH", help="plant FMU to use")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON document on stdout")
    parser.add_argument("--check", action="store_true",
                        help="print the bus load estimate for the profile's bit rate and "
                             "the DBC's frames (worst case with bit stuffing) and exit")


def _summary(d: dict[str, Any]) -> str:
    def us(v: Any) -> str:
        return "—" if v is None else f"{v:.0f} µs"

    lt, lc = d["lateness_us"], d["latency_us"]
    runs = d.get("runs") or [d.get("run")]
    which = (f", run {d.get('run')!r}" + (f" ({runs.index(d.get('run')) + 1} of {len(runs)}; "
                                         "--run LABEL picks another: "
                                         f"{', '.join(map(repr, runs))})"
                                         if len(runs) > 1 else ""))
    lines = [f"hil {d.get('scenario')}{which} on {d.get('profile')} ({d.get('mode')}), "
             f"{d.get('duration'):g} s, {d.get('cycles')} cycles: "
             f"{'BALANCED' if d['balanced'] else 'not balanced'}"]
    if d.get("mode") == "realtime":
        rt = d.get("rt") or {}
        lines.append(f"  lateness p50 {us(lt['p50'])}, p99 {us(lt['p99'])}, max "
                     f"{us(lt['max'])}; sensor-to-command latency p50 {us(lc['p50'])}, p99 "
                     f"{us(lc['p99'])}; overruns {d['overruns']} "
                     f"(SCHED_FIFO: {'yes' if rt.get('fifo') else 'no'})")
    frames = ", ".join(f"{k} {v}" for k, v in d["frames"].items() if v)
    link = d.get("link", {})
    lines.append(f"  frames: {frames or 'none'}; lost {link.get('lost', 0)}, late "
                 f"{link.get('late', 0)}, sent {link.get('sent', 0)}, send errors "
                 f"{link.get('send_errors', 0)}")
    for f in d.get("faults", []):
        lines.append(f"  fault {f['fault']}: {f['hits']} frames")
    if d["safety_events"]:
        for ev in d["safety_events"]:
            lines.append(f"  SAFETY at t = {ev['t']:.3f} s, tripped by {ev['reason']}: "
                         f"{ev['message']}")
        t_safe = d["safe_state_reached_s"]
        if t_safe is not None:
            since = d.get("invalid_since_s")
            after = (f", {(t_safe - since) * 1e3:.0f} ms after the first cycle without "
                     f"valid sensor data ({since:.3f} s)" if since is not None else "")
            lines.append(f"  safe state (valve neutral, SAFE sent) at {t_safe:.3f} s{after}; "
                         "the controller is held until an explicit restart")
    ended = d.get("ended")
    if ended:
        lines.append(f"  ENDED EARLY ({ended['reason']}): {ended['message']}")
    rig = d.get("rig")
    if rig:
        from ..can.contract import load_contract

        state = load_contract().value_name("status", "State", rig["state"]) or rig["state"]
        lines.append(f"  rig: state {state}, faults {', '.join(rig['faults']) or 'none'}"
                     f", command errors {rig['cmd_errors']}")
    if d.get("log"):
        lines.append(f"  session: {d['log']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from .. import jsonout
    from ..can.busload import bus_load, format_bus_load
    from ..can.profiles import profile_from_args
    from ..hil.config import RunnerTiming
    from ..hil.session import HilError, SessionConfig, run_session
    from ..hil.spec import parse_fault

    profile = profile_from_args(args)
    if args.can_log is not None and args.no_log:
        raise HilError("--can-log is written by the session's writer: it needs the session "
                       "(drop --no-log)")
    if args.check:
        report = bus_load(profile.bitrate)
        if args.json:
            report = dict(report, profile=profile.name)
            print(jsonout.dumps(report))
        else:
            print(f"profile {profile.name}: {profile.interface}:{profile.channel}")
            print(format_bus_load(report))
        return 0 if report["ok"] else 1
    faults = [parse_fault(s) for s in args.fault]
    cfg = SessionConfig(profile=profile, scenario=args.scenario, run=args.run,
                        can_log=args.can_log,
                        lockstep=args.lockstep,
                        duration=args.duration, faults=faults, out=args.out,
                        record=not args.no_log, seed=args.seed, fmu=args.fmu,
                        rig=args.rig, reset_rig=args.reset_rig,
                        timing=RunnerTiming(status_timeout=args.status_timeout,
                                            lockstep_wait=args.lockstep_wait))
    result, _ = run_session(cfg)
    d = result.to_dict()
    if args.json:
        print(jsonout.dumps(d))
    else:
        print(_summary(d))
    return 0 if result.balanced else 1
