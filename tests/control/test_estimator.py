"""The estimator: Kalman gain against python-control's dlqe, placement, and convergence on
the linear model from quantised, noisy y = [x, θ, F]."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import place_poles

from pendhil.control import DEFAULT_RESOLUTION, ControlConfigError, Estimator, discretize
from pendhil.loop import Measurement
from pendhil.plant import PendulumParams, linear_model

TS = 1e-3
T_D = PendulumParams().T_D


def test_discretize_matches_python_control_zoh():
    ct = pytest.importorskip("control")  # python-control, the oracle
    A, B, _ = linear_model()
    Ad, Bd = discretize(A, B, TS)
    sysd = ct.c2d(ct.ss(A, B, np.eye(6), 0), TS, method="zoh")
    assert np.allclose(Ad, sysd.A, rtol=1e-10, atol=1e-12)
    assert np.allclose(Bd, sysd.B, rtol=1e-10, atol=1e-12)


def test_kalman_gain_matches_python_control_dlqe():
    ct = pytest.importorskip("control")  # python-control, the oracle
    est = Estimator.kalman(ts=TS, noise=(1e-5, 1e-4, 0.5))
    # python-control gives the predictor gain L = Ad M of x̂[k+1|k]
    L, _, _ = ct.dlqe(est.Ad, np.eye(6), est.C, est.Q, est.R)
    assert np.allclose(L, est.Ad @ est.M, rtol=1e-6, atol=1e-9)
    assert np.all(np.abs(est.error_poles) < 1.0)


def test_luenberger_places_the_error_poles():
    poles = [-40, -45, -50, -55, -60, -65]
    est = Estimator.luenberger(ts=TS, poles=poles)
    z = np.linalg.eigvals((np.eye(6) - est.M @ est.C) @ est.Ad)
    assert np.allclose(np.sort(np.log(z.real)) / TS, np.sort(poles), atol=1e-6)


def _quantise(v, q):
    return q * round(v / q)


def test_estimate_converges_on_quantised_noisy_measurements():
    """The linear plant under a stabilising true-state feedback plus a small excitation;
    encoders quantised (no analog noise), the force with 0.3 N noise and its
    quantisation. The estimator starts at zero while the unmeasured states start far
    away; after 0.5 s every state is tracked to sensor-level error."""
    A, B, C = linear_model()
    Ad, Bd = discretize(A, B, TS)
    noise = (0.0, 0.0, 0.3)
    est = Estimator.kalman(ts=TS, noise=noise)
    est.init_from_first = False
    rng = np.random.default_rng(1)
    zp = np.exp(np.array([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -6]) * TS)
    K = place_poles(Ad, Bd, zp).gain_matrix[0]
    x = np.array([0.01, -0.2, 0.02, 0.5, 2.0, -200.0])
    u = 0.0
    errs = []
    for k in range(1500):
        meas = (x[0], x[2], x[4] + T_D * x[5])  # the pressures measure F_a = F + T_D·Ḟ
        y = [_quantise(v + rng.normal(0, s), q)
             for v, s, q in zip(meas, noise, DEFAULT_RESOLUTION, strict=True)]
        xh = np.array(est.update(Measurement(k * TS, *y), u))
        errs.append(xh - x)
        u = float(-K @ x) + 0.01 * math.sin(2 * math.pi * 3 * k * TS)
        x = Ad @ x + Bd[:, 0] * u
    errs = np.array(errs)
    initial = np.abs(errs[0])
    late_max = np.max(np.abs(errs[500:]), axis=0)
    late_std = np.std(errs[500:], axis=0)
    # measured states: within a few quantisation steps / the force noise
    assert late_max[0] < 2e-5 and late_max[2] < 1e-3 and late_max[4] < 1.0
    # unmeasured states: learnt from far away, residual noise well below the start error
    assert np.all(late_std[[1, 3, 5]] < 0.3 * initial[[1, 3, 5]])
    assert late_max[1] < 0.05 and late_max[3] < 1.0 and late_max[5] < 400.0


def test_invalid_measurement_predicts_only():
    est = Estimator.kalman(ts=TS)
    est.update(Measurement(0.0, 0.001, 0.01, 1.0), 0.0)
    x_before = np.array(est.xhat)
    got = np.array(est.update(Measurement(TS, math.nan, math.nan, math.nan, valid=False), 0.3))
    assert np.allclose(got, est.Ad @ x_before + est.Bd * 0.3, rtol=1e-12, atol=1e-15)


def test_first_measurement_initialises_measured_states():
    est = Estimator.kalman(ts=TS)
    got = est.update(Measurement(0.0, 0.002, 0.01, 3.0), 0.0)
    assert list(got) == pytest.approx([0.002, 0.0, 0.01, 0.0, 3.0, 0.0])


def test_unstable_error_dynamics_are_rejected():
    A, B, C = linear_model()
    Ad, Bd = discretize(A, B, TS)
    with pytest.raises(ControlConfigError, match="unstable"):
        Estimator(Ad, Bd, C, np.zeros((6, 3)))


@pytest.mark.parametrize("n, p", [(6, 3), (2, 1)])
def test_update_equals_the_matrix_recursion(n, p):
    """x̂_k = (I − M C)(Ad x̂_{k−1} + Bd u_{k−1}) + M y_k, computed with numpy."""
    rng = np.random.default_rng(3)
    if n == 6:
        est = Estimator.kalman(ts=TS)
        Ad, Bd, C, M = est.Ad, est.Bd, est.C, est.M
    else:
        Ad = np.array([[1.0, 1e-3], [0.0, 0.99]])
        Bd = np.array([0.0, 1e-3])
        C = np.array([[1.0, 0.0]])
        M = np.array([[0.5], [2.0]])
        est = Estimator(Ad, Bd, C, M, init_from_first=False)
    est.init_from_first = False
    xh = np.zeros(n)
    for k in range(50):
        y = rng.normal(size=3)
        u = float(rng.normal())
        m = Measurement(k * TS, *y)
        got = np.array(est.update(m, u))
        pred = Ad @ xh + Bd * u
        xh = pred + M @ (y[:p] - C @ pred)
        assert np.allclose(got, xh, rtol=1e-12, atol=1e-12)


# ---- bad estimator inputs: named errors, never a scipy traceback ------------------------

from pendhil.design import (  # noqa: E402
    DesignError,
    PoleConjugateError,
    PoleCountError,
    UnstablePoleError,
)
from pendhil.errors import PendhilError  # noqa: E402

NAN = float("nan")


@pytest.mark.parametrize("poles, cls, text", [
    ((-40, -45), PoleCountError, "2 estimator poles given, 6 needed"),
    ((-40, -45, -50, -55, -60, -65, -70), PoleCountError, "7 estimator poles"),
    ((-40, -40, -40, -40, -45, -50), None, "repeated 4 times"),
    ((-40, -40, -40, -40, -40, -40), None, "repeated 6 times"),
    ((-40 + 5j, -45, -50, -55, -60, -65), PoleConjugateError, "no conjugate"),
    ((-40 + 5j, -40 + 5j, -50, -55, -60, -65), PoleConjugateError, "no conjugate"),
    ((40, -45, -50, -55, -60, -65), UnstablePoleError, "Re < 0"),
    ((0, -45, -50, -55, -60, -65), UnstablePoleError, "Re < 0"),
    ((NAN, -45, -50, -55, -60, -65), DesignError, "estimator poles must be finite"),
    ((float("inf"), -45, -50, -55, -60, -65), DesignError, "must be finite"),
    (("a", -45), None, "must be numbers"),
])
def test_luenberger_bad_poles_are_named_errors(poles, cls, text):
    from pendhil.control.estimator import EstimatorPoleError

    with pytest.raises(PendhilError, match=text.replace("(", r"\(")) as exc:
        Estimator.luenberger(ts=TS, poles=poles)
    assert isinstance(exc.value, cls or EstimatorPoleError)
    # the old code's failure was scipy's own ValueError from place_poles, for the same input
    if cls is None and not isinstance(poles[0], str):
        A, B, C = linear_model()
        Ad, _ = discretize(A, B, TS)
        with pytest.raises(ValueError, match="repeated more than rank"):
            place_poles(Ad.T, (C @ Ad).T, np.exp(np.asarray(poles) * TS))


def test_luenberger_allowed_multiplicity_still_places():
    est = Estimator.luenberger(ts=TS, poles=(-40, -40, -40, -45, -45, -50))
    want = np.exp(np.array([-40, -40, -40, -45, -45, -50]) * TS)
    assert np.sort(np.abs(est.error_poles)) == pytest.approx(np.sort(want), rel=1e-6)


@pytest.mark.parametrize("kw, text", [
    ({"force_noise": -1.0}, "force_noise must be finite and >= 0"),
    ({"torque_noise": NAN}, "torque_noise must be finite"),
    ({"actuator_noise": float("inf")}, "actuator_noise must be finite"),
    ({"state_noise": -1e-9}, "state_noise"),
    ({"force_noise": "20"}, "force_noise must be a number"),
    ({"force_noise": True}, "force_noise must be a number"),
    ({"noise": (NAN, 0.0, 0.0)}, r"noise\[0\] must be finite"),
    ({"noise": (0.0, -1.0, 0.0)}, r"noise\[1\]"),
    ({"resolution": (1e-5, 1e-3)}, "resolution needs 3 values"),
    ({"resolution": (1e-5, 1e-3, None)}, r"resolution\[2\] must be a number"),
    ({"noise": 5.0}, "noise needs 3 values"),
    ({"ts": -1e-3}, "sample period"),
    ({"ts": NAN}, "sample period"),
])
def test_kalman_bad_noise_is_a_named_error(kw, text):
    with pytest.raises(ControlConfigError, match=text):
        Estimator.kalman(**kw)
