"""What an engineer sees with ``candump vcan0`` while ``pendhil hil --profile vcan0`` runs
in another process: exactly the DBC's frame IDs, each at the DBC's GenMsgCycleTime.

The bus monitor is Debian's ``candump`` (can-utils), the expected IDs and cycle times come
from the DBC through cantools; neither is our code. Lock-step runs in virtual time, so a
cycle time is checked by counting, not timing: every frame is given the index of the
control cycle it belongs to (the number of ValveCmd frames before it), and the frames of
one ID must sit exactly ``GenMsgCycleTime / ts`` cycles apart.

Runs in the vcan tier (``pytest -m vcan``; CI boots a VM with vcan0 where the host has no
SocketCAN); skipped elsewhere with the reason.
"""

from __future__ import annotations

import json
import queue
import re
import shutil
import subprocess
import threading
import time
from pathlib import Path

import can
import cantools
import pytest

from helpers.cli import run_cli
from pendhil.can.profiles import socketcan_unavailable

pytestmark = pytest.mark.vcan

DBC = Path(__file__).parents[2] / "drivers" / "pendulum.dbc"
#: frames the test itself sends to mark the start and the end of the run in candump's
#: output (IDs the DBC does not use)
MARK_START, MARK_END = 0x7F0, 0x7F1
#: one line of ``candump -L``: "(1702752000.123456) vcan0 100#AF10A861"
LINE = re.compile(r"^\((\d+\.\d+)\) (\S+) ([0-9A-F]{3})#([0-9A-F]*)$")


def _need_vcan0_and_candump() -> None:
    reason = socketcan_unavailable()
    if reason:
        pytest.skip(f"socketcan on vcan0 unavailable: {reason}")
    if shutil.which("candump") is None:
        pytest.skip("no candump (Debian package can-utils)")


class Candump:
    """``candump -L vcan0`` in its own process; its lines are read by a thread."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen(["candump", "-L", "vcan0"], stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, bufsize=1)
        self.lines: queue.Queue[str] = queue.Queue()
        self.seen: list[tuple[int, str]] = []  # (ID, data hex) in the order received
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_for(self, bus: can.BusABC, can_id: int, timeout: float = 30.0) -> None:
        """Sends ``can_id`` on ``bus`` (again every 0.5 s) until candump printed it;
        every line before it is kept in :attr:`seen`."""
        deadline = time.monotonic() + timeout
        resend = 0.0
        while time.monotonic() < deadline:
            if time.monotonic() >= resend:
                bus.send(can.Message(arbitration_id=can_id, data=b"\x01",
                                     is_extended_id=False))
                resend = time.monotonic() + 0.5
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                continue
            m = LINE.match(line)
            assert m is not None, f"candump printed an unexpected line: {line!r}"
            assert m.group(2) == "vcan0"
            frame_id = int(m.group(3), 16)
            if frame_id == can_id:
                return
            self.seen.append((frame_id, m.group(4)))
        pytest.fail(f"candump did not print frame {can_id:#x} within {timeout} s "
                    f"(exit code {self.proc.poll()})")

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def test_candump_sees_the_dbc_frames_at_their_cycle_times_from_another_process():
    _need_vcan0_and_candump()
    db = cantools.database.load_file(str(DBC))
    by_id = {m.frame_id: m for m in db.messages}
    valve = db.get_message_by_name("ValveCmd").frame_id
    sync = db.get_message_by_name("FreshnessSync").frame_id
    dump = Candump()
    mark = can.Bus(interface="socketcan", channel="vcan0")
    try:
        dump.wait_for(mark, MARK_START)   # candump is listening
        dump.seen.clear()
        proc = run_cli("hil", "--profile", "vcan0", "--lockstep", "--duration", "0.5",
                       "--no-log", "--json", timeout=900)
        assert proc.returncode == 0, proc.stderr
        dump.wait_for(mark, MARK_END)     # everything the run sent has been printed
    finally:
        mark.shutdown()
        dump.close()
    run = json.loads(proc.stdout)
    assert run["balanced"] and run["safety_events"] == [], run
    ts_ms = run["ts"] * 1e3
    frames = dump.seen
    assert {i for i, _ in frames} == set(by_id), sorted(hex(i) for i, _ in frames)
    # the cycle index of every frame: how many ValveCmd frames came before it
    at: dict[int, list[int]] = {i: [] for i in by_id}
    cycle = 0
    for frame_id, data in frames:
        assert len(data) == 2 * by_id[frame_id].length, (hex(frame_id), data)
        at[frame_id].append(cycle)
        cycle += frame_id == valve
    n_cycles = round(0.5 / run["ts"])
    # one valve frame per cycle, and the session's last word: one SAFE frame at its end
    assert len(at[valve]) == n_cycles + 1
    last_valve = [d for i, d in frames if i == valve][-1]
    assert int(last_valve[2:4], 16) & 0x10 == 0  # Enable = 0
    # the freshness epoch once, before the first command (on event: no cycle time)
    assert at.pop(sync) == [0] and frames.index(next(f for f in frames if f[0] == sync)) < \
        frames.index(next(f for f in frames if f[0] == valve))
    for frame_id, cycles in at.items():
        msg = by_id[frame_id]
        period = msg.cycle_time / ts_ms          # GenMsgCycleTime in control cycles
        assert period == int(period) and period >= 1, (msg.name, msg.cycle_time, ts_ms)
        steps = {b - a for a, b in zip(cycles, cycles[1:], strict=False)}
        assert steps == {int(period)}, (msg.name, sorted(steps))
        # from the first cycle to the last: n_cycles / period frames (+1 for the rig's
        # frames, which the rig also sends once before the first command)
        assert len(cycles) in (n_cycles // int(period), n_cycles // int(period) + 1), \
            (msg.name, len(cycles))
