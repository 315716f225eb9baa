"""A plant FMU built by another tool: pythonfmu's linear pendulum in mm, degrees and
percent (tests/data/pythonfmu_plant.py), driven by ``pendhil sim --fmu … --map …``.

Independent answer: the same closed loop computed in numpy — the ZOH-discretised eq. 24
and the run's own StatePI block — in SI units. The co-simulation through the FMU, with
its unit conversions both ways, matches it to rounding.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg as sla

from pendhil.cosim.master import map_fmu, prepare, run_plan
from pendhil.plant import PendulumParams, linear_model
from pendhil.scenario import build_controller, load_scenario

HERE = Path(__file__).resolve().parent
DEG = math.pi / 180.0
MAP = (f"u=valve_pct*0.05,x=pos_mm*0.001,x_dot=vel_mm_s*0.001,theta=phi_deg*{DEG!r},"
       f"theta_dot=omega_deg_s*{DEG!r},F=force,F_dot=force_rate")
SCENARIO = """
name = "linear-pythonfmu"
description = "state-PI on pythonfmu's linear plant"
duration = 2.0
ts = 0.001
[plant]
friction = "viscous"
td_coupling = "consistent"
[initial]
x0 = [0.0, 0.0, 0.01, 0.0, 0.0, 0.0]
[controller]
type = "state-pi"
poles = ["-9+6j", "-9-6j", "-3+4.5j", "-3-4.5j", -15, -15, -50]
member = "integrate:0"
design = "discrete"
"""


@pytest.fixture(scope="module")
def pythonfmu_plant(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("pythonfmu")  # the other tool that builds the FMU
    out = tmp_path_factory.mktemp("pythonfmu")
    exe = shutil.which("pythonfmu", path=str(Path(sys.executable).parent))
    assert exe is not None
    subprocess.run([exe, "build", "-f", str(HERE.parent / "data" / "pythonfmu_plant.py"), "-d",
                    str(out)], check=True, capture_output=True)
    return out / "LinearPendulum.fmu"


def test_pythonfmu_plant_matches_the_numpy_loop(pythonfmu_plant: Path,
                                                tmp_path: Path) -> None:
    path = tmp_path / "linear.toml"
    path.write_text(SCENARIO)
    scenario = load_scenario(str(path))
    mapped = map_fmu(pythonfmu_plant, MAP)
    assert set(mapped.missing) == {"F_dist", "tau_dist", "p_A", "p_B", "F_fr"}
    (res,) = run_plan(prepare(scenario, mapped), record=False)
    assert res.status == "ok"
    assert np.isnan(res.outputs[:, 6:]).all()

    A, B, _ = linear_model(PendulumParams(friction="viscous", td_coupling="consistent"))
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B.ravel()
    E = sla.expm(M * scenario.ts)
    block, _ = build_controller(scenario.runs[0], scenario.ts)
    x = np.array(scenario.runs[0].x0)
    X, U = [], []
    for _ in range(len(res.t)):
        u = block.step(tuple(x))
        X.append(x.copy())
        U.append(u)
        x = E[:n, :n] @ x + E[:n, n] * u
    X_ref = np.array(X)
    scale = np.abs(X_ref).max(axis=0)
    dev = np.abs(res.X - X_ref).max(axis=0)
    print("max |FMU loop - numpy loop| / max |x|:", dev / scale)
    assert (dev <= 1e-12 * scale).all(), dev / scale
    np.testing.assert_allclose(res.u, U, rtol=0, atol=1e-9)
    assert abs(res.X[-1, 2]) < 0.2 * abs(res.X[0, 2])  # and the loop does balance it
