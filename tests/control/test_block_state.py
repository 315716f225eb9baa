"""The blocks' and the estimator's public state and law: ``snapshot()`` / ``restore()``
continue a run bit for bit in another object of the same configuration (the hand-over
the native loop relies on), and ``law`` holds the floats ``step`` computes with, checked
against the paper's convention (u = Kp x + w) and python-control's (u = −K x)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pendhil.control import ControlConfigError, Estimator, StateP, StatePI, discretize
from pendhil.control.blocks import BlockState
from pendhil.control.estimator import EstimatorState
from pendhil.loop import FLAG_HELD, Measurement
from pendhil.plant import PendulumParams, linear_model

TS = 1e-3
KP = (1.2, 8.0, -45.0, -6.0, 0.004, 0.0002)
KI = (0.5, 0.3, -10.0, -1.0, 0.0, 0.0)
X0 = np.array([0.02, 0.0, 0.05, 0.0, 0.0, 0.0])


def _drive(block, x, n, Ad, Bd, applied=None):
    """n periods of the linear plant under ``block`` (x in eq. 22 order); with
    ``applied`` the actuator delivers applied(u) and the block tracks it (twice: the
    second call in a period must do nothing). Returns (u, w, flags) per period and x."""
    out = []
    for _ in range(n):
        u = block.step(tuple(float(v) for v in x))
        if applied is not None:
            u = applied(u)
            block.track(u)
            block.track(u + 0.25)  # ignored: tracked already in this period
        out.append((u, block.w, block.flags, block.u_req))
        x = Ad @ x + Bd[:, 0] * u
    return out, x


def _make(kind):
    if kind == "P":
        return StateP(KP, TS, u_min=-0.3, u_max=0.3, rate_limit=200.0)
    return StatePI(KP, KI, TS, u_min=-0.3, u_max=0.3, rate_limit=200.0, antiwindup=kind)


@pytest.mark.parametrize("kind", ["none", "clamping", "back-calculation", "tracking", "P"])
def test_restore_of_a_snapshot_continues_bit_for_bit_in_a_fresh_block(kind):
    A, B, _ = linear_model()
    Ad, Bd = discretize(A, B, TS)
    applied = (lambda u: 0.8 * u) if kind == "tracking" else None
    whole = _make(kind)
    first, x_mid = _drive(whole, X0.copy(), 150, Ad, Bd, applied)
    state = whole.snapshot()
    rest, _ = _drive(whole, x_mid.copy(), 300, Ad, Bd, applied)

    other = _make(kind)
    _drive(other, X0.copy(), 7, Ad, Bd, applied)  # somewhere else entirely
    other.restore(state)
    assert other.snapshot() == state
    again, _ = _drive(other, x_mid.copy(), 300, Ad, Bd, applied)
    assert again == rest  # floats compared exactly
    assert any(f for _, _, f, _ in first + rest)  # the limits acted: flags were raised


def test_the_tracking_latch_is_part_of_the_state():
    b = StatePI(KP, KI, TS, u_min=-0.1, u_max=0.1, antiwindup="tracking")
    b.step((0.0, 0.0, 0.05, 0.0, 0.0, 0.0))  # saturates
    before = b.snapshot()
    assert before.tracked is False
    b.track(0.05)
    after = b.snapshot()
    assert after.tracked is True and after.w != before.w
    twin = StatePI(KP, KI, TS, u_min=-0.1, u_max=0.1, antiwindup="tracking")
    twin.restore(after)
    twin.track(-0.05)  # a second track in the same period: no correction
    assert twin.snapshot() == after
    twin.restore(before)
    twin.track(0.05)  # before the period's track: it corrects, as the original did
    assert twin.snapshot() == after


def test_statep_state_has_no_integrator():
    b = StateP(KP, TS)
    b.step(tuple(X0))
    s = b.snapshot()
    assert (s.w, s.tracked) == (0.0, False)
    b.restore(BlockState(w=5.0, u=0.1, u_req=0.2, flags=FLAG_HELD, k=9, tracked=True))
    assert (b.w, b.u, b.u_req, b.flags, b.k) == (0.0, 0.1, 0.2, FLAG_HELD, 9)


def test_statepi_law_is_the_paper_convention():
    b = StatePI(KP, KI, 2e-3, rate_limit=50.0, antiwindup="back-calculation", Kb=80.0,
                u_min=-1e9, u_max=1e9)
    law = b.law
    assert law.gain == KP and law.antiwindup == "back-calculation"
    assert law.ts_ki == tuple(2e-3 * v for v in KI)
    assert law.ts_kb == 2e-3 * 80.0 and law.du == 50.0 * 2e-3
    # one step by hand from the law: u_req = gain·x + w; inside the limits without a rate
    # limit w += ts_ki·x
    free = StatePI(KP, KI, 2e-3, antiwindup="back-calculation", u_min=-1e9, u_max=1e9)
    x = (0.01, -0.02, 0.003, 0.1, 2.0, -30.0)
    w0 = free.w = 0.3
    law = free.law
    u = free.step(x)
    assert u == free.u_req == pytest.approx(
        math.fsum(g * v for g, v in zip(law.gain, x, strict=True)) + w0, rel=1e-12)
    assert free.w == pytest.approx(
        w0 + math.fsum(k * v for k, v in zip(law.ts_ki, x, strict=True)), rel=1e-12)
    # with the rate limit the step moves u by at most law.du
    assert abs(b.step(x) - b.u_safe) == b.law.du == 50.0 * 2e-3
    assert StatePI(KP, KI, TS).law.du == math.inf


def test_statep_law_is_python_controls_sign():
    ct = pytest.importorskip("control")  # python-control, the oracle of u = −K x
    A, B, _ = linear_model()
    K = ct.place(A, B, [-3, -4, -5, -6, -7, -8])[0]
    b = StateP(K, TS, u_min=-1e9, u_max=1e9)
    law = b.law
    assert law.gain == tuple(-float(k) for k in K)
    assert law.ts_ki == (0.0,) * 6 and law.ts_kb == 0.0 and law.antiwindup == "none"
    x = np.array([0.01, 0.0, 0.02, 0.0, 1.0, 0.0])
    assert b.step(tuple(x)) == pytest.approx(float(-K @ x), rel=1e-12)


def _feed(est, ys, us):
    out = []
    for (y, valid), u in zip(ys, us, strict=True):
        out.append(tuple(est.update(Measurement(0.0, *y, valid=valid), u)))
    return out


def test_estimator_restore_continues_bit_for_bit_including_the_start_latch():
    p = PendulumParams()
    rng = np.random.default_rng(3)
    ys = [((float(a), float(b), float(c)), i % 17 != 5)
          for i, (a, b, c) in enumerate(rng.normal(0.0, [0.01, 0.02, 3.0], (400, 3)))]
    us = [float(v) for v in rng.normal(0.0, 0.5, 400)]
    ys[0] = (ys[0][0], False)  # the first measurement invalid: the latch is still open
    whole = Estimator.kalman(p, TS)
    _feed(whole, ys[:1], us[:1])
    at_start = whole.snapshot()
    assert at_start.started is False
    rest = _feed(whole, ys[1:], us[1:])
    assert whole.snapshot().started is True

    other = Estimator.kalman(p, TS)
    _feed(other, ys[:50], us[:50])
    other.restore(at_start)
    assert other.snapshot() == at_start
    # the first valid measurement after the restore initialises x̂ = C⁺ y, as in `whole`
    assert _feed(other, ys[1:], us[1:]) == rest


def test_estimator_state_of_the_wrong_length_is_refused():
    est = Estimator.kalman(PendulumParams(), TS)
    with pytest.raises(ControlConfigError, match="3 values"):
        est.restore(EstimatorState((0.0, 0.0, 0.0), True))
