"""Discrete control blocks (state-PI, state-P) and the state estimator, run at Ts.

Sign convention: u = Kp x + KI ∫x for :class:`StatePI` (the paper's eq. 3), u = −K x for
:class:`StateP` (Ackermann, python-control's convention); u in V relative to the valve
neutral, states in the order of eq. (22).
"""

from .blocks import (
    ANTIWINDUP_MODES,
    DEFAULT_KB,
    FAULT_OUTPUTS,
    ControlConfigError,
    StateP,
    StatePI,
)
from .estimator import DEFAULT_RESOLUTION, Estimator, discretize

__all__ = [
    "ANTIWINDUP_MODES",
    "DEFAULT_KB",
    "DEFAULT_RESOLUTION",
    "FAULT_OUTPUTS",
    "ControlConfigError",
    "Estimator",
    "StateP",
    "StatePI",
    "discretize",
]
