"""The native loop hands the run's objects back as the Python loop leaves them.

After a run in C the plant (``FmuPlant.stepped``), the block (``restore`` /
``FmuBlock.resume``), the estimator (``restore``), the rig and the delay line
(``DelayedRig.pending``) hold what they hold after the same run in Python, and the Python
loop continues both sessions with the same numbers, bit for bit: the public hand-over
interfaces carry everything a next period needs. (Not handed back, and not compared: the
loop's tick counter and the noise stream of noisy sensors, which no shipped run continues.)
"""

from __future__ import annotations

import ctypes
from typing import Any

import pytest

from pendhil.cosim.master import prepare
from pendhil.cosim.native import unsupported
from pendhil.cosim.session import DelayedRig, SimSession
from pendhil.export.fmu_controller import FmuBlock, fmu_plan
from pendhil.scenario import load_scenario


def _state(s: SimSession) -> dict[str, Any]:
    block: Any = s.loop.controller
    est = s.built.estimator
    line = s.loop.rig if isinstance(s.loop.rig, DelayedRig) else None
    p = s.plant
    return {
        "plant": (p.time, p.steps, p.outputs(), p.failed, tuple(p.inputs)),
        "rig": (s.rig.u, s.rig.F_dist, s.rig.tau_dist),
        "loop": (s.loop.u, s.loop.held_ticks),
        "block": (block.state(), block.fmu.t) if isinstance(block, FmuBlock)
        else block.snapshot(),
        "estimator": None if est is None else est.snapshot(),
        "delay line": None if line is None else line.pending,
    }


def _go_on(s: SimSession, n: int) -> list[tuple[Any, ...]]:
    """n more periods in the Python loop: command, plant outputs, block state."""
    out = []
    block: Any = s.loop.controller
    for _ in range(n):
        u = s.loop.tick(s.plant.time, s.plant.last)
        s.plant.step(s.built.ts)
        out.append((u, s.plant.last, block.w, block.flags, block.u_req))
    return out


def _both(make: Any, delay: int) -> tuple[SimSession, SimSession]:
    python = SimSession(make(), delay=delay)
    native = SimSession(make(), delay=delay)
    assert unsupported(native) is None
    a = python.run(loop="python")
    b = native.run(loop="native")
    assert (a.status, a.samples) == (b.status, b.samples)
    return python, native


CASES = [  # scenario, run, delay: estimator + wire sensors, tracking, state-P, a delay line
    ("measured-output", 0, 0), ("measured-output", 1, 2), ("saturation", 3, 0),
    ("saturation", 2, 1), ("friction", 1, 0), ("default", 0, 3)]


@pytest.mark.parametrize(("scenario", "index", "delay"), CASES)
def test_the_objects_after_a_native_run_continue_like_the_python_ones(
        scenario: str, index: int, delay: int) -> None:
    sc = load_scenario(scenario)
    python, native = _both(lambda: prepare(sc).runs[index], delay)
    with python, native:
        assert _state(native) == _state(python)
        assert _go_on(native, 400) == _go_on(python, 400)


def test_the_controller_fmu_after_a_native_run_continues_like_the_python_one() -> None:
    """FmuBlock.state/resume and ControllerFmu.calls: the C loop steps the controller FMU
    instance itself and hands the block back with its pending inputs (tracking included)."""
    sc = load_scenario("saturation")
    with fmu_plan(prepare(sc), "fmu") as plan_a, fmu_plan(prepare(sc), "fmu") as plan_b:
        runs = iter((plan_a.runs[3], plan_b.runs[3]))
        python, native = _both(lambda: next(runs), 0)
        with python, native:
            block: Any = native.loop.controller
            assert block.tracking
            assert _state(native) == _state(python)
            # the calls reach the live instance: its u read through fmi2GetReal from here
            calls = block.fmu.calls()
            get_real = ctypes.CFUNCTYPE(
                ctypes.c_int, ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint),
                ctypes.c_size_t, ctypes.POINTER(ctypes.c_double))(calls.get_real)
            u = (ctypes.c_double * 1)()
            vr = (ctypes.c_uint * 1)(block.fmu.vr["u"])
            assert get_real(calls.component, vr, 1, u) == 0
            assert u[0] == block.u == python.loop.controller.u
            assert _go_on(native, 400) == _go_on(python, 400)
