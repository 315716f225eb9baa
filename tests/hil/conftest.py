"""Fixtures of the HIL tests: the HIL test scenario and the bus profiles it runs on."""

from __future__ import annotations

from pathlib import Path

import pytest

from pendhil.can.profiles import socketcan_unavailable


@pytest.fixture(scope="module")
def scenario(hil_scenario_file) -> Path:
    """The HIL test scenario (tests/helpers/scenarios.py), 2 s, wire-quantised sensors."""
    return hil_scenario_file("hil-test", duration=2.0)


@pytest.fixture(params=[pytest.param("virtual", id="virtual"),
                        pytest.param("vcan0", id="socketcan-vcan0", marks=pytest.mark.vcan)])
def profile(request):
    """The bus profile the loop and the virtual rig run on."""
    if request.param == "vcan0":
        reason = socketcan_unavailable()
        if reason:
            pytest.skip(f"socketcan on vcan0 unavailable: {reason}")
    return request.param
