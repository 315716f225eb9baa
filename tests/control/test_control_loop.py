"""ControlLoop (read → estimate → control → write) against a linear rig written here."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from pendhil.control import Estimator, StatePI, discretize
from pendhil.loop import FLAG_HELD, FLAG_SAFE, ControlLoop, Measurement
from pendhil.plant import PendulumParams, linear_model

TS = 1e-3


class LinearRig:
    """ZOH linear pendulum: read() gives y and the true state, write(u) then advance()."""

    def __init__(self, x0, invalid_at=()):
        A, B, _ = linear_model()
        self.Ad, self.Bd = discretize(A, B, TS)
        self.x = np.array(x0, dtype=float)
        self.u = 0.0
        self.k = 0
        self.invalid_at = set(invalid_at)
        self.writes: list[float] = []
        self.safe_calls = 0

    def read(self):
        x = self.x
        # the pressure sensors measure the acting force F_a = F + T_D·Ḟ
        F_a = x[4] + PendulumParams().T_D * x[5]
        return Measurement(self.k * TS, x[0], x[2], F_a, self.k not in self.invalid_at,
                           tuple(float(v) for v in x))

    def write(self, u):
        self.u = u
        self.writes.append(u)

    def safe(self):
        self.u = 0.0
        self.safe_calls += 1

    def advance(self):
        self.x = self.Ad @ self.x + self.Bd[:, 0] * self.u
        self.k += 1


class ListRecorder:
    def __init__(self):
        self.calls = {"measurement": [], "estimate": [], "controller": []}

    def measurement(self, *a):
        self.calls["measurement"].append(a)

    def estimate(self, *a):
        self.calls["estimate"].append(a)

    def controller(self, *a):
        self.calls["controller"].append(a)


KP = [0.5, 3.2, -0.12, -0.18, -0.1, 0.001]
KI = [0.01, 0.1, -1.0, -0.3, -0.05, -0.001]
X0 = [0.0, 0.0, 0.01, 0.0, 0.0, 0.0]


def test_loop_equals_block_driven_by_hand_and_records_everything():
    rig = LinearRig(X0)
    rec = ListRecorder()
    loop = ControlLoop(rig, StatePI(KP, KI, TS), recorder=rec)
    ref_block = StatePI(KP, KI, TS)
    x = np.array(X0)
    Ad, Bd = rig.Ad, rig.Bd
    for k in range(200):
        u = loop.tick(k * TS)
        rig.advance()
        u_ref = ref_block.step(tuple(x))
        x = Ad @ x + Bd[:, 0] * u_ref
        assert u == u_ref
    assert len(rec.calls["measurement"]) == 200 and len(rec.calls["controller"]) == 200
    assert rec.calls["estimate"] == []  # no estimator: the rig's true state
    t, u_req, u_applied, w, flags = rec.calls["controller"][-1]
    assert t == pytest.approx(199 * TS) and u_applied == rig.writes[-1]
    assert w == loop.controller.w and flags == 0


def test_invalid_measurement_holds_output_and_still_writes():
    rig = LinearRig(X0, invalid_at={5, 6})
    rec = ListRecorder()
    loop = ControlLoop(rig, StatePI(KP, KI, TS), recorder=rec)
    for k in range(10):
        loop.tick(k * TS)
        rig.advance()
    assert len(rig.writes) == 10
    assert rig.writes[5] == rig.writes[6] == rig.writes[4]
    assert rec.calls["controller"][5][4] == FLAG_HELD
    assert loop.held_ticks == 2
    assert rec.calls["measurement"][5][4] is False


def test_safe_state_writes_nothing_until_left():
    rig = LinearRig(X0)
    rec = ListRecorder()
    loop = ControlLoop(rig, StatePI(KP, KI, TS), recorder=rec)
    loop.tick(0.0)
    loop.enter_safe()
    for k in range(1, 5):
        assert loop.tick(k * TS) == 0.0
    assert rig.safe_calls == 1 and len(rig.writes) == 1
    assert rec.calls["controller"][-1][4] == FLAG_SAFE
    loop.leave_safe()
    loop.tick(5 * TS)
    assert len(rig.writes) == 2 and loop.controller.w == pytest.approx(
        TS * float(np.dot(KI, rig.x)))


def test_loop_with_estimator_records_estimate_and_converges():
    rig = LinearRig([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    rec = ListRecorder()
    est = Estimator.kalman(ts=TS)
    loop = ControlLoop(rig, StatePI(KP, KI, TS, u_min=-1e9, u_max=1e9), est, rec)
    for k in range(300):
        loop.tick(k * TS)
        rig.advance()
    assert len(rec.calls["estimate"]) == 300
    xhat = np.array(rec.calls["estimate"][-1][1:])
    # the estimate of step k is for the state read at step k (before the advance)
    x_read = np.array(rig.read().state)  # after 300 advances
    prev = np.linalg.solve(rig.Ad, x_read - rig.Bd[:, 0] * rig.u)
    assert np.allclose(xhat, prev, rtol=1e-3, atol=1e-6)


def test_applied_value_is_tracked_and_recorded():
    class ForceLimitedRig(LinearRig):
        def applied(self):
            return max(-0.002, min(0.002, self.u))

    rig = ForceLimitedRig([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    rec = ListRecorder()
    blk = StatePI(KP, KI, TS, antiwindup="tracking")
    loop = ControlLoop(rig, blk, recorder=rec)
    loop.tick(0.0)
    _, u_req, u_applied, w, _ = rec.calls["controller"][0]
    assert abs(u_req) > 0.002 and u_applied == pytest.approx(math.copysign(0.002, u_req))
    assert w == pytest.approx(TS * np.dot(KI, rig.x) + TS * blk.Kb * (u_applied - u_req))


class AllTopicsRecorder(ListRecorder):
    """The per-topic recorder interface, plant state included (no tick_writer)."""

    def __init__(self):
        super().__init__()
        self.calls["plant"] = []

    def plant(self, *a):
        self.calls["plant"].append(a)


def _drive(loop, rig, n=60, safe_at=40, leave_at=50):
    """Normal ticks, held ticks (the rig's invalid samples), a safe period; the caller's
    true plant state handed to every tick (9 values as FmuPlant.outputs gives them)."""
    for k in range(n):
        if k == safe_at:
            loop.enter_safe()
        if k == leave_at:
            loop.leave_safe()
        truth = tuple(float(v) for v in rig.x) + (2e5 + k, 1.9e5 - k, -0.5 * k)
        loop.tick(k * TS, truth)
        rig.advance()


@pytest.mark.parametrize("with_estimator", [False, True])
def test_one_call_per_tick_records_what_the_per_topic_calls_record(tmp_path, with_estimator):
    """The loop's ONE tick record (pendhil.log.Recorder.tick_writer) gives, topic by topic
    and value by value, what the per-topic calls of the same ticks give; the recorder is
    attached after construction, as the HIL session does."""
    from pendhil.log import Recorder, open_session

    def make():
        est = Estimator.kalman(ts=TS) if with_estimator else None
        rig = LinearRig(X0, invalid_at={10, 11, 30})
        return rig, ControlLoop(rig, StatePI(KP, KI, TS), est)

    rig_a, loop_a = make()
    ref = AllTopicsRecorder()
    loop_a.recorder = ref
    _drive(loop_a, rig_a)
    rig_b, loop_b = make()
    rec = Recorder.create(tmp_path, scenario="loop", writer="thread")
    loop_b.recorder = rec
    _drive(loop_b, rig_b)
    s = open_session(rec.close())
    assert rig_a.writes == rig_b.writes

    def same(topic, fields, calls):
        data = s.topic(topic)
        got = np.column_stack([data[f] for f in fields]).astype(float)
        assert np.array_equal(got, np.array(calls, dtype=float), equal_nan=True), topic

    same("plant", ["t", "x", "x_dot", "theta", "theta_dot", "force", "force_dot", "p_a",
                   "p_b", "friction"], ref.calls["plant"])
    same("measurement", ["t", "x", "theta", "force", "valid"], ref.calls["measurement"])
    same("controller", ["t", "u_req", "u_applied", "w", "flags"], ref.calls["controller"])
    assert len(ref.calls["controller"]) == 60
    ctrl = s.topic("controller")
    assert np.all(ctrl["flags"][40:50] == FLAG_SAFE) and np.all(np.isnan(ctrl["u_req"][40:50]))
    assert ctrl["flags"][10] == FLAG_HELD and not s.topic("measurement")["valid"][10]
    if with_estimator:  # every tick but the safe ones: 50 estimates
        same("estimate", ["t"] + [f"x{k}" for k in range(1, 7)], ref.calls["estimate"])
        assert len(ref.calls["estimate"]) == 50
    else:
        assert s.topics["/estimate"].count == 0 and ref.calls["estimate"] == []


class SampledRig(LinearRig):
    """A HIL-like rig: its samples are 0.4 ms older than the tick that reads them, and one
    read (k = 7) has no sample time at all (NaN: nothing arrived)."""

    def read(self):
        m = super().read()
        m.t = math.nan if self.k == 7 else self.k * TS - 4e-4
        return m


@pytest.mark.parametrize("writer", ["tick", "per-topic"])
def test_measurement_is_logged_at_its_sample_time(tmp_path, writer):
    """/measurement carries the rig's sample time (Measurement.t), not the tick's; the
    other tick topics the tick time; a sample without a time falls back to the tick's —
    through the tick writer and through the per-topic calls alike."""
    from pendhil.log import Recorder, open_session

    rig = SampledRig(X0)
    loop = ControlLoop(rig, StatePI(KP, KI, TS), Estimator.kalman(ts=TS))
    rec = Recorder.create(tmp_path, scenario="sampled", writer="thread")
    if writer == "tick":
        loop.recorder = rec
    else:  # a recorder without tick_writer: the loop calls the per-topic methods
        per_topic = types.SimpleNamespace(
            plant=rec.plant, measurement=rec.measurement, estimate=rec.estimate,
            controller=rec.controller)
        loop.recorder = per_topic  # type: ignore[assignment]
    _drive(loop, rig, n=20, safe_at=12, leave_at=15)
    s = open_session(rec.close())
    tick_t = np.arange(20) * TS
    want = tick_t - 4e-4
    want[7] = tick_t[7]
    m = s.topic("measurement")
    assert np.array_equal(m["t"], want)
    assert np.array_equal(s.topic("controller")["t"], tick_t)
    assert np.array_equal(s.topic("estimate")["t"], tick_t[np.r_[0:12, 15:20]])


def test_x_hat_is_the_raw_estimate_even_when_not_finite():
    class NanEstimator:
        def __init__(self):
            self.k = 0

        def update(self, m, u_prev):
            self.k += 1
            return [math.nan if self.k == 3 else 0.001] * 6

    rig = LinearRig(X0)
    loop = ControlLoop(rig, StatePI(KP, KI, TS), NanEstimator())
    for k in range(3):
        loop.tick(k * TS)
        rig.advance()
    assert loop.x is None  # the controller held on the non-finite estimate
    assert loop.x_hat is not None and all(math.isnan(v) for v in loop.x_hat)
    loop.tick(3 * TS)
    assert loop.x == loop.x_hat == [0.001] * 6
    loop2 = ControlLoop(rig, StatePI(KP, KI, TS))  # no estimator: the rig's true state
    loop2.tick(0.0)
    assert loop2.x_hat == rig.read().state
