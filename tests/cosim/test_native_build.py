"""The native library and the benchmark's C floor driver build from the sources as a
wheel installs them (pendhil/_native/source beside pendhil/_fmu/source), not only from a
checkout: ``benchmarks/masters.py`` run against an installed pendhil failed to build its
floor (floor.c reached for ../fmu/include)."""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pytest

from pendhil import clib

ROOT = Path(__file__).resolve().parents[2]


def _installed_layout(tmp: Path) -> Path:
    """The files the top-level CMakeLists.txt installs for the native loop, where it
    installs them, with the FMI headers of pendhil/_fmu/source/include; its source dir."""
    rules = (ROOT / "CMakeLists.txt").read_text()
    m = re.search(r"install\(FILES ((?:native/\S+\s+)+)\s*DESTINATION pendhil/_native/source",
                  rules)
    assert m, "the install rule of the native sources moved"
    src = tmp / "pendhil" / "_native" / "source"
    src.mkdir(parents=True)
    for name in m.group(1).split():
        shutil.copy2(ROOT / name, src / Path(name).name)
    assert "install(DIRECTORY fmu/ DESTINATION pendhil/_fmu/source" in rules
    shutil.copytree(ROOT / "fmu" / "include", tmp / "pendhil" / "_fmu" / "source" / "include")
    return src


@pytest.mark.skipif(shutil.which("cmake") is None, reason="needs CMake and a C compiler")
def test_the_floor_driver_builds_from_the_installed_sources(tmp_path):
    src = _installed_layout(tmp_path)
    out = tmp_path / "out"
    lib = clib.build(out, source=src, floor=True)
    assert lib.is_file()
    driver = out / "pendhil_floor"
    assert driver.is_file() and os.access(driver, os.X_OK)
