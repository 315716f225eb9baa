"""Frame round trip on each bus pendhil can run over, and whether a 1 kHz loop holds over
the cross-process one.

    .venv/bin/python benchmarks/bus_roundtrip.py [--frames 2000] [--buses virtual,remote,vcan0]
                                                 [--hil-seconds 10] [--json]

A round trip is one 8-byte frame sent and the echo's answer received (ID + 1), measured
with ``time.perf_counter`` on the sending side; the echo runs

* ``virtual``: python-can's in-process virtual bus, echo in a thread of this process;
* ``remote``: python-can-remote (drivers/profiles/remote.toml) — a server process started
  here on 127.0.0.1 at a free port, the echo in a second process: every frame crosses
  two websocket hops each way;
* ``vcan0``: SocketCAN, the echo in a second process (only where vcan0 can be opened; inside
  the qemu VM of shared/vcan-vm it is labelled ``emulated``: TCG, ~30x slower, a
  correctness setting, never a timing one).

``--hil-seconds S`` (> 0) then runs ``pendhil hil --profile <remote> --duration S --json``
in real time against a fresh server and reports whether it balanced, its first safety trip
and its cycle lateness / sensor → command latency. Prints medians, p99 and max in µs;
``--json`` one JSON document. The first 100 round trips of each bus are a warm-up.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import can
import numpy as np

from pendhil.can.profiles import socketcan_unavailable
from pendhil.can.secoc import published_key_file

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from helpers.remote_bus import remote_server  # noqa: E402  (python-can-remote, 127.0.0.1)

WARMUP = 100
#: the echo process: answers every frame with ID + 1 until ID 0x7FF
ECHO = """
import sys, can
bus = can.Bus(interface=sys.argv[1], channel=sys.argv[2], receive_own_messages=False)
print("ready", flush=True)
while True:
    m = bus.recv(30)
    if m is None or m.arbitration_id == 0x7FF:
        break
    bus.send(can.Message(arbitration_id=m.arbitration_id + 1, data=m.data,
                         is_extended_id=False))
bus.shutdown()
"""


def _ping(bus: can.BusABC, frames: int) -> list[float]:
    """``frames`` round trips (s) after the warm-up."""
    out = []
    for k in range(WARMUP + frames):
        msg = can.Message(arbitration_id=0x100, data=k.to_bytes(8, "little"),
                          is_extended_id=False)
        t0 = time.perf_counter()
        bus.send(msg)
        while True:
            ans = bus.recv(10)
            if ans is None:
                raise SystemExit(f"no echo within 10 s (frame {k})")
            if ans.arbitration_id == 0x101 and bytes(ans.data) == bytes(msg.data):
                break
        if k >= WARMUP:
            out.append(time.perf_counter() - t0)
    return out


def _echo_process(interface: str, channel: str, frames: int) -> list[float]:
    child = subprocess.Popen([sys.executable, "-c", ECHO, interface, channel],
                             stdout=subprocess.PIPE, text=True)
    bus = can.Bus(interface=interface, channel=channel, receive_own_messages=False)
    try:
        assert child.stdout is not None
        if child.stdout.readline().strip() != "ready":
            raise SystemExit(f"the echo process on {interface}:{channel} did not start")
        return _ping(bus, frames)
    finally:
        bus.send(can.Message(arbitration_id=0x7FF, is_extended_id=False))
        child.wait(timeout=60)
        bus.shutdown()


def rtt_virtual(frames: int) -> list[float]:
    ch = f"bench-{uuid.uuid4().hex[:8]}"
    a = can.Bus(interface="virtual", channel=ch)
    b = can.Bus(interface="virtual", channel=ch)
    stop = threading.Event()

    def echo() -> None:
        while not stop.is_set():
            m = b.recv(0.1)
            if m is not None:
                b.send(can.Message(arbitration_id=m.arbitration_id + 1, data=m.data,
                                   is_extended_id=False))

    t = threading.Thread(target=echo, daemon=True)
    t.start()
    try:
        return _ping(a, frames)
    finally:
        stop.set()
        t.join()
        a.shutdown()
        b.shutdown()


def rtt_remote(frames: int) -> list[float]:
    with remote_server() as server:
        return _echo_process("remote", server.channel, frames)


def rtt_vcan0(frames: int) -> list[float]:
    return _echo_process("socketcan", "vcan0", frames)


def stats(rtt: list[float]) -> dict[str, float]:
    us = np.asarray(rtt) * 1e6
    return {"n": int(us.size), "median_us": float(np.median(us)),
            "p99_us": float(np.percentile(us, 99)), "max_us": float(us.max())}


def hil_over_remote(seconds: float) -> dict[str, object]:
    """A real-time ``pendhil hil`` over a fresh remote server: balanced, first trip,
    lateness and latency (µs) as ``pendhil hil --json`` reports them."""
    with remote_server() as server, tempfile.TemporaryDirectory() as tmp:
        prof = server.profile(Path(tmp) / "remote-bench.toml", name="remote-bench",
                              rig="virtual", key_file=published_key_file())
        proc = subprocess.run([sys.executable, "-m", "pendhil", "hil", "--profile",
                               str(prof), "--duration", str(seconds), "--no-log", "--json"],
                              capture_output=True, text=True, timeout=seconds + 300)
    if not proc.stdout.strip():
        raise SystemExit(f"pendhil hil failed: {proc.stderr.strip()}")
    run = json.loads(proc.stdout)
    ev = run["safety_events"][0] if run["safety_events"] else None
    return {"seconds": seconds, "balanced": run["balanced"], "cycles": run["cycles"],
            "first_trip": ev, "lateness_us": run["lateness_us"],
            "latency_us": run["latency_us"]}


BUSES: dict[str, Callable[[int], list[float]]] = {
    "virtual": rtt_virtual, "remote": rtt_remote, "vcan0": rtt_vcan0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=2000, help="round trips per bus")
    ap.add_argument("--buses", default=None,
                    help="comma-separated, of virtual, remote, vcan0 (default: all that "
                         "can run here)")
    ap.add_argument("--hil-seconds", type=float, default=10.0,
                    help="real-time pendhil hil over the remote bus (0: skip)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    emulated = bool(os.environ.get("VCANVM"))  # set inside shared/vcan-vm's VM
    names = a.buses.split(",") if a.buses else [
        "virtual", "remote", *(["vcan0"] if socketcan_unavailable() is None else [])]
    load0 = os.getloadavg()[0]
    rtt: dict[str, dict[str, float]] = {}
    for name in names:
        if name not in BUSES:
            raise SystemExit(f"unknown bus {name!r}; one of {', '.join(BUSES)}")
        rtt[f"{name} (emulated)" if emulated else name] = stats(BUSES[name](a.frames))
    hil = hil_over_remote(a.hil_seconds) if a.hil_seconds > 0 else None
    out = {"frames": a.frames, "emulated": emulated, "load_average": load0,
           "load_average_after": os.getloadavg()[0], "round_trip": rtt,
           "hil_realtime_over_remote": hil}
    if a.json:
        print(json.dumps(out, indent=2))
        return
    print(f"frame round trip ({a.frames} frames, load {load0:.2f}):")
    for label, st in rtt.items():
        print(f"  {label:18s} median {st['median_us']:8.1f} µs  p99 {st['p99_us']:8.1f} µs"
              f"  max {st['max_us']:8.1f} µs")
    if hil is not None:
        print(f"real-time hil over remote, {hil['seconds']:g} s: balanced {hil['balanced']}, "
              f"first trip {hil['first_trip']}, lateness {hil['lateness_us']}, "
              f"latency {hil['latency_us']}")


if __name__ == "__main__":
    main()
