"""numpy dtypes from ros2msg schema text: the reader's view of a fixed-size CDR message."""

from __future__ import annotations

import re

import numpy as np

_ROS_PRIMS = {
    "float64": "<f8", "float32": "<f4", "double": "<f8", "float": "<f4",
    "int64": "<i8", "uint64": "<u8", "int32": "<i4", "uint32": "<u4",
    "int16": "<i2", "uint16": "<u2", "int8": "i1", "uint8": "u1", "byte": "u1",
    "char": "u1", "bool": "?",
}
_ALIGN = {"<f8": 8, "<i8": 8, "<u8": 8, "<f4": 4, "<i4": 4, "<u4": 4, "<i2": 2, "<u2": 2}


def ros2msg_dtype(text: str) -> np.dtype | None:
    """numpy dtype of the CDR body of a fixed-size ros2msg schema, or None if not fixed.

    Handles primitive fields and fixed arrays (``uint8[8] data``), CDR alignment (to each
    field's size, relative to the byte after the 4-byte header); ignores comments and
    constants. Strings, unbounded arrays and nested types → None (not fixed-size).
    """
    names, formats, offsets = [], [], []
    off = 0
    for raw in text.split("\n"):
        if raw.startswith("====") or raw.startswith("MSG:"):
            break  # dependent definitions start: the main message ended
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) < 2 or "=" in line:
            continue  # constant
        typ, name = parts[0], parts[1]
        m = re.fullmatch(r"([a-z0-9_]+)(?:\[(\d*)\])?", typ)
        if not m or m.group(1) not in _ROS_PRIMS or m.group(2) == "":
            return None
        base = _ROS_PRIMS[m.group(1)]
        count = int(m.group(2)) if m.group(2) else 1
        align = _ALIGN.get(base, 1)
        off = -(-off // align) * align
        names.append(name)
        formats.append((base, (count,)) if m.group(2) else base)
        offsets.append(off)
        off += np.dtype(base).itemsize * count
    if not names:
        return None
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": off})


def renamed(dt: np.dtype, renames: dict[str, str]) -> np.dtype:
    """``dt`` with fields renamed (old files' names → today's), same layout."""
    assert dt.names is not None and dt.fields is not None
    names = [renames.get(n, n) for n in dt.names]
    if len(set(names)) != len(names):
        return dt  # a file that has both spellings: leave it as written
    return np.dtype({"names": names, "formats": [dt.fields[n][0] for n in dt.names],
                     "offsets": [dt.fields[n][1] for n in dt.names], "itemsize": dt.itemsize})


def ros2msg_units(text: str) -> dict[str, str]:
    """field → unit from the comments of a ros2msg schema (``float64 x  # m``, how
    :attr:`pendhil.log.topics.TopicSpec.ros2msg` writes them); fields without one are
    left out. Only the main message is read; constants are skipped."""
    out: dict[str, str] = {}
    for raw in text.split("\n"):
        if raw.startswith("====") or raw.startswith("MSG:"):
            break
        if "#" not in raw:
            continue
        decl, comment = raw.split("#", 1)
        parts = decl.split()
        if len(parts) == 2 and "=" not in decl and comment.strip():
            out[parts[1]] = comment.strip()
    return out
