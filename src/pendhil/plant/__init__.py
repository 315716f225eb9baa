"""The plant: parameters (Appendix) and the linear model (eqs. 24–25)."""

from .linear import OUTPUT_NAMES, STATE_NAMES, STATE_UNITS, linear_model
from .params import (
    FRICTION_MODELS,
    TD_COUPLINGS,
    ParameterError,
    PendulumParams,
    params_from_mapping,
)

__all__ = [
    "FRICTION_MODELS",
    "OUTPUT_NAMES",
    "STATE_NAMES",
    "STATE_UNITS",
    "TD_COUPLINGS",
    "ParameterError",
    "PendulumParams",
    "linear_model",
    "params_from_mapping",
]
