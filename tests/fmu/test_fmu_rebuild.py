"""A tool that recompiles our FMUs from their ``sources/`` gets the same FMU: fmpy's
``create_cmake_project`` (FMI 2.0: the SourceFiles of modelDescription.xml; FMI 3.0:
sources/buildDescription.xml, which once listed only fmi3.c and so gave a library without
58 of its 75 functions) writes a CMake project, CMake builds it, and the rebuilt library
exports the same functions and gives the same outputs as the shipped one over a run
(exactly: same sources, same compiler; fmpy's project passes no -ffp-contract=off, which
changes nothing on x86-64 without -mfma)."""

from __future__ import annotations

import shutil
from pathlib import Path

import fmpy
import numpy as np
import pytest

from helpers.fmu_rebuild import exports as _exports
from helpers.fmu_rebuild import rebuild as _rebuild
from pendhil.export.controller import design_of, write_controller_fmu
from pendhil.fmu import FMU_NAME, fmi3_path, fmu_path

pytestmark = pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake")


def _plant_run(fmu: Path) -> np.ndarray:
    t = np.arange(0.0, 1.0, 0.01)
    u = np.array(list(zip(t, 0.8 * np.sin(7.0 * t), strict=True)),
                 dtype=[("time", float), ("u", float)])
    return fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=1.0,
                             output_interval=1e-3, input=u,
                             start_values={"theta": 0.01, "friction": 2})


def _controller_run(fmu: Path) -> np.ndarray:
    t = np.arange(0.0, 0.5, 0.001)
    names = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
    cols = [0.05 * np.sin(3 * t), 0.15 * np.cos(3 * t), 0.02 * np.sin(11 * t),
            0.22 * np.cos(11 * t), 30 * np.sin(5 * t), 150 * np.cos(5 * t)]
    x = np.array(list(zip(t, *cols, strict=True)),
                 dtype=[("time", float)] + [(n, float) for n in names])
    return fmpy.simulate_fmu(str(fmu), stop_time=0.5, output_interval=1e-3, input=x,
                             output=["u", "u_req", "w", "flags"])


def _fmus(tmp: Path) -> dict[str, tuple[Path, object]]:
    design = design_of("saturation", "back-calculation")
    return {
        "plant-fmi2": (fmu_path(), _plant_run),
        "plant-fmi3": (fmi3_path(FMU_NAME)[0], _plant_run),
        "controller-fmi2": (write_controller_fmu(design, tmp / "c2.fmu"), _controller_run),
        "controller-fmi3": (write_controller_fmu(design, tmp / "c3.fmu", fmi=3),
                            _controller_run),
    }


@pytest.mark.parametrize("which", ["plant-fmi2", "plant-fmi3", "controller-fmi2",
                                   "controller-fmi3"])
def test_the_fmu_rebuilt_from_its_sources_is_the_shipped_one(tmp_path, which):
    shipped, run = _fmus(tmp_path)[which]
    rebuilt = _rebuild(Path(shipped), tmp_path)
    if shutil.which("nm"):
        assert _exports(rebuilt, tmp_path / "r") == _exports(Path(shipped), tmp_path / "s")
    a, b = run(Path(shipped)), run(rebuilt)  # type: ignore[operator]
    assert a.dtype.names == b.dtype.names and len(a) == len(b) > 400
    for name in a.dtype.names:
        assert np.array_equal(a[name], b[name]), name
    moving = [n for n in a.dtype.names if n != "time" and np.ptp(a[n]) > 0]
    assert len(moving) >= 3  # a run that exercises the model, not a constant


def test_the_build_descriptions_name_every_glue_file():
    """The source lists that recompiling tools read name every .c file of the glue they
    need (the rebuild above shows it compiles; this shows which list to fix): FMI 3.0's
    from fmu/fmi3/description.py's GLUE, FMI 2.0's in each modelDescription.xml."""
    import importlib.util
    import xml.etree.ElementTree as ET

    fmu = Path(__file__).resolve().parents[2] / "fmu"
    spec = importlib.util.spec_from_file_location("description", fmu / "fmi3" / "description.py")
    assert spec is not None and spec.loader is not None
    desc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(desc)
    assert set(desc.GLUE) == {p.name for p in (fmu / "src").glob("fmi3*.c")}
    fmi2 = {p.name for p in (fmu / "src").glob("fmi2*.c")}
    for model in ("PneumaticPendulum", "StatePIController"):
        root = ET.parse(fmu / model / "modelDescription.xml").getroot()
        for kind in root.findall("*/SourceFiles/.."):
            names = {f.get("name") for f in kind.iter("File")}
            assert fmi2 <= names, (model, kind.tag, fmi2 - names)
        build = ET.parse(fmu / model / "buildDescription.xml").getroot()
        assert set(desc.GLUE) <= {f.get("name") for f in build.iter("SourceFile")}, model
