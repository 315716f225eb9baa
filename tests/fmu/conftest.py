"""Fixtures of the FMU tests: the plant FMU's path, its model description, its unzipped
directory (each once per module)."""

from __future__ import annotations

import shutil

import fmpy
import pytest

from pendhil.fmu import fmu_path


@pytest.fixture(scope="module")
def fmu() -> str:
    return str(fmu_path())


@pytest.fixture(scope="module")
def md(fmu):
    return fmpy.read_model_description(fmu)


@pytest.fixture(scope="module")
def unzipped(fmu):
    d = fmpy.extract(fmu)
    yield d
    shutil.rmtree(d, ignore_errors=True)  # fmpy.extract's temporary folder
