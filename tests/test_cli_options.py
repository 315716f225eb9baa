"""The command line's common options and helps: -v/-q after the command, -vv, completers,
the examples in --help, ``log list DIR``, ``log export --out DIR``, the sim summary's
cells for a run with nothing to measure."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pytest

from helpers.cli import run_cli
from pendhil.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    d = tmp_path_factory.mktemp("s")
    assert main(["hil", "--lockstep", "--duration", "0.05", "--out", str(d)]) == 0
    return d


def test_verbosity_after_the_command(sessions, capsys):
    """-v/-q before or after the command (and its action) do the same; -vv shows debug
    lines (the command parsed, each session opened)."""
    assert main(["log", "list", str(sessions), "-vv"]) == 0
    err = capsys.readouterr().err
    assert "pendhil: debug: command log" in err and "pendhil: debug: opened " in err
    assert main(["-v", "-v", "log", "list", str(sessions)]) == 0
    assert "pendhil: debug: opened " in capsys.readouterr().err
    assert main(["-v", "log", "list", str(sessions), "-v"]) == 0  # they add up
    assert "pendhil: debug: opened " in capsys.readouterr().err
    assert main(["log", "list", str(sessions), "-v"]) == 0
    assert "debug" not in capsys.readouterr().err
    assert main(["log", "-q", "list", str(sessions)]) == 0
    assert capsys.readouterr().err == ""
    assert main(["log", "list", "--dir", str(sessions), "-q"]) == 0


def test_log_list_dir(sessions, capsys):
    assert main(["log", "list", str(sessions)]) == 0
    out = capsys.readouterr().out
    assert main(["log", "list", "--dir", str(sessions)]) == 0
    assert capsys.readouterr().out == out and ".mcap" in out


def test_log_export_out_dir(sessions, tmp_path, capsys):
    """--out an existing directory (or ending in /): the default name inside it."""
    (session,) = sessions.glob("*.mcap")
    stem = session.name.removesuffix(".mcap")
    for out, where in ((tmp_path, tmp_path), (f"{tmp_path}/new/", tmp_path / "new")):
        assert main(["log", "export", str(session), "--format", "candump", "--out",
                     str(out)]) == 0
        assert (where / f"{stem}.log").is_file()
        assert main(["log", "export", str(session), "--format", "parquet", "--topic",
                     "plant", "--out", str(out)]) == 0
        assert (where / f"{stem}.plant_state.parquet").is_file()
    capsys.readouterr()


def test_help_has_examples():
    r = run_cli("--help")
    assert r.returncode == 0 and "examples:" in r.stdout and "pendhil sim" in r.stdout
    r = run_cli("log", "--help")
    assert "examples:" in r.stdout and "pendhil log export FILE --format" in r.stdout


@pytest.mark.parametrize("line, want", [
    ("pendhil sim --scenario paper-f", "paper-fig6"),
    ("pendhil hil --profile virt", "virtual"),
    ("pendhil hil --fault sil", "silence"),
    ("pendhil log info {dir}/", ".mcap"),
    ("pendhil analyze {dir}/", ".mcap"),
])
def test_completers(sessions, tmp_path, line, want):
    """argcomplete (the completion extra) offers shipped scenarios, bus profiles, fault
    kinds and session files."""
    pytest.importorskip("argcomplete")
    line = line.format(dir=sessions)
    out = tmp_path / "completions"
    env = {"_ARGCOMPLETE": "1", "_ARGCOMPLETE_IFS": "\n", "COMP_LINE": line,
           "COMP_POINT": str(len(line)), "_ARGCOMPLETE_STDOUT_FILENAME": str(out)}
    r = run_cli(env=env)
    assert r.returncode == 0, r.stderr
    got = [w.strip() for w in out.read_text().split("\n") if w.strip()]
    assert any(want in g for g in got), (line, got)
    if want == ".mcap":
        assert all(g.endswith((".mcap", ".mcap.part", "/")) for g in got), got


def test_sim_summary_for_a_run_that_starts_fallen(tmp_path, capsys):
    """A run that starts beyond the fall angle has no response: its cells say "—"."""
    text = (resources.files("pendhil.scenario") / "scenarios" / "default.toml").read_text()
    text = text.replace("x0 = [0.0, 0.0, 0.01,", "x0 = [0.0, 0.0, 1.0,", 1).replace(
        "duration = 8.0", "duration = 0.2", 1).replace("t = 4.0", "t = 0.1", 1)
    path = tmp_path / "fallen.toml"
    path.write_text(text)
    assert main(["sim", "--scenario", str(path), "--no-log", "--no-plot"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("default "))
    cells = row.split()
    assert cells[1] == "fell" and cells[2] == "no"
    assert "None" not in row and cells[3:] == ["—"] * (len(cells) - 3)


def test_an_error_run_is_never_balanced_yes():
    """A run that an FMU error ended was not seen to the end: "—" under balanced, even
    when its metrics (of the part that ran) say balanced."""
    import numpy as np

    from pendhil.commands.sim import _cell
    from pendhil.cosim.session import RunResult

    z = np.zeros(1)
    r = RunResult("r", z, np.zeros((1, 6)), z, z, z, np.zeros(1, dtype=np.int64),
                  np.zeros((1, 9)), None, 2.6, "error", metrics={"balanced": True})
    assert _cell(r, "balanced") == "—"
    r.status = "ok"
    assert _cell(r, "balanced") == "yes"


def test_the_readme_sweep_spec_is_a_valid_spec(tmp_path):
    """The README's sweep spec example parses (every key checked by pendhil.sweep)."""
    import re

    from pendhil.sweep.spec import load_sweep

    text = (ROOT / "README.md").read_text()
    spec = re.search(r"```toml\n(name = \"robustness\".*?)```", text, re.S)
    assert spec is not None
    path = tmp_path / "readme.toml"
    path.write_text(spec.group(1))
    assert load_sweep(path).name == "robustness"
