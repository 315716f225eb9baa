"""The public hand-over interfaces of the co-simulation's parts, each checked by what it
promises: a caller in C that steps the plant through ``FmuPlant.step_path`` and hands it
back with ``stepped`` leaves the plant where ``step`` would have; ``FmuRig.force`` and
``WireSensors.channels`` are the numbers ``read`` computes with (the wire's against the
DBC read by cantools); ``DelayedRig.pending`` continues a delay line; ``SimSession``'s
``new_trace``/``result`` give the run's arrays as they were added."""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest

from pendhil.cosim.fmi2 import call_error, status_name
from pendhil.cosim.master import prepare
from pendhil.cosim.plant import INPUTS, OUTPUTS, FmuPlant
from pendhil.cosim.rig import FmuRig, WireSensors
from pendhil.cosim.session import DelayedRig, SimSession
from pendhil.fmu import FMU_NAME, FmuError, fmi3_path
from pendhil.plant import PendulumParams
from pendhil.scenario import load_scenario

DBC = Path(__file__).resolve().parents[2] / "drivers" / "pendulum.dbc"
_c = ctypes
# fmi2SetReal / fmi2GetReal(c, vr[], n, value[]) and fmi2DoStep(c, t, h, noPrior)
_RW = _c.CFUNCTYPE(_c.c_int, _c.c_void_p, _c.POINTER(_c.c_uint), _c.c_size_t,
                   _c.POINTER(_c.c_double))
_STEP = _c.CFUNCTYPE(_c.c_int, _c.c_void_p, _c.c_double, _c.c_double, _c.c_int)


def _u(k: int) -> float:
    return 1.2 * math.sin(k / 40.0)


def test_a_c_caller_on_the_step_path_hands_back_what_step_would_leave():
    start = {"theta": 0.04, "x": -0.01}
    with FmuPlant(start=start) as ref, FmuPlant(start=start) as plant:
        path = plant.step_path()
        assert len(path.vr_in) == len(INPUTS) and len(path.vr_out) == len(OUTPUTS)
        assert path.in_map is None and path.out_map is None  # the loop's own signals
        calls = path.calls
        set_real, get_real = _RW(calls.set_real), _RW(calls.get_real)
        do_step = _STEP(calls.do_step)
        vr_in = (_c.c_uint * 3)(*path.vr_in)
        vr_out = (_c.c_uint * 9)(*path.vr_out)
        out = (_c.c_double * 9)()
        t, n = 0.0, 400
        for k in range(n):
            ref.set_input(_u(k), 0.3, 0.0)
            ref.step(1e-3)
            assert set_real(calls.component, vr_in, 3, (_c.c_double * 3)(_u(k), 0.3, 0.0)) == 0
            assert do_step(calls.component, t, 1e-3, 1) == 0
            t += 1e-3
        assert get_real(calls.component, vr_out, 9, out) == 0
        plant.stepped(t, n, tuple(out), failed=False)
        assert (plant.time, plant.steps, plant.outputs()) == (ref.time, ref.steps,
                                                               ref.outputs())
        assert abs(ref.outputs()[2] - 0.04) > 1e-4  # it moved
        for k in range(n, n + 200):  # and step() goes on from there, bit for bit
            for p in (ref, plant):
                p.set_input(_u(k), 0.3, 0.0)
                p.step(1e-3)
            assert plant.outputs() == ref.outputs()
        assert plant.time == ref.time


def test_stepped_keeps_a_failure_and_refuses_a_wrong_row():
    with FmuPlant() as plant:
        with pytest.raises(ValueError, match="3 outputs"):
            plant.stepped(0.0, 0, (0.0, 0.0, 0.0), failed=False)
        plant.stepped(0.002, 2, plant.outputs(), failed=True)
        with pytest.raises(FmuError, match="failed earlier"):
            plant.step(1e-3)
        plant.stepped(0.002, 2, plant.outputs(), failed=False)  # a failure stays
        assert plant.failed


def test_closed_and_the_step_path_of_a_closed_or_fmi3_plant():
    plant = FmuPlant()
    assert not plant.closed
    plant.close()
    assert plant.closed
    with pytest.raises(FmuError, match="no FMI 2.0 step path"):
        plant.step_path()
    with FmuPlant(fmu=fmi3_path(FMU_NAME)[0]) as p3:
        with pytest.raises(FmuError, match="no FMI 2.0 step path"):
            p3.step_path()


def test_a_failed_call_is_worded_alike_everywhere():
    assert status_name(3) == "Error" and status_name(5) == "Pending"
    assert status_name(9) == "9" and status_name(-1) == "-1"
    assert call_error("fmi2DoStep", 4, 0.0125, []) == \
        "fmi2DoStep returned Fatal at t = 0.012500 s"
    assert call_error("fmi2SetReal", 3, 1.0, ["[Warning] a", "[Error] u is inf"]) == \
        "fmi2SetReal returned Error at t = 1.000000 s: [Error] u is inf"


def test_the_force_model_is_what_read_and_applied_compute_with():
    p = PendulumParams()
    with FmuPlant(p) as plant:
        rig = FmuRig(plant, track_force=True)
        f = rig.force
        assert (f.A_p, f.u_force, f.u_max) == (p.A_p, p.u_force_limit, p.u_max)
        assert f.f_max == p.force_limit * (1.0 - 1e-9)
        at_limit = False
        for _ in range(3000):  # push the cylinder into its force limit
            rig.write(4.0)
            plant.step(1e-3)
            o = plant.outputs()
            assert rig.read().F == f.A_p * (o[6] - o[7])
            if o[4] >= f.f_max:
                at_limit = True
                assert rig.applied() == f.u_force
                break
        assert at_limit
        rig.write(9.0)
        assert rig.applied() == f.u_force  # u beyond the valve range: still the limit


def test_the_wire_channels_reproduce_the_measurement_and_are_the_dbcs():
    cantools = pytest.importorskip("cantools")
    db = cantools.database.load_file(str(DBC))
    p = PendulumParams()
    sensors = WireSensors(p)
    chans = sensors.channels()
    for ch, (msg, sig) in zip(chans, (("Encoder", "Position"), ("Encoder", "Angle"),
                                      ("Pressure", "PressureA"), ("Pressure", "PressureB")),
                              strict=True):
        s = db.get_message_by_name(msg).get_signal_by_name(sig)
        assert (ch.scale, ch.offset) == (s.scale, s.offset)
        lo, hi = (0, 2 ** s.length - 1) if not s.is_signed else \
            (-(2 ** (s.length - 1)), 2 ** (s.length - 1) - 1)
        assert (ch.raw_min, ch.raw_max) == (lo, hi)

    def twin(v: float, ch) -> float:  # the formula the channels promise
        r = round((v - ch.offset) / ch.scale)
        return min(max(r, ch.raw_min), ch.raw_max) * ch.step

    rng = np.random.default_rng(5)
    for row in rng.normal(0.0, [0.3, 0, 1.0, 0, 0, 0, 4e5, 4e5, 0], (500, 9)):
        o = [float(v) for v in row]
        o[6] += 3e5
        o[7] += 3e5
        x, th, F = sensors.measure_outputs(o, math.nan)
        xs = (twin(o[0], chans[0]), twin(o[2], chans[1]))
        pa, pb = twin(o[6], chans[2]), twin(o[7], chans[3])
        assert (x, th, F) == (*xs, sensors.A_p * (pa - pb))
    assert sensors.A_p == p.A_p


def test_the_pending_commands_continue_a_delay_line():
    with FmuPlant() as a, FmuPlant() as b:
        line_a = DelayedRig(FmuRig(a), 3)
        assert line_a.pending == (0.0, 0.0, 0.0)
        applied_a = []
        for k in range(5):
            line_a.write(float(k + 1))
            applied_a.append(line_a.rig.u)
        assert applied_a == [0.0, 0.0, 0.0, 1.0, 2.0]
        assert line_a.pending == (3.0, 4.0, 5.0)
        line_b = DelayedRig(FmuRig(b), 3)
        line_b.pending = line_a.pending
        for u in (6.0, 7.0, 8.0, 9.0):
            line_a.write(u)
            line_b.write(u)
            assert line_b.rig.u == line_a.rig.u
        assert line_b.pending == line_a.pending == (7.0, 8.0, 9.0)
        with pytest.raises(ValueError, match="holds 3 commands, got 2"):
            line_b.pending = (1.0, 2.0)


@pytest.mark.parametrize(("scenario", "estimated"), [("default", True), ("friction", False)])
def test_new_trace_and_result_give_back_the_columns_added(scenario: str, estimated: bool):
    built = prepare(load_scenario(scenario)).runs[0]
    with SimSession(built) as session:
        trace = session.new_trace()
        n = 7
        rng = np.random.default_rng(1)
        cols = {"t": np.arange(n) * built.ts, "outputs": rng.normal(size=(n, 9)),
                "u": rng.normal(size=n), "u_req": rng.normal(size=n),
                "w": rng.normal(size=n), "flags": np.array([0, 1, 0, 0, 1, 1, 0])}
        if estimated:
            cols["xhat"] = rng.normal(size=(n, 6))
        trace.add(cols)
        r = session.result(trace, "fell", "why", 0.25)
    assert (r.status, r.message, r.loop_s, r.samples) == ("fell", "why", 0.25, n)
    assert r.label == built.run.label and r.u_limit == built.run.u_limit()
    for k in ("t", "outputs", "u", "u_req", "w", "flags"):
        assert np.array_equal(getattr(r, k), cols[k]), k
    assert np.array_equal(r.X, cols["outputs"][:, :6])
    assert r.saturated_steps == 3  # FLAG_SATURATED is bit 0
    if estimated:
        assert np.array_equal(r.xhat, cols["xhat"])
    else:
        assert r.xhat is None
