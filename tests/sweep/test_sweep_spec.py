"""Sweep specs and their runs: keys checked, values checked like scenario files, draws
reproducible from the one seed, the base run rebuilt exactly (no FMU runs here)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pendhil.cli import main
from pendhil.cosim.rig import FmuRig
from pendhil.scenario import load_scenario, parse_scenario, shipped_scenarios
from pendhil.sweep import SweepError, load_sweep, resolve, rows, shipped_sweeps
from pendhil.sweep.sampling import base_table, check_rows
from pendhil.sweep.spec import SweepSpec, sweep_from_text

BASE = """
name = "t"
scenario = "default"
seed = 7
samples = 3
[set]
duration = 1.0
"disturbances.0.t" = 0.5
"""


def spec_of(extra: str) -> SweepSpec:
    return sweep_from_text(BASE + extra, name="t")


def test_unknown_key_is_named():
    with pytest.raises(SweepError, match=r"plant\.nope"):
        spec_of('[grid]\n"plant.nope" = [1.0]\n')
    with pytest.raises(SweepError, match=r"random\.plant\.m_s\.low"):
        spec_of('[random]\n"plant.m_s" = { dist = "uniform", high = 1.0 }\n')
    with pytest.raises(SweepError, match=r"disturbances\.3\.t"):
        spec_of('[grid]\n"disturbances.3.t" = [1.0]\n')
    with pytest.raises(SweepError, match="design"):
        spec_of('[grid]\ndesign = ["lqr"]\n')


def test_swept_values_get_the_scenario_checks_naming_the_key():
    spec = spec_of('[grid]\n"controller.antiwindup" = ["clamping", "bogus"]\n')
    with pytest.raises(SweepError, match=r"run 3 .*controller\.antiwindup"):
        check_rows(spec, rows(spec))
    spec = spec_of('[grid]\n"plant.m_s" = [0.9, -1.0]\n')
    with pytest.raises(SweepError, match=r"m_s must be > 0"):
        check_rows(spec, rows(spec))
    spec = spec_of('[grid]\n"sensors.noise.theta" = [1e-4]\n')  # default: wire sensors
    with pytest.raises(SweepError, match=r"sensors\.noise"):
        check_rows(spec, rows(spec))


@pytest.mark.parametrize("name", shipped_scenarios())
def test_base_table_rebuilds_every_run(name):
    sc = load_scenario(name)
    for run in sc.runs:
        spec = sweep_from_text(f'scenario = "{name}"\nrun = "{run.label}"\n', name="b")
        again = parse_scenario(base_table(spec), name="b").runs[0]
        assert again == run


def test_rows_grid_times_samples_with_common_draws_from_the_seed():
    spec = spec_of('[grid]\ndesign = ["integrate:0", "ackermann"]\n'
                   '[random]\n"plant.m_s" = { dist = "uniform", rel = 0.2 }\n'
                   '"initial.x0.theta" = { dist = "normal", mean = 0.01, std = 0.002 }\n')
    rs = rows(spec)
    assert [r.index for r in rs] == list(range(6)) and spec.n_runs == 6
    for s in range(3):  # independent answer: numpy's SeedSequence child s of seed 7
        ss = np.random.SeedSequence(7, spawn_key=(s,))
        rng = np.random.default_rng(ss)
        m_s = 0.91 * rng.uniform(0.8, 1.2)
        th = rng.normal(0.01, 0.002)
        for r in (rs[s], rs[3 + s]):  # the same draws for both designs
            v = dict(r.values)
            assert v["plant.m_s"] == m_s and v["initial.x0.theta"] == th
            assert r.seed == int(ss.generate_state(1)[0])
    assert dict(rs[0].values)["design"] == "integrate:0"
    assert dict(rs[3].values)["design"] == "ackermann"


def test_world_varies_designer_keeps_the_nominal_plant():
    spec = spec_of('[grid]\ndesign = ["ackermann"]\n"plant.m_s" = [1.1]\n'
                   '"initial.x0.theta" = [0.02]\n')
    res = resolve(spec, rows(spec)[0])
    w, d = res.world.runs[0], res.designer.runs[0]
    assert w.plant.m_s == 1.1 and d.plant.m_s == 0.91
    assert w.x0[2] == 0.02
    assert d.controller.type == "state-p" and len(d.controller.poles) == 6
    assert res.design == "ackermann"
    assert res.world.duration == 1.0 and w.disturbances[0].t == 0.5
    actual = sweep_from_text('design_model = "actual"\n' + BASE, name="t")
    assert actual.design_model == "actual"


def test_log_uniform_and_relative_normal_stay_in_their_range():
    spec = sweep_from_text(
        BASE.replace("samples = 3", "samples = 200")
        + '"sensors.resolution" = [0, 0, 0]\n'
        + '[random]\n"sensors.noise.F" = { dist = "log-uniform", low = 0.01, high = 1.0 }\n'
        + '"plant.b" = { dist = "normal", rel = 0.1 }\n', name="t")
    vs = np.array([dict(r.values)["sensors.noise.F"] for r in rows(spec)])
    assert vs.min() >= 0.01 and vs.max() <= 1.0
    assert np.median(np.log10(vs)) == pytest.approx(-1.0, abs=0.25)
    b = np.array([dict(r.values)["plant.b"] for r in rows(spec)])
    assert np.mean(b) == pytest.approx(26.0, rel=0.03)
    res = resolve(spec, rows(spec)[5])
    assert res.world.runs[0].sensors.noise[2] == dict(rows(spec)[5].values)["sensors.noise.F"]
    assert res.world.runs[0].sensors.seed == rows(spec)[5].seed


def test_shipped_robustness_spec_has_over_1000_runs_and_three_designs():
    assert "robustness" in shipped_sweeps()
    spec = load_sweep("robustness")
    assert spec.n_runs >= 1000
    assert spec.grid[0].key == "design"
    assert set(spec.grid[0].values) == {"paper", "integrate:0", "ackermann"}
    check_rows(spec, rows(spec)[:: spec.samples])  # one run per grid point


def test_cli_bad_spec_exits_2_naming_the_key(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text(BASE + '[grid]\n"plant.nope" = [1.0]\n')
    assert main(["sweep", str(p), "--out", str(tmp_path)]) == 2
    assert "plant.nope" in capsys.readouterr().err
    assert not list(tmp_path.glob("*.parquet"))
    assert main(["sweep", "--list", "--json"]) == 0
    assert "robustness" in json.loads(capsys.readouterr().out)["sweeps"]


def test_delay_line_applies_the_command_one_cycle_late():
    from pendhil.cosim.plant import FmuPlant
    from pendhil.cosim.session import DelayedRig

    with FmuPlant() as plant:
        rig = DelayedRig(FmuRig(plant), 2)
        seen = []
        for u in (1.0, 2.0, 3.0, 4.0):
            rig.write(u)
            seen.append(plant.inputs[0])
    assert seen == [0.0, 0.0, 1.0, 2.0]
