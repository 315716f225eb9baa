"""Crash safety: a recording process killed with SIGKILL loses at most ~1 s.

The child records at ~1 kHz on the wall clock; every plant message carries its tick number
in ``x`` (odd ticks through a tick record, even ones through the per-topic calls), so the
test checks there is no gap and that the last message kept is at most 1 s older than the
kill.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from pendhil import cli
from pendhil.log import open_session

CHILD = textwrap.dedent("""
    import faulthandler, signal, sys, time
    faulthandler.register(signal.SIGUSR1)  # the test asks for our stack if we hang
    # Ctrl-C as in a terminal, even when the test runs with SIGINT ignored (a background
    # job of a non-interactive shell inherits SIG_IGN, and Python then keeps it)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from pendhil.log import Recorder
    rec = Recorder.create(sys.argv[1], scenario="crash", clock="wall")
    tick = rec.tick_writer("plant", "timing")
    print("START", rec.start_ns, flush=True)
    k = 0
    while True:  # odd ticks: one tick record; even ticks: the per-topic calls
        t = rec.now()
        if k % 2:
            tick(t, (float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0, 1e-3, 0.0, False)
        else:
            rec.plant(t, float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            rec.timing(t, 0.0, 1e-3, 0.0, False)
        k += 1
        time.sleep(0.001)
""")


def _start(tmp_path: Path) -> tuple[subprocess.Popen[str], int]:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path)],
                            stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert proc.stdout is not None
    line = proc.stdout.readline().split()
    assert line and line[0] == "START", line
    return proc, int(line[1])


def _wait(proc: subprocess.Popen[str]) -> None:
    """Wait for the child to end; if it hangs, its stack goes to the captured stderr
    (faulthandler) before it is killed and the test fails saying so."""
    try:
        proc.wait(timeout=60)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("the recording process did not end within 60 s (stack on stderr)")


def _check(path: Path, start_ns: int, kill_ns: int) -> None:
    s = open_session(path)
    p = s.topic("plant")
    assert len(p) > 500
    assert np.array_equal(p["x"], np.arange(len(p)))  # nothing missing before the cut
    t_kill = (kill_ns - start_ns) / 1e9
    assert p["t"][-1] >= t_kill - 1.0, (p["t"][-1], t_kill)
    assert p["t"][-1] <= t_kill + 0.05


def test_sigkill_of_the_whole_session_leaves_a_recoverable_part(tmp_path):
    proc, start_ns = _start(tmp_path)
    time.sleep(1.8)
    kill_ns = time.time_ns()
    os.killpg(proc.pid, signal.SIGKILL)  # the recorder and its writer process
    _wait(proc)
    time.sleep(0.1)
    (part,) = tmp_path.glob("*.mcap.part")
    assert not list(tmp_path.glob("*.mcap"))
    # the reader opens the .part transparently …
    assert open_session(part).status == "incomplete"
    # … and `pendhil log recover` turns it into a complete file
    assert cli.main(["log", "recover", str(part)]) == 0
    (final,) = tmp_path.glob("*.mcap")
    s = open_session(final)
    assert s.complete and s.status == "recovered"
    _check(final, start_ns, kill_ns)


def test_sigkill_of_the_recorder_only_lets_the_writer_finish(tmp_path):
    proc, start_ns = _start(tmp_path)
    time.sleep(1.5)
    kill_ns = time.time_ns()
    os.kill(proc.pid, signal.SIGKILL)  # the writer process survives and notices
    _wait(proc)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("*.mcap")) and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        (final,) = tmp_path.glob("*.mcap")
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # never leave a writer behind
        except ProcessLookupError:
            pass
    s = open_session(final)
    assert s.complete and s.status == "aborted"
    _check(final, start_ns, kill_ns)


if sys.platform != "linux":  # pragma: no cover
    pytestmark = pytest.mark.skip("process-group kill semantics of Linux")


def test_ctrl_c_of_the_group_does_not_kill_the_writer(tmp_path):
    """SIGINT reaches the whole process group; the writer ignores it, the recording process
    closes (here: KeyboardInterrupt ends it without close → the writer finishes 'aborted')."""
    proc, start_ns = _start(tmp_path)
    time.sleep(1.0)
    kill_ns = time.time_ns()
    os.killpg(proc.pid, signal.SIGINT)
    _wait(proc)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("*.mcap")) and time.monotonic() < deadline:
        time.sleep(0.05)
    (final,) = tmp_path.glob("*.mcap")
    assert open_session(final).status == "aborted"
    _check(final, start_ns, kill_ns)
