"""Design library: canonical form, state-PI pole placement (Theorem 1) and Ackermann.

Sign conventions: state-PI u = Kp x + KI ∫x (paper, eq. 3) with the integral as one
scalar state w' = KI·x; Ackermann's K is for u = −K x (python-control's convention).
Errors are :class:`DesignError` subclasses (see :mod:`.errors` for the policy on
unstable requested poles).
"""

from .ackermann import ackermann
from .canonical import (
    CONTROLLABILITY_MARGIN,
    Frobenius,
    characteristic_polynomial,
    check_controllable,
    controllability_matrix,
    controllability_ratio,
    frobenius,
)
from .discrete import delta_model, delta_poles, zoh
from .errors import (
    DesignError,
    NotSingleInputError,
    PoleConjugateError,
    PoleCountError,
    ShapeError,
    UncontrollableError,
    UnstablePoleError,
    UnstablePoleWarning,
)
from .poles import check_poles, desired_polynomial, parse_poles, zero_cluster
from .statepi import (
    StatePIResult,
    augmented_matrix,
    discrete_augmented_matrix,
    sensitivity_report,
    statep_diagnostics,
    statepi_gains,
)

__all__ = [
    "CONTROLLABILITY_MARGIN",
    "DesignError",
    "Frobenius",
    "NotSingleInputError",
    "PoleConjugateError",
    "PoleCountError",
    "ShapeError",
    "StatePIResult",
    "UncontrollableError",
    "UnstablePoleError",
    "UnstablePoleWarning",
    "ackermann",
    "augmented_matrix",
    "characteristic_polynomial",
    "check_controllable",
    "check_poles",
    "controllability_matrix",
    "controllability_ratio",
    "delta_model",
    "delta_poles",
    "desired_polynomial",
    "discrete_augmented_matrix",
    "frobenius",
    "parse_poles",
    "sensitivity_report",
    "statep_diagnostics",
    "statepi_gains",
    "zero_cluster",
    "zoh",
]
