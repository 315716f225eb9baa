"""One way to turn results into JSON: full-precision floats, complex as [re, im].

Every sub-command's ``--json`` goes through :func:`dumps`, so the conventions are the
same everywhere: numpy arrays become lists, complex numbers ``[re, im]`` pairs, NaN and
infinities ``null`` (strict JSON), dataclasses dicts.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np


def to_jsonable(obj: Any) -> Any:
    """A structure of dict/list/str/float/int/bool/None equal in content to ``obj``."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, (complex, np.complexfloating)):
        c = complex(obj)
        return [to_jsonable(c.real), to_jsonable(c.imag)]
    if isinstance(obj, np.ndarray):
        return [to_jsonable(v) for v in obj.tolist()] if obj.ndim else to_jsonable(obj.item())
    if isinstance(obj, Path):
        return str(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    raise TypeError(f"cannot express {type(obj).__name__} as JSON")


def dumps(obj: Any, indent: int | None = 2) -> str:
    """JSON text of ``obj`` (strict: no NaN), floats at full precision."""
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False)
