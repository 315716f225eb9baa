"""A disk that cannot take the session: full, read-only; and SIGTERM.

Full disk without root: the child gets ``RLIMIT_FSIZE`` (with SIGXFSZ ignored, a write past
the limit fails with EFBIG, in the command and in its writer process alike; ENOSPC of a
real full disk takes the same path — checked by hand on a 1 MiB tmpfs). Read-only: a
read-only tmpfs mount when the tests run as root (root ignores directory permissions),
else a directory without write permission. Every command must fail with one
``pendhil: error:`` line naming the file and the errno, say what was saved, print no
traceback and leave no debris (no ``.tmpPID``, no empty ``.part``).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from helpers.cli import cli_cmd, cli_env, run_cli
from helpers.scenarios import long_scenario  # the default scenario, 4000 s
from pendhil.log import Recorder, SessionWriteError, open_session

if sys.platform != "linux":  # pragma: no cover
    pytestmark = pytest.mark.skip("RLIMIT_FSIZE and mount semantics of Linux")

LIMIT = 12_000_000  # bytes a file may have in the "full disk" child
LIMITED = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of death, inherited by exec
limit = int(sys.argv[1])
resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
from pendhil import cli
sys.exit(cli.main(sys.argv[2:]))
"""


def _pendhil_limited(limit: int, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-c", LIMITED, str(limit), *args],
                          capture_output=True, text=True, env=cli_env(), timeout=300)


def _error_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.replace("\r", "\n").splitlines()
            if ln.startswith("pendhil: error:")]


def test_full_disk_in_sim_is_one_error_and_the_file_keeps_what_was_saved(tmp_path):
    """The co-simulation stops at the failure with one error naming the file and EFBIG;
    the session is closed with status 'error' and holds a gap-free prefix of the run."""
    scenario = long_scenario(tmp_path)
    out = tmp_path / "logs"
    # above the 8 MiB shared-memory ring (a file too: RLIMIT_FSIZE applies to it)
    r = _pendhil_limited(LIMIT, "sim", "--scenario", str(scenario), "--out", str(out),
                         "--no-plot")
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    (err,) = _error_lines(r.stderr)
    assert "cannot write" in err and ".mcap.part" in err and "Errno 27" in err, err
    (final,) = out.glob("*.mcap")
    assert sorted(p.name for p in out.iterdir()) == [final.name]  # no .part, no .tmp
    assert f"session saved (error): {final}" in r.stderr
    s = open_session(final)
    assert s.complete and s.status == "error"
    assert "Errno 27" in s.end["counts"]["reason"]
    t = s.topic("controller")["t"]
    assert len(t) > 0 and np.allclose(np.diff(t), 1e-3)  # every tick up to the cut
    assert final.stat().st_size <= LIMIT


def test_full_disk_on_recover_fails_cleanly_and_leaves_nothing(tmp_path):
    rec = Recorder.create(tmp_path, scenario="full", clock="virtual")
    for k in range(20000):
        rec.plant(k * 1e-3, float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    part = rec.part_path
    rec.close()
    # the closed file, cut in the middle: a .part as a crash leaves it
    (final,) = tmp_path.glob("*.mcap")
    data = final.read_bytes()
    final.unlink()
    part.write_bytes(data[: len(data) * 2 // 3])
    before = sorted(p.name for p in tmp_path.iterdir())
    r = _pendhil_limited(len(data) // 3, "log", "recover", str(part))
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    (err,) = _error_lines(r.stderr)
    assert "Errno 27" in err and "left untouched" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no .tmpPID
    assert part.read_bytes() == data[: len(data) * 2 // 3]


@pytest.fixture
def read_only_dir(tmp_path: Path) -> Iterator[Path]:
    """A directory nothing can be written into (holding one file written before)."""
    d = tmp_path / "ro"
    d.mkdir()
    if os.geteuid() != 0:
        d.chmod(0o555)
        yield d
        d.chmod(0o755)
        return
    if shutil.which("mount") is None:
        pytest.skip("root without mount: no way to make a read-only directory")
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(d)]).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        yield d
    finally:
        subprocess.run(["umount", str(d)], check=False)


def _make_read_only(d: Path) -> None:
    if os.geteuid() == 0:
        subprocess.run(["mount", "-o", "remount,ro", str(d)], check=True)
    else:
        d.chmod(0o555)


def test_read_only_directory_every_command_one_error_no_debris(read_only_dir, tmp_path):
    d = read_only_dir
    if os.geteuid() == 0:  # write a .part first, then make the filesystem read-only
        rec = Recorder.create(d, scenario="ro", clock="virtual")
        for k in range(3000):
            rec.plant(k * 1e-3, float(k), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        rec.close()
        (final,) = d.glob("*.mcap")
        data = final.read_bytes()
        final.unlink()
        part = d / "cut.mcap.part"
        part.write_bytes(data[: len(data) // 2])
        _make_read_only(d)
    before = sorted(p.name for p in d.iterdir())
    with pytest.raises(SessionWriteError, match=r"cannot create a session file in .*Errno"):
        Recorder.create(d, scenario="ro")
    cmds = [["hil", "--lockstep", "--duration", "0.2", "--out", str(d)]]
    if os.geteuid() == 0:
        cmds.append(["log", "recover", str(part)])
    for cmd in cmds:
        r = run_cli(*cmd)
        assert r.returncode == 2, (cmd, r.stderr)
        assert "Traceback" not in r.stderr
        (err,) = _error_lines(r.stderr)
        assert str(d) in err and "Errno" in err, err
    assert sorted(p.name for p in d.iterdir()) == before


def _sim_child(out: Path, scenario: Path) -> subprocess.Popen[str]:
    return subprocess.Popen(cli_cmd("sim", "--scenario", str(scenario), "--out", str(out),
                                    "--no-plot"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, env=cli_env())


def _sigterm_sim(out: Path, scenario: Path, size: int, group: bool = False,
                 poll: float = 0.05) -> tuple[int, str]:
    """A long co-simulation into ``out``, sent SIGTERM (its process group's with
    ``group``) once its session file holds ``size`` bytes; (exit status, stderr)."""
    proc = _sim_child(out, scenario)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # until the writer has put ticks on disk
            parts = list(out.glob("*.mcap.part"))
            if parts and parts[0].stat().st_size > size:
                break
            time.sleep(poll)
        (os.killpg if group else os.kill)(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return proc.returncode, err


@pytest.mark.parametrize("target", ["group", "command"])
def test_sigterm_ends_a_session_like_ctrl_c(tmp_path, target):
    """SIGTERM to the process group (as a service manager sends it) or to the command
    alone: status 'interrupted' with the reason, the path printed, exit 130."""
    out = tmp_path / "logs"
    rc, err = _sigterm_sim(out, long_scenario(tmp_path), 200_000, group=target == "group")
    assert rc == 130, err
    assert "Traceback" not in err
    (final,) = out.glob("*.mcap")
    assert not list(out.glob("*.part"))
    assert f"session saved (interrupted): {final}" in err
    s = open_session(final)
    assert s.complete and s.status == "interrupted"
    assert s.end["counts"]["reason"] == "terminated by SIGTERM"


def test_sigterm_at_any_moment_of_the_chunk_writing_closes_the_session(tmp_path):
    """SIGTERMs landing at scattered moments of a co-simulation whose chunks the writer
    thread compresses (a signal between the thread's answer and its bookkeeping once left
    the session unclosable, 1 in 15): every session is closed, status 'interrupted'."""
    scenario = long_scenario(tmp_path)
    rng = np.random.default_rng(19)
    for k in range(8):
        out = tmp_path / f"logs{k}"
        rc, err = _sigterm_sim(out, scenario, int(rng.integers(100_000, 2_000_000)),
                               poll=0.002)
        assert rc == 130, err
        (final,) = out.glob("*.mcap")
        assert open_session(final).status == "interrupted", err


def test_a_record_cut_in_half_does_not_hang_the_close(tmp_path):
    """A ticket taken but its slot never written (a signal's exception between the two)
    used to leave the writer waiting at it forever, the close record behind it unread."""
    rec = Recorder.create(tmp_path, scenario="hole", clock="virtual")
    rec.plant(0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    next(rec._producer.tickets)  # what an exception right after taking a ticket leaves
    rec.plant(0.001, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    path = rec.close(timeout=20)
    s = open_session(path)
    assert s.complete and list(s.topic("plant")["x"]) == [1.0, 2.0]
