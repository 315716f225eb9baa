"""A plant FMU built by another tool (pythonfmu): the linearised pendulum (eq. 24) in
degrees and a valve command in percent of ±5 V, stepped exactly (zero-order hold).

Its variables are named and scaled unlike pendhil's, so ``pendhil sim --fmu … --map``
must convert: theta (rad) = phi_deg·π/180, u (V) = valve_pct·0.05, x (m) = pos_mm·1e-3.
The physics are pendhil's linear model of the default scenario's plant (viscous friction,
consistent coupling), discretised at the first step size.
"""

from __future__ import annotations

import math

from pythonfmu import (
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Real,
)

OUTPUTS = ("pos_mm", "vel_mm_s", "phi_deg", "omega_deg_s", "force", "force_rate")
SCALE = (1e3, 1e3, 180.0 / math.pi, 180.0 / math.pi, 1.0, 1.0)


class LinearPendulum(Fmi2Slave):
    """x_{k+1} = Φ(h) x_k + Γ(h) u over each step of h (u held): eq. 24, viscous friction."""

    author = "pendhil tests"
    description = "linear pneumatic pendulum in degrees and percent (pythonfmu)"

    def __init__(self, **kwargs: object) -> None:
        super().__init__(**kwargs)
        self.valve_pct = 0.0
        for name in OUTPUTS:
            setattr(self, name, 0.0)
        self.register_variable(Real("valve_pct", causality=Fmi2Causality.input))
        for name in OUTPUTS:
            self.register_variable(Real(name, causality=Fmi2Causality.output,
                                        variability=Fmi2Variability.continuous,
                                        initial=Fmi2Initial.exact))
        self._phi: dict[float, tuple[object, object]] = {}

    def _zoh(self, h: float) -> tuple[object, object]:
        if h not in self._phi:
            import numpy as np
            import scipy.linalg as sla

            from pendhil.plant import PendulumParams, linear_model

            A, B, _ = linear_model(PendulumParams(friction="viscous", td_coupling="consistent"))
            n = A.shape[0]
            M = np.zeros((n + 1, n + 1))
            M[:n, :n], M[:n, n] = A, B.ravel()
            E = sla.expm(M * h)
            self._phi[h] = (E[:n, :n], E[:n, n])
        return self._phi[h]

    def do_step(self, current_time: float, step_size: float) -> bool:
        import numpy as np

        phi, gam = self._zoh(step_size)
        x = np.array([getattr(self, n) / s for n, s in zip(OUTPUTS, SCALE, strict=True)])
        x = phi @ x + gam * (self.valve_pct * 0.05)
        for name, s, v in zip(OUTPUTS, SCALE, x, strict=True):
            setattr(self, name, float(v) * s)
        return True
