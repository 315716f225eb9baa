"""The start values a compiled FMU holds after fmi2Instantiate are exactly the start values
its modelDescription.xml declares (FMI 2.0: an importer need not set them). This ties the
C defaults (model_set_defaults, resources/ files) to the XML, for every FMU we build."""

from __future__ import annotations

import shutil

import fmpy
import pytest
from fmpy.fmi2 import FMU2Slave

from pendhil.export.controller import design_of, write_controller_fmu
from pendhil.fmu import controller_template, fmu_path


def _start_values_equal_xml(fmu: str) -> None:
    md = fmpy.read_model_description(fmu)
    unzipped = fmpy.extract(fmu)
    try:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                          modelIdentifier=md.coSimulation.modelIdentifier,
                          instanceName="start-values")
        slave.instantiate()
        checked = 0
        for v in md.modelVariables:
            if v.start is None:
                continue
            if v.type == "Real":
                got: object = slave.getReal([v.valueReference])[0]
                want: object = float(v.start)
            elif v.type in ("Integer", "Enumeration"):
                got, want = slave.getInteger([v.valueReference])[0], int(v.start)
            elif v.type == "Boolean":
                got = bool(slave.getBoolean([v.valueReference])[0])
                want = str(v.start).lower() in ("true", "1")
            else:
                continue
            assert got == want, f"{v.name}: the binary starts at {got!r}, the XML says {want!r}"
            checked += 1
        assert checked >= 10
        slave.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


def test_plant_fmu_starts_at_its_xml_start_values():
    _start_values_equal_xml(str(fmu_path()))


def test_controller_template_starts_at_its_xml_start_values():
    _start_values_equal_xml(str(controller_template()))


def test_exported_controller_starts_at_its_xml_start_values(tmp_path):
    fmu = write_controller_fmu(design_of("saturation", "back-calculation"), tmp_path)
    _start_values_equal_xml(str(fmu))
    fmu = write_controller_fmu(design_of("default", None, "kalman"), tmp_path / "k.fmu")
    _start_values_equal_xml(str(fmu))


if __name__ == "__main__":  # pragma: no cover
    pytest.main([__file__])
