"""Scenario files: every shipped one validates; bad keys, types and values are named."""

from __future__ import annotations

import tomllib
from importlib import resources

import pytest

from pendhil.scenario import (
    DEFAULT_SCENARIO,
    ScenarioError,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)

SHIPPED = {"default", "paper-fig6", "paper-fig7", "paper-fig8", "saturation", "friction",
           "measured-output"}


def test_every_shipped_scenario_validates():
    assert SHIPPED <= set(shipped_scenarios())
    assert DEFAULT_SCENARIO in SHIPPED
    for name in shipped_scenarios():
        sc = load_scenario(name)
        assert sc.name == name and sc.description and sc.runs
        assert sc.ts == 1e-3
        text = resources.files("pendhil.scenario").joinpath("scenarios", f"{name}.toml")
        assert sc.source == text.read_text(encoding="utf-8")


@pytest.mark.parametrize("name, added", [("paper-fig6", -20), ("paper-fig7", None),
                                         ("paper-fig8", -50)])
def test_paper_scenarios_place_the_papers_poles_and_kick_at_8s(name, added):
    """Behaviour, not the TOML: the controller each paper scenario builds puts the discrete
    closed loop (numpy eig of the ZOH loop, an independent computation) at z = e^{p·Ts}
    for the paper's poles (plus the added pole of the state-PI), and the run where the
    paper's assumptions hold starts at θ = 0.01 rad and is kicked by the torque pulse at
    8 s."""
    import numpy as np

    from pendhil.control import discretize
    from pendhil.cosim.session import simulate
    from pendhil.plant import linear_model
    from pendhil.scenario import build_controller, build_run

    sc = load_scenario(name)
    paper = [-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5]
    for run in sc.runs:
        _, g = build_controller(run, sc.ts)
        A, B, _ = linear_model(run.plant)
        Ad, Bd = discretize(A, B, sc.ts)
        if added is None:
            M = Ad - Bd @ np.array(g["K"]).reshape(1, 6)
            poles = paper
        else:
            M = np.zeros((7, 7))
            M[:6, :6] = Ad + Bd @ np.array(g["Kp"]).reshape(1, 6)
            M[:6, 6] = Bd[:, 0]
            M[6, :6] = sc.ts * np.array(g["KI"])
            M[6, 6] = 1.0
            poles = paper + [added]
        want = np.sort_complex(np.exp(np.array(poles, dtype=complex) * sc.ts))
        got = np.sort_complex(np.linalg.eigvals(M))
        assert np.allclose(got, want, atol=2e-4), (run.label, got, want)
    ideal = next(r for r in sc.runs if r.label == "viscous, long rail")
    res = simulate(build_run(sc, ideal))
    assert res.status == "ok"
    assert res.X[0, 2] == pytest.approx(0.01)
    before = np.max(np.abs(res.X[(res.t > 7.5) & (res.t < 8.0), 2]))
    after = np.max(np.abs(res.X[(res.t > 8.0) & (res.t < 9.0), 2]))
    assert after > 5 * before and after > 5e-3


def test_saturation_has_one_run_per_antiwindup_mode():
    sc = load_scenario("saturation")
    assert [r.controller.antiwindup for r in sc.runs] == [
        "none", "clamping", "back-calculation", "tracking"]


def test_wire_sensors_take_the_dbc_resolutions(tmp_path):
    from pendhil.can.contract import load_contract

    sc = load_scenario("default")
    run = sc.runs[0]
    assert run.sensors.wire
    c = load_contract()
    e, p = c.encoder, c.pressure
    q_p = p.signals[p.index["PressureA"]].scale
    assert run.sensors.resolution == pytest.approx(
        (e.signals[e.index["Position"]].scale, e.signals[e.index["Angle"]].scale,
         run.plant.A_p * q_p * 2 ** 0.5))
    bad = tmp_path / "noisy.toml"
    bad.write_text('[sensors]\nresolution = "wire"\nnoise = [0, 0, 0.3]\n')
    with pytest.raises(ScenarioError, match="sensors.noise: the wire sensors add no noise"):
        load_scenario(bad)
    bad.write_text('[sensors]\nresolution = "fine"\n')
    with pytest.raises(ScenarioError, match='resolution: must be "wire" or 3 numbers'):
        load_scenario(bad)


def test_errors_name_the_file_as_well_as_the_scenario(tmp_path):
    f = tmp_path / "bad2.toml"
    f.write_text('name = "default"\nduration = -1.0\n')
    with pytest.raises(ScenarioError) as ei:
        load_scenario(f)
    assert "'default'" in str(ei.value) and str(f) in str(ei.value)
    f.write_text("duration = [")
    with pytest.raises(ScenarioError, match="bad2.*not valid TOML"):
        load_scenario(f)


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
