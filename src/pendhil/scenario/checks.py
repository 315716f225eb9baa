"""Checks of scenario values: each returns the value or raises :class:`ScenarioError`
naming the scenario (``where``) and the key."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from ..errors import PendhilError


class ScenarioError(PendhilError, ValueError):
    """A scenario is missing or has a bad key or value (named in the message)."""


def fail(where: str, key: str, msg: str) -> ScenarioError:
    return ScenarioError(f"scenario {where}: {key}: {msg}")


def number(where: str, key: str, v: Any, *, positive: bool = False,
            nonneg: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise fail(where, key, f"must be a number, got {type(v).__name__} {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise fail(where, key, f"must be finite, got {v!r}")
    if positive and f <= 0.0:
        raise fail(where, key, f"must be > 0, got {v!r}")
    if nonneg and f < 0.0:
        raise fail(where, key, f"must be >= 0, got {v!r}")
    return f


def choice(where: str, key: str, v: Any, choices: Sequence[str]) -> str:
    if not isinstance(v, str) or v not in choices:
        raise fail(where, key, f"must be one of {list(choices)}, got {v!r}")
    return v


def numbers(where: str, key: str, v: Any, n: int | None = None,
             nonneg: bool = False) -> tuple[float, ...]:
    if not isinstance(v, list):
        raise fail(where, key, f"must be a list of numbers, got {type(v).__name__} {v!r}")
    out = tuple(number(where, f"{key}[{i}]", e, nonneg=nonneg) for i, e in enumerate(v))
    if n is not None and len(out) != n:
        raise fail(where, key, f"needs {n} values, got {len(out)}")
    return out


def pole(where: str, key: str, v: Any) -> complex:
    if isinstance(v, str):
        try:
            return complex(v.replace(" ", "").replace("i", "j"))
        except ValueError:
            raise fail(where, key, f"{v!r} is not a number (write e.g. \"-3+2j\")") from None
    if isinstance(v, list) and len(v) == 2:
        return complex(number(where, key, v[0]), number(where, key, v[1]))
    return complex(number(where, key, v))


def poles(where: str, key: str, v: Any) -> tuple[complex, ...]:
    if not isinstance(v, list) or not v:
        raise fail(where, key, f"must be a non-empty list of poles, got {v!r}")
    return tuple(pole(where, f"{key}[{i}]", e) for i, e in enumerate(v))


def table(where: str, key: str, v: Any) -> dict[str, Any]:
    if not isinstance(v, dict):
        raise fail(where, key, f"must be a table, got {type(v).__name__} {v!r}")
    return v


def check_keys(where: str, prefix: str, table: Mapping[str, Any],
                known: Sequence[str]) -> None:
    for k in table:
        if k not in known:
            raise fail(where, f"{prefix}{k}",
                        f"unknown key (known: {', '.join(sorted(known))})")
