"""``pendhil sim --controller fmu``: the controller FMU in place of the Python block.

The FMU is exported on the fly from each run's own block and stepped by the same
co-simulation; its C arithmetic is the Python block's, so every metric of every shipped
scenario (saturation and anti-windup modes, friction, the Kalman and Luenberger
estimators, which stay in Python) is equal exactly, and so are the per-step arrays.
"""

from __future__ import annotations

import contextlib
import io
import json
from typing import Any

import numpy as np
import pytest

from pendhil.cli import main
from pendhil.cosim.master import prepare, run_plan
from pendhil.export.fmu_controller import FmuBlock, fmu_plan
from pendhil.scenario import load_scenario, shipped_scenarios


def _sim(*argv: str) -> dict[str, Any]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        rc = main(["sim", "--json", "--no-log", "--no-plot", *argv])
    assert rc == 0
    doc: dict[str, Any] = json.loads(out.getvalue())
    return doc


@pytest.mark.parametrize("name", shipped_scenarios())
def test_sim_controller_fmu_metrics_equal_python(name: str) -> None:
    py = _sim("--scenario", name)
    fmu = _sim("--scenario", name, "--controller", "fmu")
    assert fmu.pop("controller") == "fmu"
    assert "controller" not in py
    assert fmu == py  # every metric of every run, floats exactly


@pytest.mark.parametrize("name", ["saturation", "measured-output"])
def test_sim_controller_fmu_arrays_equal_python(name: str) -> None:
    scenario = load_scenario(name)
    py = run_plan(prepare(scenario), record=False)
    with fmu_plan(prepare(scenario)) as plan:
        assert all(isinstance(b.block, FmuBlock) for b in plan.runs)
        fm = run_plan(plan, record=False)
    for a, b in zip(py, fm, strict=True):
        assert a.status == b.status
        for field in ("X", "u", "u_req", "flags", "outputs"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field),
                                          err_msg=f"{name}/{a.label}: {field}")
        if a.gains.get("antiwindup") != "tracking":  # tracking: w before the correction
            np.testing.assert_array_equal(a.w, b.w)


def test_fmu_plan_python_is_the_plan() -> None:
    plan = prepare(load_scenario("default"))
    with fmu_plan(plan, "python") as same:
        assert same is plan
