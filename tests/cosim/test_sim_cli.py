"""``pendhil sim``: the default main job, --json keys, figure and log, bad input."""

from __future__ import annotations

import json
import re
from pathlib import Path

from pendhil.cli import main

JSON_KEYS = {"balanced", "max_abs_theta", "settling_time", "residual_x", "max_abs_u",
             "time_saturated", "figure", "log"}


def test_default_scenario_balances_and_writes_figure_and_log(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["sim", "--json"]) == 0
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert JSON_KEYS <= set(doc)
    assert doc["balanced"] is True and doc["scenario"] == "default"
    assert doc["max_abs_theta"] < 0.05 and abs(doc["residual_x"]) < 1e-3
    assert doc["max_abs_u"] <= 2.61 and doc["time_saturated"] == 0.0
    logs = tmp_path / "logs"  # the default place for sessions and the figure
    assert (logs / doc["log"].split("/")[-1]).is_file()
    png = logs / doc["figure"].split("/")[-1]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_text_summary_and_scenario_file(tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text("""
name = "short"
duration = 0.3
[plant]
friction = "viscous"
[initial]
x0 = [0, 0, 0.002, 0, 0, 0]
[controller]
member = "integrate:0"
poles = ["-9+6j", "-9-6j", "-3+4.5j", "-3-4.5j", -15, -15, -50]
[[runs]]
label = "clamping"
[[runs]]
label = "no limit handling"
controller = { antiwindup = "none" }
""")
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path / "o")]) == 0
    out, _ = capsys.readouterr()
    assert "scenario short" in out and "clamping" in out and "no limit handling" in out
    assert "figure:" in out and "log:" in out
    assert len(list((tmp_path / "o").glob("*.mcap"))) == 2


def test_bad_scenario_exits_2_naming_the_key(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("duration = 1.0\n[controller]\nantiwindup = 'maybe'\n")
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path)]) == 2
    _, err = capsys.readouterr()
    assert "pendhil: error:" in err and "controller.antiwindup" in err
    assert list(tmp_path.glob("*.mcap*")) == []


def test_list_scenarios(capsys):
    assert main(["sim", "--list", "--json"]) == 0
    names = json.loads(capsys.readouterr().out)["scenarios"]
    assert {"default", "paper-fig6", "saturation", "measured-output"} <= set(names)


TWO_RUNS = """
name = "two"
duration = 0.3
[plant]
friction = "viscous"
[initial]
x0 = [0, 0, 0.002, 0, 0, 0]
[controller]
member = "integrate:0"
poles = ["-9+6j", "-9-6j", "-3+4.5j", "-3-4.5j", -15, -15, -50]
[[runs]]
label = "clamping"
[[runs]]
label = "no limit handling"
controller = { antiwindup = "none" }
"""

FALLS = """
name = "falls"
duration = 0.6
[plant]
friction = "viscous"
[initial]
x0 = [0, 0, 0.9, 0, 0, 0]
[controller]
member = "integrate:0"
poles = ["-9+6j", "-9-6j", "-3+4.5j", "-3-4.5j", -15, -15, -50]
"""


def test_multi_run_json_lists_every_session_and_one_figure_named_after_the_scenario(
        tmp_path, capsys):
    path = tmp_path / "two.toml"
    path.write_text(TWO_RUNS)
    out_dir = tmp_path / "o"
    assert main(["sim", "--scenario", str(path), "--out", str(out_dir), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    sessions = sorted(str(p) for p in out_dir.glob("*.mcap"))
    assert len(sessions) == 2
    assert sorted(r["log"] for r in doc["runs"]) == sessions
    assert sorted(doc["logs"]) == sessions
    assert doc["log"] == doc["runs"][0]["log"] and doc["run"] == "clamping"  # run 1 on top
    pngs = list(out_dir.glob("*.png"))
    assert [p.name for p in pngs] == [doc["figure"].split("/")[-1]]
    assert pngs[0].name.endswith("-two.png") and "clamping" not in pngs[0].name


def test_a_fall_is_a_result_unless_strict(tmp_path, capsys):
    path = tmp_path / "falls.toml"
    path.write_text(FALLS)
    base = ["sim", "--scenario", str(path), "--out", str(tmp_path), "--no-log", "--no-plot"]
    assert main(base) == 0
    assert "fell" in capsys.readouterr().out
    assert main([*base, "--strict"]) == 1
    assert "fell" in capsys.readouterr().out


def test_unwritable_out_is_a_named_error_before_running(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["sim", "--out", str(blocker / "sub"), "--no-log"]) == 2
    out, err = capsys.readouterr()
    assert "pendhil: error:" in err and str(blocker / "sub") in err and "Traceback" not in err


def test_figure_that_cannot_be_written_comes_after_the_summary(tmp_path, capsys,
                                                               monkeypatch):
    from pendhil.commands import sim

    path = tmp_path / "falls.toml"
    path.write_text(FALLS)
    (tmp_path / "falls.png").mkdir()  # the figure's path is taken by a directory
    monkeypatch.setattr(sim, "figure_path", lambda *_a, **_k: tmp_path / "falls.png")
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path), "--no-log"]) == 2
    out, err = capsys.readouterr()
    assert "scenario falls" in out and "max_abs_theta" in out  # nothing lost
    assert "cannot write figure" in err and "falls.png" in err
    assert main(["sim", "--scenario", str(path), "--out", str(tmp_path), "--no-log",
                 "--json"]) == 2
    out, err = capsys.readouterr()
    doc = json.loads(out)
    assert doc["figure"] is None and "falls.png" in doc["figure_error"]
    assert doc["balanced"] is False


def test_list_wraps_descriptions_at_word_boundaries(capsys):
    from pendhil.scenario import load_scenario

    assert main(["sim", "--list"]) == 0
    out = capsys.readouterr().out
    desc = " ".join(load_scenario("default").description.split())
    words = " ".join(out.split())
    assert desc in words  # the whole description, every word intact
    assert max(len(line) for line in out.splitlines()) <= 100


def test_ctrl_c_keeps_the_recorded_session_and_names_it(tmp_path, capsys, monkeypatch):
    """Ctrl-C in the middle of a run: exit 130, the session up to the interrupt is saved
    as a complete file with status "interrupted" and the reason, and stderr names it."""
    from pendhil.commands.sim import StepCount
    from pendhil.log import open_session

    calls = {"n": 0}
    real_update = StepCount.update  # the progress off a terminal (pytest's stderr)

    def update(self, n=1):
        calls["n"] += 1
        if calls["n"] == 20:  # 2000 steps = 2 s of session time
            raise KeyboardInterrupt
        return real_update(self, n)

    monkeypatch.setattr(StepCount, "update", update)
    rc = main(["sim", "--out", str(tmp_path), "--no-plot"])
    assert rc == 130
    err = capsys.readouterr().err
    (path,) = tmp_path.glob("*.mcap")
    assert "pendhil: interrupted" in err and f"session saved (interrupted): {path}" in err
    s = open_session(path)
    assert s.complete and s.status == "interrupted"
    assert "Ctrl-C" in s.end["counts"]["reason"]
    t = s.topic("plant").t
    assert t[0] == 0.0 and 1.9 < t[-1] < 2.1  # everything up to the interrupt
    assert any("ended early" in e["message"] for e in s.events())


def test_no_log_figures_never_overwrite(tmp_path, capsys):
    """Without sessions the figure is <time>-<scenario>.png, and a second run in the
    same second gets -1 rather than overwriting the first."""
    sc = tmp_path / "short.toml"
    sc.write_text('name = "short"\nduration = 0.05\n')
    figs = []
    for _ in range(2):
        assert main(["sim", "--scenario", str(sc), "--out", str(tmp_path), "--no-log",
                     "--json"]) == 0
        figs.append(json.loads(capsys.readouterr().out)["figure"])
    assert figs[0] != figs[1]
    assert all(re.fullmatch(r"\d{8}-\d{6}-short(-1)?\.png", Path(f).name) for f in figs)
    assert len(list(tmp_path.glob("*.png"))) == 2
