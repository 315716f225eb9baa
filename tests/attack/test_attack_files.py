"""Issue 21, Files: a live session's .part is locked and `log recover` refuses it; only
regular files are opened as sessions; a full disk anywhere in recording is one error line
with the session closed; files get the user's umask."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from helpers.cli import cli_env
from pendhil.log import open_session

LIVE = """
import sys, time
from pendhil.log import Recorder
rec = Recorder.create(sys.argv[1], scenario="live", clock="wall", flush_interval=0.05)
for i in range(2000):
    rec.controller(i * 1e-3, 0.1, 0.1, 0.0, 0)
time.sleep(0.5)  # the first chunks are on disk: a recover would find them
print(rec.part_path, flush=True)
sys.stdin.readline()
for i in range(2000, 4000):
    rec.controller(i * 1e-3, 0.1, 0.1, 0.0, 0)
print(rec.close(), flush=True)
"""


def test_log_recover_refuses_a_session_still_being_recorded(pendhil, tmp_path):
    proc = subprocess.Popen([sys.executable, "-c", LIVE, str(tmp_path)], env=cli_env(),
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdin is not None
        part = Path(proc.stdout.readline().strip())
        assert part.name.endswith(".mcap.part") and part.stat().st_size > 0
        for extra in (["--delete"], []):
            r = pendhil("log", "recover", *extra, str(part))
            assert r.rc == 2
            r.one_error(str(part), "still being recorded")
            assert part.exists()  # not deleted
        assert not list(tmp_path.glob("*-recovered*")) and len(list(tmp_path.iterdir())) == 1
        listed = pendhil("log", "list", "--dir", str(tmp_path), "--json")
        assert json.loads(listed.out)["sessions"][0]["recording"] is True
        proc.stdin.write("\n")
        proc.stdin.flush()
        final = Path(proc.stdout.readline().strip())
    finally:
        proc.communicate(timeout=60)
    assert proc.returncode == 0
    s = open_session(final)
    assert s.complete and len(s.topic("controller")) == 4000  # nothing lost
    assert not part.exists()


@pytest.mark.parametrize("command", [("log", "list", "--dir", "{d}"), ("log", "info", "{f}"),
                                     ("analyze", "{f}"), ("log", "recover", "{f}"),
                                     ("log", "recover", "--delete", "{f}")])
def test_a_fifo_named_like_a_session_is_refused_never_waited_on(pendhil, tmp_path, command):
    fifo = tmp_path / "x.mcap"
    os.mkfifo(fifo)
    args = [a.format(d=tmp_path, f=fifo) for a in command]
    r = pendhil(*args, timeout=30)  # a hang fails here (TimeoutExpired)
    if command[1] == "list":
        assert r.rc == 0 and "unreadable" in r.out
        doc = json.loads(pendhil(*args, "--json", timeout=30).out)
        assert "FIFO" in doc["sessions"][0]["error"]
    else:
        assert r.rc == 2
        r.one_error(str(fifo), "not a regular file", "FIFO")
    assert stat.S_ISFIFO(fifo.stat().st_mode)  # left alone


def test_full_disk_under_can_log_is_one_error_and_the_mcap_is_closed(pendhil, tmp_path,
                                                                     tiny_fs):
    full = tiny_fs("64k")
    out = tmp_path / "logs"
    r = pendhil("hil", "--lockstep", "--duration", "2", "--out", str(out), "--can-log",
                str(full / "x.log"), timeout=300)
    assert r.rc == 2
    r.one_error(str(full / "x.log"), "ENOSPC")
    (mcap,) = out.iterdir()
    assert mcap.name.endswith(".mcap")  # finalised, not a .part
    s = open_session(mcap)
    assert s.complete and s.duration > 1.9  # the whole run is in the session
    assert "x.log" in s.end["counts"]["can_log_error"]


def test_full_disk_under_the_session_itself_is_one_error_and_it_is_closed(pendhil,
                                                                          tiny_fs):
    full = tiny_fs("256k")
    r = pendhil("hil", "--lockstep", "--duration", "3", "--out", str(full), "--can-log",
                str(full / "x.log"), timeout=300)
    assert r.rc == 2
    r.one_error(str(full), "ENOSPC")
    assert "session saved (error)" in r.err
    (mcap,) = full.glob("*.mcap")
    assert not list(full.glob("*.part"))
    s = open_session(mcap)
    assert s.complete and s.status == "error" and s.message_count > 0


def test_full_disk_on_log_export_is_one_error_and_leaves_nothing(pendhil, tmp_path, tiny_fs):
    out = tmp_path / "s"
    assert pendhil("hil", "--lockstep", "--duration", "0.3", "--out", str(out)).rc == 0
    (session,) = out.glob("*.mcap")
    full = tiny_fs("16k")
    for fmt, name, extra in (("candump", "c.log", []), ("ros2", "r.mcap", []),
                             ("parquet", "t.parquet", ["--topic", "plant"]),
                             ("csv", "t.csv", ["--topic", "plant"])):
        r = pendhil("log", "export", str(session), "--format", fmt, "--out",
                    str(full / name), *extra)
        assert r.rc == 2, (fmt, r.err)
        r.one_error(str(full / name), "No space left")
        assert not (full / name).exists()
    assert open_session(session).complete


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_recorded_files_get_the_users_umask(pendhil, tmp_path, umask, mode):
    out = tmp_path / "o"
    r = pendhil("sim", "--no-plot", "--out", str(out), umask=umask)
    assert r.rc == 0, r.err
    sessions = list(out.glob("*.mcap"))
    assert sessions and all(stat.S_IMODE(p.stat().st_mode) == mode for p in sessions)
    part = tmp_path / "cut.mcap.part"
    data = sessions[0].read_bytes()
    part.write_bytes(data[: len(data) // 2])
    r = pendhil("log", "recover", str(part), umask=umask)
    assert r.rc == 0, r.err
    assert stat.S_IMODE((tmp_path / "cut.mcap").stat().st_mode) == mode
