"""Rebuild an FMU from its ``sources/`` the way another tool does (fmpy's
``create_cmake_project``, then CMake) and list the FMI functions a binary exports."""

from __future__ import annotations

import subprocess
from pathlib import Path

import fmpy
from fmpy.util import create_cmake_project


def rebuild(fmu: Path, work: Path) -> Path:
    """The FMU rebuilt from its own ``sources/`` by fmpy's CMake project, as another
    tool would (fails the test with CMake's output)."""
    project = work / "project"
    project.mkdir()
    create_cmake_project(str(fmu), str(project))
    for cmd in (["cmake", "-S", str(project), "-B", str(project / "build"),
                 "-DCMAKE_BUILD_TYPE=Release"], ["cmake", "--build", str(project / "build")]):
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    md = fmpy.read_model_description(str(fmu))
    rebuilt = project / f"{md.modelName}.fmu"
    assert rebuilt.is_file()
    return rebuilt


def exports(fmu: Path, work: Path) -> set[str]:
    """The FMI functions the FMU's binary exports (``nm -D``)."""
    unz = Path(fmpy.extract(str(fmu), unzipdir=str(work)))
    (lib,) = [p for p in (unz / "binaries").rglob("*") if p.suffix in (".so", ".dylib", ".dll")]
    out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                         text=True, check=True).stdout
    # the FMI functions (fmpy's project does not hide the internal ones as ours does)
    return {name for name in (line.split()[-1] for line in out.splitlines() if " T " in line)
            if name.startswith(("fmi2", "fmi3"))}
