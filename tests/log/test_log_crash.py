"""Crash safety: what a killed session keeps, relative to what it had recorded.

Wall clock: the child records ``N`` ticks at ~1 kHz, every plant message carrying its tick
number in ``x`` (odd ticks through a tick record, even ones through the per-topic calls),
then stops recording and says so; the test waits until the writer has put all ``N`` on
disk (read from the ``.part`` itself, however long the loaded machine takes) and kills:
the recovered session holds exactly ticks 0 … N−1, nothing missing, nothing invented.

Virtual clock: a real long ``pendhil sim`` / ``pendhil hil --lockstep`` whose recorder
reports each recorded tick's session time into a shared file
(``tests/helpers/crash.py``) is killed with its whole process group (the command and
its writer process) at several moments; ``pendhil log recover`` must give back all but
the last ≤ 1 s of session time the child had recorded, without a gap. No assertion on
how fast anything runs.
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

from helpers import crash  # the kill-and-recover harness, shared with the benchmark
from pendhil import cli
from pendhil.log import LogError, open_session

N_TICKS = 300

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
    for k in range(int(sys.argv[2])):  # odd: one tick record; even: the per-topic calls
        t = rec.now()
        if k % 2:
            tick(t, (float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.0, 1e-3, 0.0, False)
        else:
            rec.plant(t, float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            rec.timing(t, 0.0, 1e-3, 0.0, False)
        time.sleep(0.001)
    print("RECORDED", rec.dropped, flush=True)
    while True:  # alive, recording nothing more, until killed
        time.sleep(0.05)
""")


def _start(tmp_path: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(tmp_path), str(N_TICKS)],
                            stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert proc.stdout is not None
    line = proc.stdout.readline().split()
    assert line and line[0] == "START", line
    line = proc.stdout.readline().split()
    assert line == ["RECORDED", "0"], line  # nothing dropped: all N are in the ring
    return proc


def _wait_on_disk(tmp_path: Path, proc: subprocess.Popen[str]) -> None:
    """Until the ``.part`` holds all N plant messages (the writer flushes every 0.5 s)."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        (part,) = tmp_path.glob("*.mcap.part")
        try:
            if len(open_session(part).topic("plant")) == N_TICKS:
                return
        except LogError:
            pass
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    pytest.fail("the writer did not write the recorded ticks within 60 s")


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


def _check(path: Path) -> None:
    """Exactly the ticks recorded, in order, none missing."""
    p = open_session(path).topic("plant")
    assert np.array_equal(p["x"], np.arange(N_TICKS))
    assert np.all(np.diff(p["t"]) > 0)


def test_sigkill_of_the_whole_session_leaves_a_recoverable_part(tmp_path):
    proc = _start(tmp_path)
    _wait_on_disk(tmp_path, proc)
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
    _check(final)


def test_sigkill_of_the_recorder_only_lets_the_writer_finish(tmp_path):
    proc = _start(tmp_path)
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
    _check(final)


if sys.platform != "linux":  # pragma: no cover
    pytestmark = pytest.mark.skip("process-group kill semantics of Linux")


def test_ctrl_c_of_the_group_does_not_kill_the_writer(tmp_path):
    """SIGINT reaches the whole process group; the writer ignores it, the recording process
    closes (here: KeyboardInterrupt ends it without close → the writer finishes 'aborted')."""
    proc = _start(tmp_path)
    os.killpg(proc.pid, signal.SIGINT)
    _wait(proc)
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob("*.mcap")) and time.monotonic() < deadline:
        time.sleep(0.05)
    (final,) = tmp_path.glob("*.mcap")
    assert open_session(final).status == "aborted"
    _check(final)


# (the 4000 s co-simulation now ends ~4 s after its first tick: the kills come before)
@pytest.mark.parametrize(("mode", "delays"), [("sim", (0.5, 1.5, 2.5)), ("hil", (1.0,))])
def test_killing_the_group_of_a_long_session_loses_at_most_1s_of_session(
        tmp_path, mode, delays):
    """SIGKILL of a long virtual-clock session and its writer at several moments: the
    recovered file ends ≤ 1 s of session time before the last tick the child had recorded
    (the writer used to lag a ring of ~32 s of co-simulation behind), and has no gap."""
    for delay in delays:
        r = crash.kill_once(mode, tmp_path, delay)
        assert r["ticks"] > 0
        assert r["recovered_t"] <= r["produced_t"] + 1e-9, r
        assert r["loss_s"] <= 1.0, r
        (final,) = Path(r["out"]).glob("*.mcap")
        s = open_session(final)
        assert s.status == "recovered"
        t = s.topic("controller")["t"]
        assert np.allclose(np.diff(t), 1e-3)  # every tick up to the cut, at Ts = 1 ms
