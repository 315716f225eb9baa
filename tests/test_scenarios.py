"""Scenario files: every shipped one validates; bad keys, types and values are named."""

from __future__ import annotations

import tomllib
from importlib import resources

import pytest

from pendhil.cosim.scenarios import (
    DEFAULT_SCENARIO,
    ScenarioError,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)
from pendhil.plant import PendulumParams

SHIPPED = {"default", "paper-fig6", "paper-fig7", "paper-fig8", "saturation", "friction",
           "measured-output"}


def test_every_shipped_scenario_validates():
    assert SHIPPED <= set(shipped_scenarios())
    assert DEFAULT_SCENARIO in SHIPPED
    for name in shipped_scenarios():
        sc = load_scenario(name)
        assert sc.name == name and sc.description and sc.runs
        assert sc.ts == 1e-3
        text = resources.files("pendhil.cosim").joinpath("scenarios", f"{name}.toml")
        assert sc.source == text.read_text(encoding="utf-8")


def test_paper_scenarios_state_the_paper_setup():
    for name, ctype, added in (("paper-fig6", "state-pi", -20), ("paper-fig7", "state-p", None),
                               ("paper-fig8", "state-pi", -50)):
        sc = load_scenario(name)
        run = sc.runs[0]
        assert run.x0 == (0.0, 0.0, 0.01, 0.0, 0.0, 0.0)
        assert run.controller.type == ctype
        assert run.controller.poles[:6] == (-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5)
        if added is not None:
            assert run.controller.poles[6] == added and run.controller.member == "paper"
        assert run.plant == PendulumParams()  # the nonlinear FMU with its defaults
        (d,) = run.disturbances
        assert (d.kind, d.t) == ("torque", 8.0)
        assert run.u_limit() == pytest.approx(PendulumParams().u_force_limit)


def test_saturation_has_one_run_per_antiwindup_mode():
    sc = load_scenario("saturation")
    assert [r.controller.antiwindup for r in sc.runs] == [
        "none", "clamping", "back-calculation", "tracking"]


def test_runs_override_the_base_tables():
    sc = parse_scenario(tomllib.loads("""
duration = 1.0
[plant]
friction = "viscous"
[controller]
antiwindup = "none"
[[runs]]
label = "a"
[[runs]]
label = "b"
plant = { stroke = 0.4 }
controller = { antiwindup = "tracking", u_limit = 1.5 }
"""), name="t")
    a, b = sc.runs
    assert a.plant.friction == b.plant.friction == "viscous"
    assert a.plant.stroke == 0.25 and b.plant.stroke == 0.4
    assert a.controller.antiwindup == "none" and b.controller.antiwindup == "tracking"
    assert b.u_limit() == 1.5 and sc.steps == 1000


@pytest.mark.parametrize("text, words", [
    ("durration = 3.0", "durration: unknown key"),
    ("duration = 'ten'", "duration: must be a number, got str"),
    ("[controller]\ngane = 1", "controller.gane: unknown key"),
    ("[controller]\nantiwindup = 'sometimes'", "controller.antiwindup: must be one of"),
    ("[controller]\npoles = ['-3+2q']", "controller.poles[0]"),
    ("[controller]\nmember = 'integrate:x'", "controller.member"),
    ("[controller]\nu_limit = 'max'", "controller.u_limit"),
    ("[controller]\nKp = [1, 2, 3]", "controller.Kp: needs 6 values"),
    ("[plant]\nm_s = -1.0", "m_s must be > 0"),
    ("[plant]\nmass = 1.0", "plant.mass: unknown key"),
    ("[initial]\nx0 = [0, 0, 0.01]", "initial.x0: needs 6 values"),
    ("[sensors]\nseed = 1.5", "sensors.seed: must be an integer"),
    ("[[disturbances]]\nkind = 'kick'\nt = 1.0\namplitude = 1.0",
     "disturbances[0].kind: must be one of"),
    ("[[disturbances]]\nkind = 'torque'\namplitude = 1.0", "disturbances[0].t: missing"),
    ("duration = 2.0\n[[disturbances]]\nkind = 'torque'\nt = 5.0\namplitude = 1.0",
     "is not inside the run"),
    ("[[runs]]\nlabel = 'a'\nfoo = 1", "runs[0].foo: unknown key"),
    ("[[runs]]\nlabel = 'a'\n[[runs]]\nlabel = 'a'", "duplicate label"),
    ("[[runs]]\nlabel = 'a'\ncontroller = { type = 'pid' }", "controller.type"),
])
def test_bad_scenarios_name_the_key(tmp_path, text, words):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert words in str(info.value)
    assert "bad" in str(info.value)  # the scenario is named too


def test_unknown_name_and_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ScenarioError, match="unknown scenario 'nope'.*shipped: "):
        load_scenario("nope")
    with pytest.raises(ScenarioError, match="not found"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "broken.toml"
    bad.write_text("duration = = 3")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
