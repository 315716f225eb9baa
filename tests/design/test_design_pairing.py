"""The pole pairing of the design checks: an exact least-cost assignment, scipy as oracle."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from pendhil.design.loops import _SMALL, pairing


@pytest.mark.parametrize("n", range(1, _SMALL + 3))
def test_pairing_has_the_least_total_distance(n: int) -> None:
    rng = np.random.default_rng(n)
    for trial in range(60 if n <= 7 else 6):
        req = rng.normal(size=n) + 1j * rng.normal(size=n)
        ach = req[rng.permutation(n)] + 0.3 * (rng.normal(size=n) + 1j * rng.normal(size=n))
        if trial % 4 == 0:  # repeated poles: ties between assignments
            req[: n // 2] = req[0]
        cost = np.abs(np.subtract.outer(req, ach))
        rows, cols = linear_sum_assignment(cost)
        got = pairing(req, ach)
        assert sorted(got.tolist()) == list(range(n))  # one-to-one
        assert cost[np.arange(n), got].sum() == pytest.approx(cost[rows, cols].sum(),
                                                              rel=1e-12, abs=1e-15)


def test_a_design_does_not_import_scipy_optimize() -> None:
    # scipy.optimize costs more to import than the whole co-simulation of the main job
    code = ("import sys, numpy as np\n"
            "from pendhil.design import statepi_gains\n"
            "from pendhil.plant import PendulumParams, linear_model\n"
            "A, B, _ = linear_model(PendulumParams())\n"
            "statepi_gains(A, B, np.array([-3+2j, -3-2j, -1+1.5j, -1-1.5j, -5, -5, -20]))\n"
            "print('scipy.optimize' in sys.modules)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"
