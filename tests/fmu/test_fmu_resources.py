"""The glue finds an FMU's resources/start_values.txt whatever resource location the
importer passes (fmu/src/fmu_resources.h): a file: URI, a plain path, NULL, a missing or a
wrong directory (then the one beside the library's binaries/ folder), so an exported
controller's library holds its XML's start values (the design's gains) in every case; with
no file anywhere the instance is refused with a message, never run on zero gains. FMI 2.0
and 3.0, called through the binaries' own entry points."""

from __future__ import annotations

import ctypes
import shutil
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CoSimulation
from fmpy.fmi2 import fmi2CallbackAllocateMemoryTYPE as Alloc2
from fmpy.fmi2 import fmi2CallbackFreeMemoryTYPE as Free2
from fmpy.fmi2 import fmi2CallbackLoggerTYPE as Logger2
from fmpy.fmi3 import FMU3Slave, fmi3IntermediateUpdateCallback, fmi3LogMessageCallback

from pendhil.export.controller import design_of, write_controller_fmu

CASES = ["uri", "plain", "none", "missing", "wrong", "gone"]


def _location(case: str, unzipped: Path, other: Path, fmi: int) -> bytes | None:
    res = unzipped / "resources"
    if case == "uri":
        return res.as_uri().encode() if fmi == 2 else (str(res) + "/").encode()
    if case == "plain":
        return str(res).encode()
    if case == "missing":
        return str(other / "no-such-dir").encode()
    if case == "wrong":
        return other.as_uri().encode() if fmi == 2 else (str(other) + "/").encode()
    return None  # none, gone


def _instantiate(fmu: Path, case: str, other: Path):
    """(slave with its component or None, logged messages, model description, unzip dir)."""
    md = fmpy.read_model_description(str(fmu))
    unzipped = Path(fmpy.extract(str(fmu)))
    if case == "gone":
        shutil.rmtree(unzipped / "resources")
    fmi = int(md.fmiVersion[0])
    messages: list[str] = []
    loc = _location(case, unzipped, other, fmi)
    if fmi == 2:
        slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipped),
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="r")
        cb = fmi2CallbackFunctions()
        cb.logger = Logger2(lambda env, name, status, cat, msg: messages.append(msg.decode()))
        cb.allocateMemory = Alloc2(fmpy.calloc)
        cb.freeMemory = Free2(fmpy.free)
        slave._keep = cb  # the callbacks must outlive the instance
        comp = slave.fmi2Instantiate(b"r", fmi2CoSimulation, md.guid.encode(), loc,
                                     ctypes.byref(cb), 0, 0)
    else:
        slave = FMU3Slave(guid=md.guid, unzipDirectory=str(unzipped),
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="r")
        log = fmi3LogMessageCallback(lambda env, status, cat, msg: messages.append(msg.decode()))
        upd = fmi3IntermediateUpdateCallback()
        slave._keep = (log, upd)
        comp = slave.fmi3InstantiateCoSimulation(b"r", md.guid.encode(), loc, 0, 0, 0, 0,
                                                 (ctypes.c_uint * 0)(), 0, None, log, upd)
    slave.component = comp
    return slave, messages, md, unzipped


@pytest.fixture(scope="module", params=[2, 3])
def exported(request, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp(f"fmi{request.param}") / "c.fmu"
    return write_controller_fmu(design_of("saturation", "back-calculation"), out,
                                fmi=request.param)


@pytest.mark.parametrize("case", CASES)
def test_the_library_holds_the_xml_start_values_or_refuses(exported, case, tmp_path):
    slave, messages, md, unzipped = _instantiate(exported, case, tmp_path)
    try:
        if case == "gone":
            assert not slave.component
            assert any("start_values.txt not found" in m for m in messages), messages
            return
        assert slave.component, messages
        reals = [v for v in md.modelVariables if v.start is not None
                 and v.type in ("Real", "Float64")]
        get = slave.getReal if md.fmiVersion.startswith("2") else slave.getFloat64
        got = get([v.valueReference for v in reals])
        for v, g in zip(reals, got, strict=True):
            assert g == float(v.start), (case, v.name, g, v.start)
        kp = [g for v, g in zip(reals, got, strict=True) if v.name.startswith("Kp[")]
        assert len(kp) == 6 and any(abs(k) > 1.0 for k in kp)  # the design, not zeros
        (slave.fmi2FreeInstance if md.fmiVersion.startswith("2")
         else slave.fmi3FreeInstance)(slave.component)
    finally:
        slave.freeLibrary()
        shutil.rmtree(unzipped, ignore_errors=True)


def test_a_bad_entry_is_refused_with_its_line(tmp_path):
    import zipfile

    fmu = write_controller_fmu(design_of("saturation", "clamping"), tmp_path / "c.fmu")
    bad = tmp_path / "bad.fmu"
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(bad, "w") as z:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/start_values.txt":
                data += b"R 99999 1.0 nothing\n"
            z.writestr(item, data)
    slave, messages, _, unzipped = _instantiate(bad, "uri", tmp_path)
    try:
        assert not slave.component
        assert any("bad entry 'R 99999 1.0 nothing'" in m for m in messages), messages
    finally:
        slave.freeLibrary()
        shutil.rmtree(unzipped, ignore_errors=True)
