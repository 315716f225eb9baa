"""``pendhil sim``: the default main job, --json keys, figure and log, bad input."""

from __future__ import annotations

import json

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
