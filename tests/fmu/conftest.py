"""Fixtures of the FMU tests: the plant FMU's path, its model description, its unzipped
directory (each once per module)."""

from __future__ import annotations

import fmpy
import pytest

from helpers.plant_instance import extracted
from pendhil.fmu import fmu_path


@pytest.fixture(scope="module")
def fmu() -> str:
    return str(fmu_path())


@pytest.fixture(scope="module")
def md(fmu):
    return fmpy.read_model_description(fmu)


@pytest.fixture(scope="module")
def unzipped(fmu):
    yield from extracted(fmu)
