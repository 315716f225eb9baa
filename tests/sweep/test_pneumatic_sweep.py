"""Sweep keys of the pneumatic actuator: its parameters and the actuator itself as axes,
checked like scenario keys; the shipped pneumatic sweeps."""

from __future__ import annotations

import pytest

from pendhil.sweep import SweepError, load_sweep, resolve, rows
from pendhil.sweep.sampling import check_rows
from pendhil.sweep.spec import sweep_from_text

BASE = 'scenario = "pneumatic"\nseed = 3\n[set]\nduration = 1.0\n"disturbances.0.t" = 0.5\n'


def test_shipped_pneumatic_sweeps_vary_supply_volume_valve_and_friction():
    for name, model in (("pneumatic", "nominal"), ("pneumatic-actual", "actual")):
        spec = load_sweep(name)
        assert spec.n_runs == 72 and spec.design_model == model
        assert spec.keys == ("plant.p_s", "plant.V_dead", "plant.C_valve", "plant.friction")
        assert spec.run.plant.actuator == "pneumatic"


def test_actuator_and_its_parameters_are_axes():
    spec = sweep_from_text(BASE + '[grid]\n"plant.actuator" = ["paper", "pneumatic"]\n'
                           '"plant.V_dead" = [5e-6, 2e-4]\n', name="t")
    all_rows = rows(spec)
    check_rows(spec, all_rows)
    seen = set()
    for row in all_rows:
        res = resolve(spec, row)
        w, d = res.world.runs[0], res.designer.runs[0]
        seen.add((w.plant.actuator, w.plant.V_dead))
        assert d.plant.V_dead == 5e-6 and d.plant.actuator == "pneumatic"  # nominal design
    assert seen == {(a, v) for a in ("paper", "pneumatic") for v in (5e-6, 2e-4)}


@pytest.mark.parametrize(("axis", "named"), [
    ('"plant.actuator" = ["hydraulic"]', "actuator"),
    ('"plant.b_cr" = [0.3, 1.5]', "b_cr"),
    ('"plant.V_dead" = [-1e-6]', "V_dead"),
    ('"plant.p_s" = [0.9e5]', "p_s"),
    ('"plant.omega_v" = [0.0]', "omega_v"),
])
def test_bad_values_are_named(axis, named):
    spec = sweep_from_text(BASE + "[grid]\n" + axis + "\n", name="t")
    with pytest.raises(SweepError, match=named):
        check_rows(spec, rows(spec))


def test_actuator_axis_takes_text():
    with pytest.raises(SweepError, match="plant.actuator"):
        sweep_from_text(BASE + '[grid]\n"plant.actuator" = [1]\n', name="t")
