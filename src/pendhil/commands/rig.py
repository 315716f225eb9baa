"""``pendhil rig``: the virtual rig node in its own process (the plant FMU behind the bus)."""

from __future__ import annotations

import argparse
import signal
import sys
from typing import Any


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from ..can.profiles import add_bus_arguments

    # the bus options of every command (drivers/README.md); the rig's default is a bus
    # that crosses processes
    add_bus_arguments(parser, default="remote",
                      key_help="the node authenticates commands with")
    parser.add_argument("--scenario", default=None, metavar="NAME",
                        help="scenario whose plant, initial state and disturbances the rig "
                             "runs (as for pendhil hil; default: default)")
    parser.add_argument("--run", default=None, metavar="LABEL",
                        help="which of the scenario's runs (default: the first)")
    parser.add_argument("--lockstep", action="store_true",
                        help="one node cycle per valve command received (for pendhil hil "
                             "--lockstep --rig external); default: real time, 1 ms cycles")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="seconds of rig time to run (default: until Ctrl-C / SIGTERM)")
    parser.add_argument("--lockstep-wait", type=float, default=None, metavar="S",
                        help="lock-step: how long to wait for the next command before the "
                             "controller counts as silent (default: 1 s)")
    parser.add_argument("--strict-init", action="store_true",
                        help="INIT needs the arming run like SAFE (what a real node does)")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="directory for the rig's MCAP session (default: logs/)")
    parser.add_argument("--no-log", action="store_true", help="do not record a session")
    parser.add_argument("--fmu", default=None, metavar="PATH", help="plant FMU to use")
    parser.add_argument("--json", action="store_true",
                        help="the state changes on stderr, the rig's summary as one JSON "
                             "document on stdout at the end")


def run(args: argparse.Namespace) -> int:
    from .. import jsonout
    from ..can.profiles import profile_from_args
    from ..hil.rignode import LOCKSTEP_WAIT, RigNode, RigNodeConfig
    from ..hil.session import HilError

    profile = profile_from_args(args)
    if args.can_log is not None and args.no_log:
        raise HilError("--can-log is written by the rig's session writer: it needs the "
                       "session (drop --no-log)")
    cfg = RigNodeConfig(profile=profile, scenario=args.scenario, run=args.run,
                        can_log=args.can_log,
                        lockstep=args.lockstep, duration=args.duration, out=args.out,
                        record=not args.no_log, fmu=args.fmu,
                        lockstep_wait=(args.lockstep_wait if args.lockstep_wait is not None
                                       else LOCKSTEP_WAIT),
                        strict_init=args.strict_init)
    out = sys.stderr if args.json else sys.stdout
    node = RigNode(cfg, say=lambda line: print(line, file=out, flush=True))

    def stop(signum: int, _frame: Any) -> None:
        node.request_stop(signal.Signals(signum).name, signalled=True)

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        summary = node.run()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    if args.json:
        print(jsonout.dumps(summary), flush=True)
    else:
        frames = summary["cmd_frames"]
        print(f"rig: {summary['cycles']} cycles, commands ok {frames.get('ok', 0)}, command "
              f"errors {summary['cmd_errors']}, sent {summary['sent']}"
              + (f"; session: {summary['log']}" if summary.get("log") else ""), flush=True)
    if node.signalled is not None:  # Ctrl-C / SIGTERM: like every other command
        print(f"pendhil: interrupted ({node.signalled}); the rig ended cleanly (valve "
              "neutral, final RigStatus sent)"
              + (f"; session saved: {summary['log']}" if summary.get("log") else ""),
              file=sys.stderr, flush=True)
        return 130
    return 0 if summary.get("failure") is None else 1
