"""Issue 21, Sweeps: bounded by the machine, SIGTERM like Ctrl-C, one sweep per --out, a
Dask handshake timeout, bad specs, results paths and metadata, full and read-only disks."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from helpers.cli import cli_cmd, cli_env
from helpers.ports import free_port

BASE = """
scenario = "default"
seed = 3
samples = {samples}
[set]
duration = {duration}
"disturbances.0.t" = 0.1
[grid]
design = ["integrate:0"]
[random]
"plant.m_s" = {{ dist = "uniform", rel = 0.2 }}
[summary]
metrics = ["max_abs_theta"]
"""


def spec(tmp_path: Path, name: str = "s", *, samples: int = 2, duration: float = 0.3,
         extra: str = "") -> Path:
    p = tmp_path / f"{name}.toml"
    p.write_text(BASE.format(samples=samples, duration=duration) + extra)
    return p


def test_workers_are_capped_at_the_runs_and_the_cpus_with_a_note(pendhil, tmp_path):
    r = pendhil("sweep", str(spec(tmp_path, samples=1)), "--out", str(tmp_path / "o"),
                "--workers", "100000", "--json", "--no-plot")
    assert r.rc == 0, r.err
    doc = json.loads(r.out)
    assert doc["workers"] == 1  # one run: one worker, not 100000 forks
    assert "--workers 100000 capped at 1" in r.err


def test_a_billion_samples_is_refused_at_once_naming_the_count(pendhil, tmp_path):
    t0 = time.monotonic()
    r = pendhil("sweep", str(spec(tmp_path, samples=1_000_000_000)), "--out",
                str(tmp_path / "o"), timeout=60)
    assert r.rc == 2
    r.one_error("1000000000 runs", "--max-runs 100000")
    assert time.monotonic() - t0 < 30  # refused from the spec, before any row is built
    assert not (tmp_path / "o").exists()
    r = pendhil("sweep", str(spec(tmp_path, samples=5)), "--out", str(tmp_path / "o"),
                "--max-runs", "4")
    assert r.rc == 2
    r.one_error("5 runs", "--max-runs 4")


def test_dry_run_prints_the_count_and_the_estimate_and_writes_nothing(pendhil, tmp_path):
    r = pendhil("sweep", str(spec(tmp_path, samples=40)), "--out", str(tmp_path / "o"),
                "--dry-run", "--workers", "1", "--json")
    assert r.rc == 0, r.err
    doc = json.loads(r.out)
    assert doc["runs"] == doc["todo"] == 40 and doc["workers"] == 1
    assert doc["per_run_s"] > 0
    assert doc["estimate_s"] == pytest.approx(40 * doc["per_run_s"])
    assert not (tmp_path / "o").exists()
    text = pendhil("sweep", str(spec(tmp_path, samples=40)), "--out", str(tmp_path / "o"),
                   "--dry-run")
    assert text.rc == 0 and "40 run(s)" in text.out and "estimated" in text.out
    big = pendhil("sweep", str(spec(tmp_path, samples=1_000_000_000)), "--dry-run",
                  "--out", str(tmp_path / "o"), timeout=60)
    assert big.rc == 2 and "1000000000 run(s)" in big.out
    big.one_error("--max-runs")


def _children(pid: int) -> set[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return set()
    return {int(x) for x in text.split()}


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    stat = Path(f"/proc/{pid}/stat")
    return not (stat.exists() and stat.read_text().split()[2] == "Z")


LONG_RUNS = 2000


def _start_long_sweep(tmp_path: Path, out: Path, name: str = "long"):
    # more work than a SIGTERM sent at the first written batch can miss (the native loop
    # finished 600 two-second runs before a loaded host signalled), small enough to resume
    p = spec(tmp_path, name, samples=LONG_RUNS, duration=20.0)
    proc = subprocess.Popen(cli_cmd("sweep", str(p), "--out", str(out), "--workers", "2",
                                    "--no-plot"), env=cli_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    parts = out / f"{name}.parts"
    deadline = time.monotonic() + 120
    while not list(parts.glob("part-*.parquet")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no batch written within 120 s"
        time.sleep(0.1)
    return proc, p


@pytest.mark.slow
def test_sigterm_merges_the_parts_ends_the_workers_and_exits_130(pendhil, tmp_path):
    out = tmp_path / "o"
    proc, p = _start_long_sweep(tmp_path, out)
    workers = _children(proc.pid)
    assert workers, "the pool's workers are the sweep's children"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "pendhil: interrupted" in err and "Traceback" not in err
    assert "terminated by SIGTERM" in err and "--resume" in err
    time.sleep(0.2)
    assert not [w for w in workers if _alive(w)], "a pool worker outlived the sweep"
    table = pq.read_table(out / "long.parquet")
    assert 0 < table.num_rows < LONG_RUNS
    assert not (out / "long.parts").exists()  # merged
    r = pendhil("sweep", str(p), "--out", str(out), "--resume", "--json", "--no-plot",
                timeout=300)
    assert r.rc == 0, r.err
    assert json.loads(r.out)["runs"] == LONG_RUNS
    runs = pq.read_table(out / "long.parquet").column("run").to_pylist()
    assert runs == list(range(LONG_RUNS))  # nothing lost, nothing twice


@pytest.mark.slow
def test_two_sweeps_into_one_out_give_one_clear_error(pendhil, tmp_path):
    out = tmp_path / "o"
    proc, p = _start_long_sweep(tmp_path, out)
    try:
        r = pendhil("sweep", str(p), "--out", str(out), "--resume", "--no-plot")
        assert r.rc == 2
        r.one_error(str(out), "another pendhil sweep")
        other = pendhil("sweep", str(spec(tmp_path, "other")), "--out", str(out))
        assert other.rc == 2
        other.one_error("another pendhil sweep")
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=60)
    assert proc.returncode == 130  # the first sweep was not disturbed by the second


def _silent_server(reply: bytes | None) -> tuple[socket.socket, int]:
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    conns: list[socket.socket] = []

    def serve() -> None:
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            conns.append(c)
            if reply is not None:
                try:
                    c.recv(64)
                    c.sendall(reply)
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    return srv, srv.getsockname()[1]


@pytest.mark.parametrize("service", ["silent", "http", "closed"])
def test_scheduler_that_is_not_dask_ends_quickly_with_a_named_error(pendhil, tmp_path,
                                                                     service):
    pytest.importorskip("distributed")
    if service == "closed":
        port = free_port()  # nothing listens there
        srv = None
    else:
        srv, port = _silent_server(None if service == "silent" else
                                   b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    try:
        t0 = time.monotonic()
        r = pendhil("sweep", str(spec(tmp_path)), "--out", str(tmp_path / "o"),
                    "--scheduler", f"tcp://127.0.0.1:{port}", timeout=90)
        took = time.monotonic() - t0
    finally:
        if srv is not None:
            srv.close()
    assert r.rc == 2
    r.one_error(f"--scheduler tcp://127.0.0.1:{port}")
    assert took < (5 if service == "closed" else 30), took
    assert not list((tmp_path / "o").glob("*.parquet"))


def test_unknown_summary_metric_is_named(pendhil, tmp_path):
    p = tmp_path / "m.toml"
    p.write_text(BASE.format(samples=1, duration=0.3).replace('"max_abs_theta"',
                                                             '"no_metric"'))
    r = pendhil("sweep", str(p), "--out", str(tmp_path / "o"))
    assert r.rc == 2
    r.one_error("summary.metrics", "no_metric")


def test_a_key_both_set_and_swept_is_named(pendhil, tmp_path):
    p = tmp_path / "k.toml"
    p.write_text(BASE.format(samples=1, duration=0.3).replace(
        '[grid]\n', '[grid]\nduration = [0.3, 0.4]\n'))
    r = pendhil("sweep", str(p), "--out", str(tmp_path / "o"))
    assert r.rc == 2
    r.one_error("grid.duration", "[set]")


def test_results_path_that_is_a_directory_is_named_before_any_run(pendhil, tmp_path):
    out = tmp_path / "o"
    (out / "s.parquet").mkdir(parents=True)
    t0 = time.monotonic()
    r = pendhil("sweep", str(spec(tmp_path, samples=50)), "--out", str(out))
    assert r.rc == 2
    r.one_error(str(out / "s.parquet"), "not a regular file")
    assert not (out / "s.parts").exists()  # no run ran
    assert time.monotonic() - t0 < 30


def _results(tmp_path: Path, pendhil) -> Path:
    out = tmp_path / "ok"
    r = pendhil("sweep", str(spec(tmp_path)), "--out", str(out), "--no-plot")
    assert r.rc == 0, r.err
    return out / "s.parquet"


@pytest.mark.parametrize("meta", [b"{not json", b'["a list"]', b'{"name": "s"}'])
def test_corrupt_sweep_metadata_is_a_named_error(pendhil, tmp_path, meta):
    good = _results(tmp_path, pendhil)
    table = pq.read_table(good)
    bad = tmp_path / "bad" / "s.parquet"
    bad.parent.mkdir()
    pq.write_table(table.replace_schema_metadata({b"pendhil.sweep": meta}), bad)
    r = pendhil("sim", "--from-sweep", str(bad), "--row", "0", "--no-plot", "--no-log")
    assert r.rc == 2
    r.one_error(str(bad), "metadata is corrupt")
    r = pendhil("sweep", str(spec(tmp_path)), "--out", str(bad.parent), "--resume")
    assert r.rc == 2
    r.one_error(str(bad))


def test_not_a_parquet_file_is_a_named_error(pendhil, tmp_path):
    bad = tmp_path / "s.parquet"
    bad.write_bytes(b"PAR1 garbage")
    r = pendhil("sim", "--from-sweep", str(bad), "--row", "0", "--no-plot", "--no-log")
    assert r.rc == 2
    r.one_error(str(bad))


def test_sweep_on_a_read_only_disk_is_one_named_error(pendhil, tmp_path, tiny_fs):
    ro = tiny_fs("1m", ro=True)
    r = pendhil("sweep", str(spec(tmp_path)), "--out", str(ro))
    assert r.rc == 2
    r.one_error(str(ro), "Read-only file system")
    r = pendhil("sweep", str(spec(tmp_path)), "--out", str(ro / "sub"))
    assert r.rc == 2
    r.one_error(str(ro / "sub"), "EROFS")


def test_sweep_on_a_full_disk_is_one_named_error_and_keeps_the_written_rows(
        pendhil, tmp_path, tiny_fs):
    full = tiny_fs("48k")
    r = pendhil("sweep", str(spec(tmp_path, samples=300)), "--out", str(full),
                "--workers", "1", timeout=300)
    assert r.rc == 2
    line = r.one_error(str(full / "s.parts"), "ENOSPC")
    assert "--resume" in line
    kept = sorted((full / "s.parts").glob("part-*.parquet"))
    assert kept, "the batches written before the disk filled are kept"
    rows = sum(pq.read_table(f).num_rows for f in kept)
    assert rows >= 64 and not list((full / "s.parts").glob(".*.tmp"))
    merged = pa.concat_tables([pq.read_table(f) for f in kept])
    assert sorted(merged.column("run").to_pylist()) == list(range(rows))
