"""The FMI 3.0 twins of both FMUs: the same model.c through the FMI 3.0 glue (fmu/src/fmi3*.c).

fmpy validates them and simulates them; their results equal the FMI 2.0 FMUs' to 1e-12
(measured: exactly 0 — the same arithmetic, only the calling convention differs) for the
plant in co-simulation and model exchange, and for the controller in co-simulation.
The FMI 3.0 descriptions are generated from the FMI 2.0 ones (fmu/fmi3/description.py)
and must be up to date.
"""

from __future__ import annotations

import importlib.util
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from pendhil.fmu import CONTROLLER_FMU_NAME, FMU_NAME, controller_template, fmi3_path, fmu_path

REPO = Path(__file__).resolve().parents[2]
STATES = ["x", "x_dot", "theta", "theta_dot", "F", "F_dot"]


def _description_module():  # fmu/fmi3/description.py is a script, not a package module
    spec = importlib.util.spec_from_file_location("fmi3_description",
                                                  REPO / "fmu" / "fmi3" / "description.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("model", ["PneumaticPendulum", "StatePIController"])
def test_fmi3_descriptions_are_generated_from_the_fmi2_ones(model: str, tmp_path: Path) -> None:
    import shutil

    src = REPO / "fmu" / model
    shutil.copy(src / "modelDescription.xml", tmp_path / "modelDescription.xml")
    _description_module().write(tmp_path)
    for name in ("modelDescription3.xml", "buildDescription.xml"):
        assert (tmp_path / name).read_text() == (src / name).read_text(), \
            f"run: python fmu/fmi3/description.py fmu/{model}"


@pytest.mark.parametrize("name", [FMU_NAME, CONTROLLER_FMU_NAME])
def test_fmi3_fmus_validate_and_carry_their_build_description(name: str) -> None:
    path, _ = fmi3_path(name)
    assert validate_fmu(str(path)) == []
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == "3.0"
    assert (md.modelExchange is not None) == (name == FMU_NAME)
    assert md.coSimulation is not None
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        assert "sources/buildDescription.xml" in names
        assert {"sources/fmi3.c", "sources/model.c"} <= names
        assert not any(n.startswith("sources/fmi2") for n in names)  # the FMI 3.0 glue only


PLANT_INPUT = np.array(
    [(0.0, 0.8, 0.0, 0.0), (0.1, 0.8, 0.0, 0.0), (0.1, 0.0, 0.0, 0.0), (0.2, 0.0, 0.0, 0.002),
     (0.21, 0.0, 0.0, 0.0), (0.35, -0.9, 0.0, 0.0), (0.45, 3.5, 2.0, 0.0), (0.6, 3.5, 2.0, 0.0)],
    dtype=[("time", float), ("u", float), ("F_dist", float), ("tau_dist", float)])


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_fmi3_plant_equals_fmi2(kind: str) -> None:
    """Stick-slip, a torque pulse and the force limit (3.5 V): every state to 1e-12."""
    kw = dict(fmi_type=kind, stop_time=0.6, output_interval=1e-3, input=PLANT_INPUT,
              start_values={"theta": 0.004}, output=STATES)
    if kind == "ModelExchange":
        kw["relative_tolerance"] = 1e-9
    else:
        kw["step_size"] = 1e-3
    r2 = fmpy.simulate_fmu(str(fmu_path()), **kw)
    r3 = fmpy.simulate_fmu(str(fmi3_path(FMU_NAME)[0]), **kw)
    assert len(r2) == len(r3) > 500
    dev = max(float(np.max(np.abs(r2[n] - r3[n]))) for n in STATES)
    print(f"{kind}: max |FMI 3.0 - FMI 2.0| = {dev:g}")
    assert dev <= 1e-12
    assert np.max(np.abs(r2["F"])) > 100.0  # the force limit was exercised


def test_fmi3_controller_equals_fmi2() -> None:
    """The template with designed-like gains, clamping anti-windup, limits hit: 2000 steps
    of random states; u, u_req, w and flags equal."""
    rng = np.random.default_rng(5)
    n = 2000
    t = np.arange(n) * 1e-3
    cols = [("time", float)] + [(s, float) for s in STATES]
    inp = np.zeros(n, dtype=cols)
    inp["time"] = t
    for i, s in enumerate(STATES):
        inp[s] = rng.normal(0.0, (0.02, 0.1, 0.02, 0.2, 5.0, 100.0)[i], n)
    gains = {f"Kp[{i + 1}]": v for i, v in enumerate((30.0, 12.0, 90.0, 8.0, -0.02, -1e-3))}
    gains.update({f"KI[{i + 1}]": v for i, v in enumerate((20.0, 0.0, 5.0, 0.0, 0.0, 0.0))})
    gains.update(u_min=-2.6, u_max=2.6, rate_limit=400.0, antiwindup=1)
    out = ["u", "u_req", "w", "flags"]
    kw = dict(fmi_type="CoSimulation", stop_time=(n - 1) * 1e-3, step_size=1e-3,
              output_interval=1e-3, input=inp, start_values=gains, output=out)
    r2 = fmpy.simulate_fmu(str(controller_template()), **kw)
    r3 = fmpy.simulate_fmu(str(fmi3_path(CONTROLLER_FMU_NAME)[0]), **kw)
    assert len(r2) == len(r3) >= n - 1
    for name in out:
        np.testing.assert_array_equal(r2[name], r3[name], err_msg=name)
    assert np.any(r2["flags"] & 1) and np.any(r2["flags"] & 8)  # saturated, rate limited


def test_fmi3_failed_set_moves_to_the_error_state() -> None:
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave

    path, _ = fmi3_path(FMU_NAME)
    md = fmpy.read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = fmpy.extract(str(path))
    f = FMU3Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier="PneumaticPendulum",
                  instanceName="t3")
    f.instantiate()
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.doStep(0.0, 1e-3)
    assert f.getFloat64([vr["time"]]) == [pytest.approx(1e-3)]
    with pytest.raises(FMICallException):
        f.setFloat64([vr["u"]], [float("nan")])
    with pytest.raises(FMICallException):  # refused: the instance is in its error state
        f.doStep(1e-3, 1e-3)
    f.reset()
    f.enterInitializationMode()
    f.exitInitializationMode()
    f.doStep(0.0, 1e-3)
    f.freeInstance()
