"""Design library: canonical form, state-PI pole placement (Theorem 1) and Ackermann.

Sign conventions: state-PI u = Kp x + KI ∫x (paper, eq. 3) with the integral as one
scalar state w' = KI·x; Ackermann's K is for u = −K x (python-control's convention).
Every design checks the loop it returns against the requested poles (:mod:`.accuracy`).
Errors are :class:`DesignError` subclasses (see :mod:`.errors` for the policy on
unstable requested poles).
"""

from .accuracy import PoleAccuracy
from .ackermann import AckermannResult, ackermann, ackermann_design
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
    InaccurateDesignError,
    InaccurateDesignWarning,
    NotSingleInputError,
    PoleConjugateError,
    PoleCountError,
    ShapeError,
    UncontrollableError,
    UnstableDesignError,
    UnstablePoleError,
    UnstablePoleWarning,
)
from .loops import augmented_matrix, discrete_augmented_matrix, match_poles
from .poles import check_poles, desired_polynomial, parse_poles, zero_cluster
from .sensitivity import sensitivity_report
from .statepi import StatePIResult, statepi_gains

__all__ = [
    "CONTROLLABILITY_MARGIN",
    "AckermannResult",
    "DesignError",
    "Frobenius",
    "InaccurateDesignError",
    "InaccurateDesignWarning",
    "NotSingleInputError",
    "PoleAccuracy",
    "PoleConjugateError",
    "PoleCountError",
    "ShapeError",
    "StatePIResult",
    "UncontrollableError",
    "UnstableDesignError",
    "UnstablePoleError",
    "UnstablePoleWarning",
    "ackermann",
    "ackermann_design",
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
    "match_poles",
    "parse_poles",
    "sensitivity_report",
    "statepi_gains",
    "zero_cluster",
    "zoh",
]
