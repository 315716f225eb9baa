"""Named errors of the design library (all are :class:`pendhil.errors.PendhilError`).

Policy for requested poles in the right half plane (or on the imaginary axis): they raise
:class:`UnstablePoleError` by default, because a stabilising design that asks for an
unstable pole is almost always a sign slip. Pass ``allow_unstable=True`` to the design
functions to design anyway; then an :class:`UnstablePoleWarning` is issued instead.
"""

from __future__ import annotations

from ..errors import PendhilError


class DesignError(PendhilError, ValueError):
    """A design request that cannot be carried out (base class of the errors below)."""


class ShapeError(DesignError):
    """A is not square, or B does not have one row per state."""


class NotSingleInputError(DesignError):
    """B has more than one column: the formulae of the paper are single-input."""


class UncontrollableError(DesignError):
    """(A, B) is not controllable within the numerical margin (singular-value test)."""


class PoleCountError(DesignError):
    """The number of requested poles does not match the order of the closed loop."""


class PoleConjugateError(DesignError):
    """A complex requested pole comes without its complex conjugate."""


class UnstablePoleError(DesignError):
    """A requested closed-loop pole has a non-negative real part."""


class UnstablePoleWarning(UserWarning):
    """Issued instead of :class:`UnstablePoleError` when ``allow_unstable=True``."""


class UnstableDesignError(DesignError):
    """The loop a design returns is not stable although every requested pole is.

    Continuous: an achieved pole with Re ≥ 0; discrete: an achieved z-pole with |z| ≥ 1.
    Never downgraded to a warning: such gains must not reach a plant.
    """


class InaccurateDesignError(DesignError):
    """The achieved closed-loop poles miss the requested ones beyond the tolerance of
    :mod:`pendhil.design.accuracy` (relative to the floating-point floor of the problem)."""


class InaccurateDesignWarning(UserWarning):
    """Issued instead of :class:`InaccurateDesignError` when ``allow_inaccurate=True``."""
