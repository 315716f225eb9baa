"""Scenarios and the design command on the pneumatic actuator: what the gains and the
estimator are designed on, the measurement model, and bad input named at pendhil level."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pendhil.cli import main
from pendhil.design import statepi_gains
from pendhil.plant import PendulumParams, fitted_form, linear_model, parameter_set
from pendhil.scenario import ScenarioError, build_estimator, build_run, load_scenario
from pendhil.scenario import parse_scenario as parse

PNEU = {"plant": {"actuator": "pneumatic", "friction": "viscous"},
        "estimator": {"type": "kalman"}}


def test_pneumatic_scenario_designs_on_the_fitted_form_and_measures_f_a() -> None:
    sc = load_scenario("pneumatic")
    run = sc.runs[0]
    built = build_run(sc, run)
    fit = fitted_form(run.plant)
    eq = run.plant.replace(K_0=fit.K_0, Omega_0=fit.Omega_0, zeta=fit.zeta, T_D=fit.T_D,
                           td_coupling="consistent")
    A, B, _ = linear_model(eq)
    want = statepi_gains(A, B, np.array(run.controller.poles), member="integrate:0",
                         ts=sc.ts)
    assert built.gains["Kp"] == pytest.approx(list(want.Kp), rel=1e-12)
    assert built.gains["model_params"]["T_D"] == fit.T_D
    est = built.estimator
    assert est is not None
    assert list(est.C[2]) == [0, 0, 0, 0, 1, fit.T_D]  # F_a = F + T_D·Ḟ
    assert built.metadata()["plant"]["actuator_index"] == 1


def test_paper_gains_scenario_designs_on_the_appendix() -> None:
    sc = load_scenario("pneumatic-paper-gains")
    built = build_run(sc, sc.runs[0])
    paper = build_run(load_scenario("paper-fig6"), load_scenario("paper-fig6").runs[0])
    assert built.gains["Kp"] == paper.gains["Kp"] and built.gains["KI"] == paper.gains["KI"]
    est = built.estimator
    assert est is not None and est.C[2, 5] == PendulumParams().T_D


def test_paper_actuator_estimator_row_is_the_acting_force() -> None:
    sc = parse({"estimator": {"type": "luenberger"}}, name="t")
    est = build_estimator(sc.runs[0], sc.ts).estimator
    assert est is not None and list(est.C[2]) == [0, 0, 0, 0, 1, 0.037]


def test_true_state_on_the_pneumatic_plant_is_a_named_error() -> None:
    sc = parse({"plant": {"actuator": "pneumatic"}}, name="t")
    with pytest.raises(ScenarioError, match=r"estimator.type = 'none'.*pneumatic"):
        build_run(sc, sc.runs[0])
    # over CAN the wire's Kalman filter replaces it, as for the paper actuator
    assert build_estimator(sc.runs[0], sc.ts, over_can=True).estimator is not None


@pytest.mark.parametrize(("data", "named"), [
    ({"plant": {"actuator": "hydraulic"}}, "actuator"),
    ({"plant": {"set": "nope"}}, "plant.set"),
    ({"plant": {"set": ["paper"]}}, "plant.set"),
    ({"plant": {"actuator": "pneumatic", "b_cr": 1.2}}, "b_cr"),
    ({"plant": {"actuator": "pneumatic", "V_dead": -1e-6}}, "V_dead"),
    ({"plant": {"p_s": 0.5e5}}, "p_s"),
    ({"plant": {"omega_v": 0.0}}, "omega_v"),
    ({"controller": {"model": "mine"}}, "controller.model"),
])
def test_bad_input_is_named(data, named) -> None:
    with pytest.raises(ScenarioError, match=named):
        parse(data, name="t")


def test_parameter_set_then_overrides() -> None:
    sc = parse({"plant": {"set": "zagreb-fsb", "p_s": 8e5}, **{"estimator": PNEU["estimator"]}},
               name="t")
    p = sc.runs[0].plant
    z = parameter_set("zagreb-fsb")
    assert p == z.replace(p_s=8e5)


def test_design_command_reports_the_forms_and_designs_on_the_fit(capsys) -> None:
    rc = main(["design", "--actuator", "pneumatic", "--at", "0.1", "--member", "integrate:0",
               "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    p = parameter_set("paper")
    fit = fitted_form(p, 0.1)
    rep = doc["actuator"]
    assert rep["at"] == 0.1 and rep["paper"]["K_0"] == 62.1
    assert rep["fit"]["Omega_0"] == pytest.approx(fit.Omega_0, rel=1e-12)
    assert rep["closed_form"]["T_D"] == pytest.approx((p.m_s + p.m_p) / p.b)
    eq = p.replace(K_0=fit.K_0, Omega_0=fit.Omega_0, zeta=fit.zeta, T_D=fit.T_D,
                   td_coupling="consistent")
    A, B, _ = linear_model(eq)
    poles = np.array([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5, -20])
    want = statepi_gains(A, B, poles, member="integrate:0")
    assert doc["Kp"] == pytest.approx(list(want.Kp), rel=1e-9)


@pytest.mark.parametrize(("argv", "msg"), [
    (["--at", "0.1"], "--at needs --actuator pneumatic"),
    (["--actuator", "pneumatic", "--at", "0.3"], "inside the stroke"),
    (["--actuator", "pneumatic", "--set", "nope"], "unknown parameter set 'nope'"),
    (["--actuator", "pneumatic", "--plant", "example1"], "needs --plant pendulum"),
])
def test_design_command_bad_input(argv, msg, capsys) -> None:
    assert main(["design", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pendhil: error:") and msg in err


def test_controller_at_designs_from_the_plant_linearised_there() -> None:
    """controller.at = 0.15 m: the gains and the estimator are designed on the paper's
    form fitted to the pneumatic plant's linearisation at x = 0.15 m (stiffer there:
    the chambers differ), not at mid-stroke."""
    sc = parse({**PNEU, "controller": {"member": "integrate:0", "at": 0.15}}, name="t")
    run = sc.runs[0]
    built = build_run(sc, run)
    fit = fitted_form(run.plant, 0.15)
    assert fit.Omega_0 > fitted_form(run.plant).Omega_0
    eq = run.plant.replace(K_0=fit.K_0, Omega_0=fit.Omega_0, zeta=fit.zeta, T_D=fit.T_D,
                           td_coupling="consistent")
    A, B, _ = linear_model(eq)
    want = statepi_gains(A, B, np.array(run.controller.poles), member="integrate:0",
                         ts=sc.ts)
    assert built.gains["Kp"] == pytest.approx(list(want.Kp), rel=1e-12)
    assert built.gains["at"] == 0.15
    assert built.gains["model_params"]["Omega_0"] == fit.Omega_0
    est = built.estimator
    assert est is not None and list(est.C[2]) == [0, 0, 0, 0, 1, fit.T_D]
    msc = parse({**PNEU, "controller": {"member": "integrate:0"}}, name="m")
    mid = build_run(msc, msc.runs[0])
    assert "at" not in mid.gains and mid.gains["Kp"] != built.gains["Kp"]


@pytest.mark.parametrize("controller, plant, msg", [
    ({"at": 0.25}, {}, r"controller\.at: .*inside the stroke"),
    ({"at": -0.3}, {}, r"controller\.at: .*inside the stroke"),
    ({"at": 0.5}, {"stroke": 1.0, "V_0": 1.8e-4}, None),
    ({"at": "mid"}, {}, r"controller\.at"),
    ({"at": 0.1}, {"actuator": "paper"}, r"controller\.at: .*pneumatic"),
    ({"at": 0.1, "model": "paper"}, {}, r"controller\.at: .*pneumatic"),
])
def test_controller_at_is_checked(controller, plant, msg) -> None:
    data = {**PNEU, "plant": {**PNEU["plant"], **plant}, "controller": controller}
    if msg is None:
        assert parse(data, name="t").runs[0].controller.at == 0.5
        return
    with pytest.raises(ScenarioError, match=msg):
        parse(data, name="t")
