"""The plants of the paper, by name: its two numerical examples and the pendulum.

Each entry gives (A, B) and the default requested poles (the paper's choice). Example 2's
text says the added pole is −100, but its printed Δ_d(s) = 200000 + 34000 s + 2600 s² +
90 s³ + s⁴ is (s² + 20 s + 200)(s + 20)(s + 50): the added pole is −50 (a text typo).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..plant import (
    PaperForm,
    PendulumParams,
    closed_form,
    fitted_form,
    linear_model,
    params_from_mapping,
)
from ..plant.params import value_kind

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


def pneumatic_pendulum(params: PendulumParams, at: float = 0.0,
                       added_pole: float = -20.0) -> tuple[Plant, PaperForm, PaperForm]:
    """The pendulum on the pneumatic actuator as eq. (24) sees it: the actuator linearised
    at slider position ``at`` (m) and fitted to the paper's form
    (:func:`pendhil.plant.fitted_form`; the consistent coupling), with the paper's poles.
    Returns (plant, the doc's closed forms, the fit): the design uses the fit."""
    closed = closed_form(params, at)
    fit = fitted_form(params, at)
    eq = params.replace(K_0=fit.K_0, Omega_0=fit.Omega_0, zeta=fit.zeta, T_D=fit.T_D,
                        td_coupling="consistent")
    A, B, _ = linear_model(eq)
    plant = Plant("pendulum", A, B, (*PENDULUM_POLES, complex(added_pole)),
                  f"pneumatic inverted pendulum, eq. (24) from the pneumatic actuator "
                  f"linearised at x = {at:g} m (fitted K0, Ω0, ζ, T_D; consistent coupling)")
    return plant, closed, fit


PLANTS = {"pendulum": pendulum, "example1": example1, "example2": example2}


def load_plant(name_or_path: str) -> Plant:
    """A plant by name (``pendulum``, ``example1``, ``example2``) or from a file.

    Files: ``.json`` or ``.toml`` with either keys ``A`` (list of rows) and ``B`` (list of
    rows, or a flat list for the single column), or pendulum parameters (names of
    :class:`pendhil.plant.PendulumParams`, SI units; the others keep the appendix values)
    for the linear pendulum of eq. (24); optional ``poles`` (numbers or strings like
    "-3+2j"; for parameters the default is the paper's six plus −20). ``.npz``: arrays
    ``A``, ``B`` and optional ``poles``. Every entry must be a finite number (not null,
    boolean, text or a table). Raises :class:`DesignError` (bad parameters:
    :class:`pendhil.plant.ParameterError`) naming the file and the key.
    """
    import json
    import tomllib
    from pathlib import Path

    from .errors import DesignError

    if name_or_path in PLANTS:
        return PLANTS[name_or_path]()
    path = Path(name_or_path)
    suffix = path.suffix.lower()
    if suffix not in (".json", ".toml", ".npz"):
        raise DesignError(
            f"unknown plant {name_or_path!r}: use one of {', '.join(PLANTS)} or a .json, "
            ".toml or .npz file with matrices A and B (or pendulum parameters)")
    if not path.is_file():
        raise DesignError(f"plant file {path} does not exist")
    try:
        if suffix == ".npz":
            with np.load(path, allow_pickle=False) as data:
                raw: Any = {k: data[k] for k in data.files}
        elif suffix == ".json":
            raw = json.loads(path.read_text(encoding="utf-8"))
        else:
            raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise DesignError(f"cannot read plant file {path}: {exc}") from None
    if not isinstance(raw, dict):
        raise DesignError(f"plant file {path} must hold a table/object, got {value_kind(raw)}")
    return _plant_from(raw, path)


def _plant_from(raw: dict[str, Any], path: Any) -> Plant:
    from .canonical import as_system
    from .errors import DesignError

    where = f"plant file {path}"
    poles = _poles(raw["poles"], where) if "poles" in raw else ()
    if "A" not in raw and "B" not in raw:
        params = params_from_mapping({k: v for k, v in raw.items() if k != "poles"}, where)
        plant = pendulum(params)
        return Plant(path.stem, plant.A, plant.B, poles or plant.poles,
                     f"linear pendulum, eq. (24), parameters from {path}")
    if "A" not in raw or "B" not in raw:
        raise DesignError(f"{where} must define both matrices 'A' and 'B' (or only pendulum "
                          "parameters)")
    extra = sorted(set(raw) - {"A", "B", "poles"})
    if extra:
        raise DesignError(f"{where}: unknown key(s) {', '.join(extra)} beside A and B")
    A = _matrix(raw["A"], "A", where)
    B = _matrix(raw["B"], "B", where)
    try:
        A_, b = as_system(A, B)
    except DesignError as exc:
        raise DesignError(f"{where}: {exc}") from None
    return Plant(path.stem, A_, b.reshape(-1, 1), poles, f"matrices from {path}")


def _matrix(value: Any, name: str, where: str) -> NDArray[np.float64]:
    """A (1-D or 2-D) array of finite numbers; DesignError naming the entry otherwise."""
    from .errors import DesignError

    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise DesignError(f"{where}: {name} must be a numeric array, got dtype {value.dtype}")
        arr = value.astype(float)
        bad = np.argwhere(~np.isfinite(arr))
        if bad.size:
            raise DesignError(f"{where}: {name}{list(bad[0])} must be finite, got "
                              f"{arr[tuple(bad[0])]!r}")
        return arr
    if not isinstance(value, list) or not value:
        raise DesignError(f"{where}: {name} must be a non-empty array of rows, got "
                          f"{value_kind(value)}")
    rows = value if isinstance(value[0], list) else None
    items = [(f"{name}[{i}][{j}]", v) for i, row in enumerate(rows) for j, v in
             enumerate(row if isinstance(row, list) else [row])] if rows else \
        [(f"{name}[{i}]", v) for i, v in enumerate(value)]
    for key, v in items:
        _number(v, key, where)
    if rows is not None:
        widths = {len(r) if isinstance(r, list) else -1 for r in rows}
        if len(widths) != 1 or -1 in widths:
            raise DesignError(f"{where}: {name} must be a rectangular array of rows (rows of "
                              f"lengths {[len(r) if isinstance(r, list) else 1 for r in rows]})")
    return np.asarray(value, dtype=float)


def _number(v: Any, key: str, where: str) -> float:
    from .errors import DesignError

    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise DesignError(f"{where}: {key} must be a number, got {value_kind(v)}")
    if not np.isfinite(v):
        raise DesignError(f"{where}: {key} must be finite, got {v!r}")
    return float(v)


def _poles(p: Any, where: str) -> tuple[complex, ...]:
    """Poles from a string, a number or an array of numbers / strings like "-3+2j"."""
    from .errors import DesignError
    from .poles import parse_poles

    if isinstance(p, np.ndarray):
        if p.dtype.kind not in "iufc":
            raise DesignError(f"{where}: poles must be numbers, got dtype {p.dtype}")
        items: list[Any] = [complex(z) for z in p.ravel()]
    elif isinstance(p, (str, int, float)) and not isinstance(p, bool):
        items = [p]
    elif isinstance(p, list):
        items = p
    else:
        raise DesignError(f"{where}: poles must be an array of numbers or strings, got "
                          f"{value_kind(p)}")
    out: list[complex] = []
    for i, s in enumerate(items):
        if isinstance(s, str):
            try:
                out.extend(complex(z) for z in parse_poles(s))
            except DesignError as exc:
                raise DesignError(f"{where}: poles[{i}]: {exc}") from None
        elif isinstance(s, complex):
            out.append(s)
        else:
            out.append(_number(s, f"poles[{i}]", where))
    return tuple(out)
