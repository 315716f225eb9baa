"""Issue 21, tracebacks that must be named errors (exit 2) or reported results: a stdout
that cannot encode UTF-8, scenario values of 1e308, an FMU whose archive entries point
outside, a CAN log format whose package is missing."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

from pendhil.fmu import fmu_path


@pytest.mark.parametrize("args, word", [
    (("design",), "-3+/-2j"),  # ± in its output, spelled in ASCII
    (("sim", "--no-plot", "--no-log"), "theta"),  # θ
    (("sim", "--help"), "--scenario"),
    (("sweep", "--list"), "robustness"),
])
def test_a_stdout_that_cannot_encode_utf8_gets_ascii(pendhil, args, word):
    r = pendhil(*args, extra_env={"PYTHONIOENCODING": "ascii"})
    assert r.rc == 0, r.err
    assert "Traceback" not in r.err
    r.out.encode("ascii")  # every character ASCII
    r.err.encode("ascii")
    assert word in r.out


def test_session_commands_with_an_ascii_stdout(pendhil, tmp_path):
    assert pendhil("sim", "--no-plot", "--out", str(tmp_path)).rc == 0
    (session,) = tmp_path.glob("*.mcap")
    for args in (("log", "info", str(session)), ("analyze", str(session)),
                 ("log", "list", "--dir", str(tmp_path))):
        r = pendhil(*args, extra_env={"PYTHONIOENCODING": "ascii"})
        assert r.rc == 0, (args, r.err)
        r.out.encode("ascii")
        assert "Traceback" not in r.err


def test_an_error_on_an_ascii_stderr_is_still_one_line(pendhil):
    r = pendhil("sim", "--scenario", "no-such-θ", extra_env={"PYTHONIOENCODING": "ascii"})
    assert r.rc == 2
    r.one_error("no-such-theta")


@pytest.mark.parametrize("table, key", [
    ("[initial]\nx0 = [1e308, 0, 0, 0, 0, 0]", "initial.x0[0]"),
    ("[initial]\nx0 = [0, 0, 1e308, 0, 0, 0]", "initial.x0[2]"),
    ("[initial]\nx0 = [0, 1e308, 0, 0, 0, 0]", "initial.x0[1]"),
    ("[estimator]\ntype = 'kalman'\nforce_noise = 1e308", "estimator.force_noise"),
    ("[sensors]\nresolution = [1e-5, 1e308, 1e-3]", "sensors.resolution[1]"),
    ("[sensors]\nnoise = [1e308, 0, 0]", "sensors.noise[0]"),
])
def test_scenario_value_of_1e308_is_a_named_range_error(pendhil, tmp_path, table, key):
    p = tmp_path / "big.toml"
    p.write_text(f"duration = 0.5\n{table}\n[[disturbances]]\nkind = 'torque'\nt = 0.1\n"
                 "amplitude = 0.01\n")
    for cmd in (("sim", "--no-plot"), ("hil", "--lockstep")):
        r = pendhil(*cmd, "--scenario", str(p), "--out", str(tmp_path / "o"))
        assert r.rc == 2, (cmd, r.err)
        r.one_error(key, "out of range")
    assert not (tmp_path / "o").exists()  # refused before a session was opened


@pytest.mark.parametrize("entry, why", [("/tmp/pendhil-attack-abs.txt", "is absolute"),
                                        ("..\\pendhil-attack-bs.txt", "backslash"),
                                        ("../../pendhil-attack-dots.txt", "'..'")])
def test_fmu_with_an_entry_outside_its_directory_is_refused(pendhil, tmp_path, entry, why):
    bad = tmp_path / "bad.fmu"
    shutil.copy(fmu_path(), bad)
    with zipfile.ZipFile(bad, "a") as z:
        z.writestr(zipfile.ZipInfo(entry), b"written outside")
    for cmd in (("sim", "--no-plot", "--no-log"),):
        r = pendhil(*cmd, "--fmu", str(bad), cwd=tmp_path)
        assert r.rc == 2
        r.one_error(str(bad), repr(entry), why)
    name = entry.replace("\\", "/").rsplit("/", 1)[-1]
    assert not Path("/tmp", name).exists() and not list(tmp_path.rglob(name))


def test_can_log_mf4_without_asammdf_names_the_formats(pendhil, tmp_path):
    try:
        import asammdf  # noqa: F401
    except ImportError:
        pass
    else:
        pytest.skip("asammdf is installed: .mf4 is written")
    r = pendhil("hil", "--lockstep", "--duration", "0.1", "--out", str(tmp_path / "o"),
                "--can-log", str(tmp_path / "x.mf4"))
    assert r.rc == 2
    line = r.one_error(str(tmp_path / "x.mf4"), "asammdf", ".asc", ".blf", ".log")
    assert ".mf4" not in line.split("formats written here:")[1]
    assert not list(tmp_path.rglob("*.mcap*"))  # refused before the run: no session left
