"""The plants of the paper, by name: its two numerical examples and the pendulum.

Each entry gives (A, B) and the default requested poles (the paper's choice). Example 2's
text says the added pole is −100, but its printed Δ_d(s) = 200000 + 34000 s + 2600 s² +
90 s³ + s⁴ is (s² + 20 s + 200)(s + 20)(s + 50): the added pole is −50 (a text typo).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..plant import PendulumParams, linear_model

#: The paper's six pendulum poles (Section V) before the added integrator pole.
PENDULUM_POLES = (-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5.0, -5.0)


@dataclass(frozen=True)
class Plant:
    """A named single-input plant with its default requested state-PI poles (n + 1)."""

    name: str
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    poles: tuple[complex, ...]
    description: str


def example1() -> Plant:
    """Example 1: poles 0 and −2; closed loop −4.1002 ± 3.8486j plus the added −20."""
    A = np.array([[-2.0, 0.0], [1.0, 0.0]])
    B = np.array([[1.0], [0.0]])
    return Plant("example1", A, B, (-4.1002 + 3.8486j, -4.1002 - 3.8486j, -20.0),
                 "paper Example 1 (2 states)")


def example2() -> Plant:
    """Example 2: poles ±31.305 and −100; closed loop −10 ± 10j, −20 plus the added −50."""
    A = np.array([[0.0, 1.0, 0.0], [980.0, 0.0, -2.8], [0.0, 0.0, -100.0]])
    B = np.array([[0.0], [0.0], [100.0]])
    return Plant("example2", A, B, (-10 + 10j, -10 - 10j, -20.0, -50.0),
                 "paper Example 2 (3 states; the printed Δd(s) has the added pole at −50, "
                 "not the text's −100)")


def pendulum(params: PendulumParams | None = None, added_pole: float = -20.0) -> Plant:
    """The linear pendulum of eq. (24) from the appendix parameters, six paper poles + one."""
    A, B, _ = linear_model(params)
    return Plant("pendulum", A, B, (*PENDULUM_POLES, complex(added_pole)),
                 "pneumatic inverted pendulum, eq. (24)")


PLANTS = {"pendulum": pendulum, "example1": example1, "example2": example2}


def load_plant(name_or_path: str) -> Plant:
    """A plant by name (``pendulum``, ``example1``, ``example2``) or from a file.

    Files: ``.json`` or ``.toml`` with keys ``A`` (list of rows) and ``B`` (list of rows,
    or a flat list for the single column), optional ``poles`` (numbers or strings like
    "-3+2j"); ``.npz`` with arrays ``A``, ``B`` and optional ``poles``. Raises
    :class:`DesignError` naming the file and the problem.
    """
    import json
    import tomllib
    from pathlib import Path

    from .canonical import as_system
    from .errors import DesignError
    from .poles import parse_poles

    if name_or_path in PLANTS:
        return PLANTS[name_or_path]()
    path = Path(name_or_path)
    suffix = path.suffix.lower()
    if suffix not in (".json", ".toml", ".npz"):
        raise DesignError(
            f"unknown plant {name_or_path!r}: use one of {', '.join(PLANTS)} or a .json, "
            ".toml or .npz file with matrices A and B")
    if not path.is_file():
        raise DesignError(f"plant file {path} does not exist")
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                raw = {k: data[k] for k in data.files}
        elif suffix == ".json":
            raw = json.loads(path.read_text(encoding="utf-8"))
        else:
            raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DesignError(f"cannot read plant file {path}: {exc}") from None
    if not isinstance(raw, dict) or "A" not in raw or "B" not in raw:
        raise DesignError(f"plant file {path} must define matrices 'A' and 'B'")
    try:
        A_, b = as_system(np.asarray(raw["A"], dtype=float), np.asarray(raw["B"], dtype=float))
    except (TypeError, ValueError) as exc:
        if isinstance(exc, DesignError):
            raise DesignError(f"plant file {path}: {exc}") from None
        raise DesignError(f"plant file {path}: A and B must be numeric matrices ({exc})") from None
    poles: tuple[complex, ...] = ()
    if "poles" in raw:
        p = raw["poles"]
        items = [p] if isinstance(p, str) else list(np.asarray(p).ravel())
        poles = tuple(complex(z) for s in items
                      for z in (parse_poles(s) if isinstance(s, str) else [complex(s)]))
    return Plant(path.stem, A_, b.reshape(-1, 1), poles, f"matrices from {path}")
