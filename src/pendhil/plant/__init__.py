"""The plant: parameters (Appendix, the pneumatic actuator's parameter sets), the linear
model (eqs. 24–25) and the pneumatic actuator's numpy model (docs/pneumatic-model.md)."""

from .linear import OUTPUT_NAMES, STATE_NAMES, STATE_UNITS, linear_model
from .params import (
    ACTUATORS,
    ENUM_PARAMETERS,
    FRICTION_MODELS,
    TD_COUPLINGS,
    TEXT_PARAMETERS,
    ParameterError,
    PendulumParams,
    params_from_mapping,
)
from .pneumatic import PaperForm, closed_form, equivalent_params, fitted_form
from .sets import PARAMETER_SETS, SOURCES, parameter_set

__all__ = [
    "ACTUATORS",
    "ENUM_PARAMETERS",
    "FRICTION_MODELS",
    "OUTPUT_NAMES",
    "PARAMETER_SETS",
    "SOURCES",
    "STATE_NAMES",
    "STATE_UNITS",
    "TD_COUPLINGS",
    "TEXT_PARAMETERS",
    "PaperForm",
    "ParameterError",
    "PendulumParams",
    "closed_form",
    "equivalent_params",
    "fitted_form",
    "linear_model",
    "parameter_set",
    "params_from_mapping",
]
