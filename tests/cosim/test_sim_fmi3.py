"""``pendhil sim --fmu`` takes an FMI 3.0 plant (pendhil.cosim.fmi3): the FMI 3.0 twin of
the plant, stepped through FmuPlant's fast path, gives the FMI 2.0 plant's outputs bit for
bit (same model.c), so every number of ``pendhil sim --json`` is the same."""

from __future__ import annotations

import json

from helpers.cli import run_cli
from pendhil.cosim.plant import FmuPlant
from pendhil.fmu import FMU_NAME, fmi3_path, fmu_path
from pendhil.plant import PendulumParams


def test_fmi3_plant_steps_like_the_fmi2_one():
    params = PendulumParams(friction="stribeck", td_coupling="consistent")
    start = {"theta": 0.03, "x": 0.01}
    with FmuPlant(params, fmu_path(), start) as p2, \
            FmuPlant(params, fmi3_path(FMU_NAME)[0], start) as p3:
        assert p3.model_description.fmiVersion == "3.0"
        for k in range(3000):
            u = 1.5 * ((k // 150) % 2 * 2 - 1)
            for p in (p2, p3):
                p.set_input(u, 0.5 if k > 1000 else 0.0, 0.0)
                p.step(1e-3)
            assert p3.outputs() == p2.outputs(), k
        assert p3.get("stuck") == p2.get("stuck") and p3.get("m_s") == 0.91
        moved = max(abs(p2.outputs()[0]), abs(p2.outputs()[2]))
        assert moved > 0.01
        p3.reset(params, start)
        p2.reset(params, start)
        p2.step(1e-3)
        p3.step(1e-3)
        assert p3.outputs() == p2.outputs()


def _sim(*args: str) -> dict:
    out = run_cli("sim", "--json", "--no-log", "--no-plot", *args, check=True,
                  timeout=600).stdout
    return json.loads(out)


def test_pendhil_sim_with_the_fmi3_plant_gives_the_same_numbers():
    a = _sim("--scenario", "default")
    b = _sim("--scenario", "default", "--fmu", str(fmi3_path(FMU_NAME)[0]))
    assert a == b
    assert a["balanced"] is True
