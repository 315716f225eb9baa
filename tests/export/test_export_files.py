"""What ``pendhil export`` does to the files around it (issue 21): an existing file is
replaced only with ``--force``, ``--out DIR/`` is a directory, a foreign plant FMU is
checked before it is packed, and a device, a read-only place or a full disk is one
``pendhil: error:`` line (exit 2) with nothing left behind. Each case runs the real
command line in a subprocess."""

from __future__ import annotations

import io
import json
import os
import resource
import signal
import stat
import zipfile
from pathlib import Path

import pytest

from helpers.cli import run_cli
from pendhil.fmu import controller_template


def _pendhil(*args: str, env: dict[str, str] | None = None, preexec=None, cwd=None):
    """``pendhil export ARGS`` in a subprocess."""
    return run_cli("export", *args, env=env, preexec_fn=preexec, cwd=cwd)


def _one_error(proc, *words: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-3000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pendhil: error: "), proc.stderr[-3000:]
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


SYSTEM = ("system", "--scenario", "saturation", "--run", "clamping")
CONTROLLER = ("controller", "--scenario", "saturation", "--run", "clamping")


@pytest.mark.parametrize("what", [SYSTEM, CONTROLLER])
def test_an_existing_file_is_replaced_only_with_force(tmp_path, what):
    target = tmp_path / ("p.ssp" if what is SYSTEM else "c.fmu")
    target.write_text("keep me")
    _one_error(_pendhil(*what, "--out", str(target)), str(target), "--force")
    assert target.read_text() == "keep me"
    proc = _pendhil(*what, "--out", str(target), "--force")
    assert proc.returncode == 0, proc.stderr
    assert zipfile.is_zipfile(target)
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no temporaries


@pytest.mark.parametrize(("what", "name"), [(SYSTEM, "pendulum.ssp"),
                                            (CONTROLLER, "StatePIController.fmu")])
def test_out_with_a_trailing_slash_is_a_directory(tmp_path, what, name):
    out = tmp_path / "new" / "dir"
    proc = _pendhil(*what, "--out", f"{out}/")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(out / name)
    assert [p.name for p in out.iterdir()] == [name]  # not DIR/.export-XXXX.ssp
    proc = _pendhil(*what, "--out", str(out))  # an existing directory, without the slash
    _one_error(proc, str(out / name), "exists")


def test_files_get_the_users_umask(tmp_path):
    proc = _pendhil(*SYSTEM, "--out", str(tmp_path / "p.ssp"),
                    preexec=lambda: os.umask(0o022))
    assert proc.returncode == 0, proc.stderr
    assert stat.S_IMODE((tmp_path / "p.ssp").stat().st_mode) == 0o644


def _entry_modes(data: bytes) -> dict[str, int]:
    """name -> permission bits of every file entry of a ZIP archive, nested FMUs too."""
    modes = {}
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        for info in z.infolist():
            if info.is_dir():
                continue
            modes[info.filename] = stat.S_IMODE(info.external_attr >> 16)
            if info.filename.endswith(".fmu"):
                modes.update({f"{info.filename}!{k}": v
                              for k, v in _entry_modes(z.read(info.filename)).items()})
    return modes


def test_the_archives_entries_get_the_users_umask(tmp_path):
    """Every entry pendhil writes into an archive (the SSD, SSVs, SSB, each FMU's
    start_values.txt and design.json) is recorded with 0o666 & ~umask, as the archive
    itself: zipfile's default of 0600 would survive an unzip (it did before). Under umask
    027: 0640 (libraries keep their 0755 from the build)."""
    out = tmp_path / "p.ssp"
    proc = _pendhil("system", "--scenario", "default", "--out", str(out),
                    preexec=lambda: os.umask(0o027))
    assert proc.returncode == 0, proc.stderr
    modes = _entry_modes(out.read_bytes())
    written = {n: m for n, m in modes.items()
               if n.endswith((".ssd", ".ssv", ".ssb", "start_values.txt", "design.json"))}
    # the SSD, three SSVs, the SSB; start_values.txt of three FMUs; the design record
    assert len(written) == 9 and set(written.values()) == {0o640}, written
    outer = {n: m for n, m in modes.items() if "!" not in n}  # the packed FMUs too
    assert set(outer.values()) == {0o640}, outer


@pytest.mark.parametrize("garbage", ["text", "zip", "controller"])
def test_a_foreign_plant_fmu_is_checked_before_it_is_packed(tmp_path, garbage):
    fake = tmp_path / "fake.fmu"
    if garbage == "text":
        fake.write_text("garbage")
        words = ["not an FMU"]
    elif garbage == "zip":
        with zipfile.ZipFile(fake, "w") as z:
            z.writestr("modelDescription.xml", "<fmiModelDescription fmiVersion='2.0'/>")
        words = ["not a valid FMU"]
    else:  # a valid FMU, but not a plant: the connectors are missing
        fake.write_bytes(controller_template().read_bytes())
        words = ["lacks the variables", "'x_dot_start'"]
    out = tmp_path / "p.ssp"
    proc = _pendhil(*SYSTEM, "--out", str(out), env={"PENDHIL_FMU": str(fake)})
    _one_error(proc, "PENDHIL_FMU", *words)
    assert not out.exists()


def test_a_device_is_never_written(tmp_path):
    fifo = tmp_path / "fifo.ssp"
    os.mkfifo(fifo)
    for target in (str(fifo), "/dev/full"):
        if target == "/dev/full" and not Path(target).is_char_device():
            continue
        for force in ((), ("--force",)):
            _one_error(_pendhil(*SYSTEM, "--out", target, *force), target,
                       "not a regular file")
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    assert not Path("/dev/full").exists() or Path("/dev/full").is_char_device()


def test_a_place_that_cannot_be_written_is_one_error_line(tmp_path):
    # /sys refuses new files even to root (a read-only directory would not stop root)
    if os.access("/sys", os.W_OK) and os.geteuid() != 0:
        pytest.skip("/sys is writable here")
    _one_error(_pendhil(*SYSTEM, "--out", "/sys/pendulum.ssp"), "cannot write",
               "/sys/pendulum.ssp")
    blocked = tmp_path / "file"
    blocked.write_text("")
    _one_error(_pendhil(*SYSTEM, "--out", f"{blocked}/x.ssp"), "cannot write")


@pytest.mark.parametrize(("what", "limit"), [(SYSTEM, 100_000), (SYSTEM, 20_000),
                                             (CONTROLLER, 20_000)])
def test_a_full_disk_is_one_error_line_and_leaves_nothing(tmp_path, what, limit):
    """The file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored) fails a write with EFBIG the
    way a full disk fails it with ENOSPC: 100 kB lets the temporary FMUs through and stops
    the archive itself, 20 kB stops the first temporary FMU."""
    def small_files() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    out = tmp_path / ("p.ssp" if what is SYSTEM else "c.fmu")
    _one_error(_pendhil(*what, "--out", str(out), preexec=small_files),
               "cannot write", str(out), "nothing written")
    assert list(tmp_path.iterdir()) == []


def test_system_cli_takes_fmi_and_estimator(tmp_path):
    out = tmp_path / "p.ssp"
    proc = _pendhil("system", "--scenario", "measured-output", "--run", "luenberger",
                    "--fmi", "3", "--estimator", "kalman", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert (doc["fmi"], doc["estimator"]) == (3, "kalman")
    # the wire's quantiser inside: the chamber pressures fed back too
    assert doc["fed_back"] == [["x", "x"], ["theta", "theta"], ["F_a", "F"],
                               ["p_A", "p_A"], ["p_B", "p_B"]]
    assert doc["not_included"] == {} and doc["disturbance"]
    with zipfile.ZipFile(out) as z, \
            zipfile.ZipFile(io.BytesIO(z.read("resources/StatePIController.fmu"))) as c:
        assert b'fmiVersion="3.0"' in c.read("modelDescription.xml")
        # the observer is on: Int32 estimator (config.h: vr_estimator = 212) = 1
        text = c.read("resources/start_values.txt").decode()
        assert "I 212 1 estimator" in text
        assert "I 213 1 sensors" in text  # config.h: vr_sensors = 213, 1 = the wire
    proc = _pendhil("system", "--fmi", "4", "--out", str(tmp_path / "q.ssp"))
    assert proc.returncode == 2 and "--fmi" in proc.stderr
