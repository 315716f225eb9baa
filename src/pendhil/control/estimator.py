"""Discrete state estimator: the six states from the measured y = [x, θ, F_a].

The measured force is what a rig's two pressure sensors give, F_a = A_p (p_A − p_B): the
force that acts on the slider, F + T_D·Ḟ in the linear model of eq. (24) (not the state F
of eq. 25). So the output matrix (:func:`measurement_matrix`) has the rows
[1 0 0 0 0 0], [0 0 1 0 0 0] and [0 0 0 0 1 T_D].

Current-form observer on the ZOH discretisation (Ad, Bd) of the linear model (eq. 24)::

    x̂⁻_k = Ad x̂_{k−1} + Bd u_{k−1}              (prediction with the applied input)
    x̂_k  = x̂⁻_k + M (y_k − C x̂⁻_k)              (correction with this period's y)

so the estimate used by the controller at step k already contains y_k. The error obeys
e_k = (I − M C) Ad e_{k−1}. The gain M comes from

* :meth:`Estimator.kalman` — the steady-state Kalman filter (discrete Riccati equation,
  scipy): process noise as a force on the slider (friction the linear model leaves out,
  disturbances) and on the pendulum, measurement noise from the sensors' quantisation
  steps (q²/12) and noise levels;
* :meth:`Estimator.luenberger` — placement of the eigenvalues of (I − M C) Ad, given as
  continuous poles p (z = e^{p·Ts}).

The design uses numpy/scipy once (and is cached, :mod:`pendhil.designcache`: the same
matrices, bit for bit, without scipy); :meth:`Estimator.update` runs on plain floats with
precomputed Φ = (I − M C) Ad, Γ = (I − M C) Bd: x̂_k = Φ x̂_{k−1} + Γ u_{k−1} + M y_k.
An invalid measurement (``m.valid`` False) or a non-finite y gives the prediction only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..design.discrete import check_ts
from ..design.errors import UnstablePoleError
from ..design.poles import check_poles
from ..designcache import cached
from ..loop import Measurement
from ..plant import PendulumParams, linear_model
from .blocks import ControlConfigError

#: The source the cached designs depend on (:mod:`pendhil.designcache`): this module, the
#: design package (ts and pole checks) and the plant package (the linear model).
DESIGN_CODE = (Path(__file__), Path(__file__).parents[1] / "design",
               Path(__file__).parents[1] / "plant")

#: Generic sensor resolutions (quantisation steps, SI) for an estimator built without
#: any: a 10 µm linear encoder on the slider, a 2^14-count rotary encoder on the pendulum
#: (2π/16384 rad), the cylinder force from two 12-bit pressure sensors over 10 bar,
#: A_p·(10 bar/4096)·√2. These are NOT the CAN wire's steps (the DBC's 2π/40000 rad and
#: 20 Pa counts are finer): the HIL loop and ``resolution = "wire"`` scenarios use
#: :func:`pendhil.hil.session.wire_resolution`, which reads them from the DBC.
DEFAULT_RESOLUTION = (1e-5, 2.0 * math.pi / 16384, 1.8e-4 * 10e5 / 4096 * math.sqrt(2.0))


def discretize(A: ArrayLike, B: ArrayLike, ts: float
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Zero-order-hold (Ad, Bd) of ẋ = A x + B u at period ts (matrix exponential)."""
    from scipy.linalg import expm  # lazy: scipy.linalg costs ≈ 0.1 s to import

    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = A
    big[:n, n:] = B
    e = expm(big * ts)
    return e[:n, :n], e[:n, n:]


def measurement_matrix(params: PendulumParams) -> NDArray[np.float64]:
    """The 3×6 output matrix of y = [x, θ, F_a] on the states of eq. (24): the force row
    is [0 0 0 0 1 T_D] (F_a = F + T_D·Ḟ, what the chamber pressures measure)."""
    C = np.zeros((3, 6))
    C[0, 0] = C[1, 2] = C[2, 4] = 1.0
    C[2, 5] = params.T_D
    return C


class EstimatorPoleError(ControlConfigError):
    """Luenberger poles that cannot be placed (repeated too often, or placement failed)."""


def _ts(ts: float) -> float:
    try:
        return check_ts(ts)
    except (TypeError, ValueError):
        raise ControlConfigError(
            f"estimator sample period ts must be a positive number of seconds, got {ts!r}"
        ) from None


def _check_noise(name: str, value: object) -> float:
    """``value`` as a float; ControlConfigError naming ``name`` unless finite and ≥ 0."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise ControlConfigError(f"Kalman {name} must be a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v >= 0.0):
        raise ControlConfigError(f"Kalman {name} must be finite and >= 0, got {value!r}")
    return v


def _noise_triple(name: str, values: Sequence[float]) -> list[float]:
    try:
        items = list(values)
    except TypeError:
        raise ControlConfigError(
            f"Kalman {name} needs 3 values (x, theta, F), got {values!r}") from None
    if len(items) != 3:
        raise ControlConfigError(
            f"Kalman {name} needs 3 values (x, theta, F), got {len(items)}")
    return [_check_noise(f"{name}[{i}]", v) for i, v in enumerate(items)]


def _pole_array(poles: Sequence[complex]) -> NDArray[np.complex128]:
    try:
        return np.atleast_1d(np.asarray(poles, dtype=complex)).ravel()
    except (TypeError, ValueError):
        raise EstimatorPoleError(f"estimator poles must be numbers, got {poles!r}") from None


def _poles_text(p: NDArray[np.complex128]) -> str:
    return "[" + ", ".join(f"{z.real:.6g}" if abs(z.imag) < 1e-12 else f"{z:.6g}"
                           for z in p) + "]"


def _check_multiplicity(p: NDArray[np.complex128], outputs: int) -> None:
    """EstimatorPoleError if a pole is repeated more than ``outputs`` times (within 1e-9
    relative): place_poles cannot place a pole more often than rank(C) = outputs."""
    for z in p:
        count = int(np.sum(np.abs(p - z) <= 1e-9 * max(1.0, abs(z))))
        if count > outputs:
            raise EstimatorPoleError(
                f"estimator pole {z:.6g} is repeated {count} times; with {outputs} measured "
                f"outputs a pole can be placed at most {outputs} times — spread them out "
                f"(poles {_poles_text(p)})")


@dataclass(frozen=True)
class EstimatorState:
    """Everything an :class:`Estimator` carries from one update to the next: ``xhat`` the
    estimate x̂ (eq. 22 order, SI units), ``started`` whether it has taken a valid
    measurement since its start or :meth:`Estimator.reset` (with ``init_from_first`` the
    first one sets x̂ = C_init⁺ y instead of correcting)."""

    xhat: tuple[float, ...]
    started: bool


def _kalman_design(p: PendulumParams, ts: float, t: float, noises: tuple[float, ...],
                   res: Sequence[float], sig: Sequence[float]) -> dict[str, Any]:
    """The matrices of :meth:`Estimator.kalman` (its docstring): Ad, Bd, C, the gain M,
    C_init, Q and R; ``t`` is ``ts`` checked."""
    from scipy.linalg import solve_discrete_are  # lazy: scipy.linalg costs ≈ 0.1 s

    force_noise, torque_noise, actuator_noise, state_noise = noises
    A, B, _ = linear_model(p)
    C = measurement_matrix(p)
    Ad, Bd = discretize(A, B, t)
    den = 4.0 * p.m_s + p.m_p
    g_force = np.array([0, 4.0 / den, 0, -3.0 / (p.L * den), 0, 0])
    # torque τ on the pendulum (linearised Lagrange equations of the uniform rod on the
    # free slider): ẍ gains −3τ/(L (4 m_s + m_p)), θ̈ gains
    # 3τ (m_s + m_p) / (m_p L² (4 m_s + m_p)).
    g_torque = np.array([0, -3.0 / (p.L * den), 0,
                         3.0 * (p.m_s + p.m_p) / (p.m_p * p.L**2 * den), 0, 0])
    g_act = np.array([0, 0, 0, 0, 0, 1.0])
    Q = (np.outer(g_force, g_force) * force_noise**2
         + np.outer(g_torque, g_torque) * torque_noise**2
         + np.outer(g_act, g_act) * actuator_noise**2) * ts
    Q += np.eye(6) * state_noise
    R = np.diag([q * q / 12.0 + s * s + 1e-18 for q, s in zip(res, sig, strict=True)])
    P = solve_discrete_are(Ad.T, C.T, Q, R)  # a-priori covariance
    M = P @ C.T @ np.linalg.inv(C @ P @ C.T + R)
    return {"Ad": Ad, "Bd": Bd, "C": C, "M": M, "C_init": linear_model(p)[2], "Q": Q, "R": R}


def _luenberger_design(p: PendulumParams, t: float, pl: NDArray[np.complex128]
                       ) -> dict[str, Any]:
    """The matrices of :meth:`Estimator.luenberger` (its docstring) for checked poles
    ``pl`` at the checked period ``t``: Ad, Bd, C, the gain M, C_init."""
    from scipy.signal import place_poles  # lazy: scipy.signal costs ~0.4 s to import

    A, B, _ = linear_model(p)
    C = measurement_matrix(p)
    Ad, Bd = discretize(A, B, t)
    zp = np.exp(pl * t)
    # eig((I − M C) Ad) = eig(Ad − M (C Ad)) = eig(Ad^T − (C Ad)^T M^T)
    try:
        res = place_poles(Ad.T, (C @ Ad).T, zp)
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise EstimatorPoleError(
            f"estimator poles {_poles_text(pl)}: scipy's place_poles failed: {exc}") from None
    return {"Ad": Ad, "Bd": Bd, "C": C, "M": res.gain_matrix.T, "C_init": linear_model(p)[2]}


class Estimator:
    """Current-form linear observer x̂_k = Φ x̂_{k−1} + Γ u_{k−1} + M y_k (implements
    :class:`pendhil.loop.Estimator`).

    ``Ad`` (n×n), ``Bd`` (n×1), ``C`` (p×n, p ≤ 3: its rows measure the first p of
    (x, θ, F) of the :class:`Measurement`) and the gain ``M`` (n×p) define it; use the
    :meth:`kalman` or :meth:`luenberger` constructors for the pendulum. With
    ``init_from_first`` the first valid measurement sets the measured states directly
    (x̂ = C_init⁺ y, C_init defaulting to C) instead of correcting from x̂ = x0; the
    pendulum's constructors take C_init = the selection of x, θ, F, so the first F_a
    sets F̂ with Ḟ̂ = 0 (a plant at rest, where F_a = F).
    """

    def __init__(self, Ad: ArrayLike, Bd: ArrayLike, C: ArrayLike, M: ArrayLike, *,
                 x0: Sequence[float] | None = None, init_from_first: bool = True,
                 C_init: ArrayLike | None = None) -> None:
        Ad = np.asarray(Ad, dtype=float)
        n = Ad.shape[0]
        Bd = np.asarray(Bd, dtype=float).reshape(n)
        C = np.asarray(C, dtype=float)
        M = np.asarray(M, dtype=float).reshape(n, C.shape[0])
        if Ad.shape != (n, n) or C.shape[1] != n:
            raise ControlConfigError(f"estimator matrices do not fit: Ad {Ad.shape}, C {C.shape}")
        imc = np.eye(n) - M @ C
        self.Ad, self.Bd, self.C, self.M = Ad, Bd, C, M
        #: eigenvalues of the error dynamics (I − M C) Ad (all inside the unit circle)
        self.error_poles = np.linalg.eigvals(imc @ Ad)
        if not np.all(np.abs(self.error_poles) < 1.0):
            raise ControlConfigError(
                f"estimator error dynamics are unstable: |z| up to "
                f"{np.max(np.abs(self.error_poles)):.4g}")
        self.n = n
        #: process / measurement noise covariances of a Kalman design (None otherwise)
        self.Q: NDArray[np.float64] | None = None
        self.R: NDArray[np.float64] | None = None
        self._phi = tuple(tuple(float(v) for v in row) for row in imc @ Ad)
        self._gam = tuple(float(v) for v in imc @ Bd)
        self._m = tuple(tuple(float(v) for v in row) for row in M)
        self._adr = tuple(tuple(float(v) for v in row) for row in Ad)
        self._bd = tuple(float(v) for v in Bd)
        self._cpinv = np.linalg.pinv(C if C_init is None else np.asarray(C_init, dtype=float))
        # the pendulum (6 states, 3 outputs): one flat row per state, unrolled in update()
        self._fast = n == 6 and C.shape[0] == 3
        self._rows6 = tuple((g, *mi, *row) for g, mi, row in
                            zip(self._gam, self._m, self._phi, strict=True))
        self.init_from_first = init_from_first
        self._x0 = [0.0] * n if x0 is None else [float(v) for v in x0]
        self.xhat: list[float] = list(self._x0)
        self._new: list[float] = [0.0] * n
        self._started = False

    # ---- the exact floats update() multiplies with (read-only; the controller FMU's
    # estimator takes these, so its estimate is bit-identical) -------------------------
    @property
    def phi_rows(self) -> tuple[tuple[float, ...], ...]:
        """Φ = (I − M C) Ad, row by row: x̂ ← Φ x̂ + Γ u + M y (a valid measurement)."""
        return self._phi

    @property
    def gamma(self) -> tuple[float, ...]:
        """Γ = (I − M C) Bd."""
        return self._gam

    @property
    def m_rows(self) -> tuple[tuple[float, ...], ...]:
        """The gain M, row by row."""
        return self._m

    @property
    def ad_rows(self) -> tuple[tuple[float, ...], ...]:
        """Ad row by row: the prediction x̂ ← Ad x̂ + Bd u (no valid measurement)."""
        return self._adr

    @property
    def bd(self) -> tuple[float, ...]:
        """Bd."""
        return self._bd

    @property
    def c_pinv_rows(self) -> tuple[tuple[float, ...], ...]:
        """C_init⁺ (pseudo-inverse) row by row: the first valid y sets x̂ = C_init⁺ y."""
        return tuple(tuple(float(v) for v in row) for row in self._cpinv)

    @property
    def x0(self) -> tuple[float, ...]:
        """The initial estimate (what :meth:`reset` returns to)."""
        return tuple(self._x0)

    # ---- constructors for the pendulum -----------------------------------------------
    @classmethod
    def kalman(cls, params: PendulumParams | None = None, ts: float = 1e-3, *,
               force_noise: float = 20.0, torque_noise: float = 0.05,
               actuator_noise: float = 2000.0, state_noise: float = 1e-9,
               resolution: Sequence[float] = DEFAULT_RESOLUTION,
               noise: Sequence[float] = (0.0, 0.0, 0.0),
               x0: Sequence[float] | None = None) -> Estimator:
        """Steady-state Kalman filter for the linear pendulum at period ts.

        Process noise: white force on the slider with intensity ``force_noise`` N (the
        unmodelled stick-slip friction is tens of N), white torque on the pendulum
        ``torque_noise`` N·m and white error ``actuator_noise`` N/s² of the force model
        on Ḟ (the FMU's pressure dynamics and force limit are not the second-order
        model of eq. 24), each spread over one period (Q = G G^T σ² Ts), plus
        ``state_noise`` on every state for numerical definiteness. Measurement noise:
        R = diag(q²/12 + σ²) from the quantisation steps ``resolution`` and the noise
        standard deviations ``noise`` of [x, θ, F].
        """
        for name, value in (("force_noise", force_noise), ("torque_noise", torque_noise),
                            ("actuator_noise", actuator_noise), ("state_noise", state_noise)):
            _check_noise(name, value)
        res = _noise_triple("resolution", resolution)
        sig = _noise_triple("noise", noise)
        p = params if params is not None else PendulumParams()
        t = _ts(ts)
        noises = (force_noise, torque_noise, actuator_noise, state_noise)
        m = cached("kalman", {"params": p, "ts": ts, "noises": noises, "resolution": res,
                              "noise": sig},
                   lambda: _kalman_design(p, ts, t, noises, res, sig), code=DESIGN_CODE)
        est = cls(m["Ad"], m["Bd"], m["C"], m["M"], x0=x0, C_init=m["C_init"])
        est.Q, est.R = m["Q"], m["R"]
        return est

    @classmethod
    def luenberger(cls, params: PendulumParams | None = None, ts: float = 1e-3, *,
                   poles: Sequence[complex] = (-40, -45, -50, -55, -60, -65),
                   x0: Sequence[float] | None = None) -> Estimator:
        """Observer with the eigenvalues of (I − M C) Ad at z = e^{p·Ts} for the given
        continuous poles p (rad/s): six finite values with Re p < 0, complex ones in
        conjugate pairs, none repeated more often than there are outputs (3: the limit of
        scipy's ``place_poles``). Raises the named :class:`pendhil.design.DesignError`
        subclasses for bad poles (PoleCountError, PoleConjugateError, UnstablePoleError)
        and :class:`EstimatorPoleError` for repeated ones or a failed placement.
        """
        t = _ts(ts)
        p = params if params is not None else PendulumParams()
        A, B, _ = linear_model(p)
        C = measurement_matrix(p)
        pl = _pole_array(poles)
        try:
            pl = check_poles(pl, A.shape[0], what="estimator")
        except UnstablePoleError:
            raise UnstablePoleError(
                f"estimator poles {_poles_text(pl)} must all have Re < 0: the estimation "
                "error would grow") from None
        _check_multiplicity(pl, C.shape[0])
        m = cached("luenberger", {"params": p, "ts": t, "poles": pl},
                   lambda: _luenberger_design(p, t, pl), code=DESIGN_CODE)
        est = cls(m["Ad"], m["Bd"], m["C"], m["M"], x0=x0, C_init=m["C_init"])
        got = np.log(est.error_poles.astype(complex)) / t
        miss = max(float(np.min(np.abs(got - q))) / abs(q) for q in pl)
        if miss > 1e-3:
            raise EstimatorPoleError(
                f"estimator poles {_poles_text(pl)} were placed only to a relative error of "
                f"{miss:.2g} (achieved {_poles_text(got)}); spread them out")
        return est

    # ---- per step ---------------------------------------------------------------------
    def reset(self, x0: Sequence[float] | None = None) -> None:
        """Back to the initial estimate (or ``x0``); the next valid y re-initialises."""
        if x0 is not None:
            self._x0 = [float(v) for v in x0]
        self.xhat[:] = self._x0
        self._started = False

    def snapshot(self) -> EstimatorState:
        """The estimator's whole mutable state, for :meth:`restore`."""
        return EstimatorState(tuple(self.xhat), self._started)

    def restore(self, state: EstimatorState) -> None:
        """Continue from ``state`` (:meth:`snapshot`, or where a twin of this estimator
        left it, such as the native loop): the updates that follow are the ones that
        followed the snapshot, bit for bit. ``xhat`` is written into the estimator's own
        list. Raises :class:`ControlConfigError` for a state of another length."""
        if len(state.xhat) != self.n:
            raise ControlConfigError(f"an estimator state of {len(state.xhat)} values, "
                                     f"the estimator has {self.n}")
        self.xhat[:] = state.xhat
        self._started = state.started

    def update(self, m: Measurement, u_prev: float) -> Sequence[float]:
        """x̂_k from y_k = (m.x, m.theta, m.F) and the input u_{k−1} applied since the last
        update. The returned list is the estimator's own (overwritten next call).
        """
        y0 = m.x
        y1 = m.theta
        y2 = m.F
        xh = self.xhat
        new = self._new
        valid = m.valid and math.isfinite(y0 + y1 + y2)
        if valid and not self._started and self.init_from_first:
            self._started = True
            xs = self._cpinv @ np.array([y0, y1, y2][: self.C.shape[0]])
            for j in range(self.n):
                xh[j] = float(xs[j])
            return xh
        if valid and self._fast:
            self._started = True
            x0, x1, x2, x3, x4, x5 = xh
            for i, (g, m0, m1, m2, a0, a1, a2, a3, a4, a5) in enumerate(self._rows6):
                new[i] = (g * u_prev + m0 * y0 + m1 * y1 + m2 * y2 + a0 * x0 + a1 * x1
                          + a2 * x2 + a3 * x3 + a4 * x4 + a5 * x5)
        elif valid:
            self._started = True
            ys = (y0, y1, y2)
            for i, (row, g, mi) in enumerate(zip(self._phi, self._gam, self._m, strict=True)):
                s = g * u_prev
                for mij, yj in zip(mi, ys, strict=False):  # C's rows measure y0, y1, …
                    s += mij * yj
                for a, xj in zip(row, xh, strict=True):
                    s += a * xj
                new[i] = s
        else:
            for i, (row, g) in enumerate(zip(self._adr, self._bd, strict=True)):
                s = g * u_prev
                for a, xj in zip(row, xh, strict=True):
                    s += a * xj
                new[i] = s
        self._new = xh
        self.xhat = new
        return new
