"""Design results cached on disk, exact, read without scipy.

What a design computes through scipy/LAPACK (state-PI gains and their diagnostics,
Ackermann's K, the estimators' discrete model and gains) is kept in
``$XDG_CACHE_HOME/pendhil/<version>/designs/<kind>-<key>.bin`` (:func:`pendhil.fmu.cache_dir`),
so that a run whose design is already known neither repeats the LAPACK work nor imports
scipy (≈ 0.1 s of a ``pendhil sim``'s start-up).

Key: the SHA-256 of the kind, the design's inputs (numbers by their IEEE bytes), the source
of the code that computes it (every ``.py`` file the caller names), pendhil's version,
numpy's version and git revision, scipy's ``version.py`` (read, not imported), Python's
version, the machine and its processor (a cache shared by hosts with other CPU kernels does
not hand one host's last bits to another) and the variables that choose the kernels
(:data:`KERNEL_ENV`). Value: the result as a tree (dataclasses, dicts, tuples, lists,
Python scalars, numpy scalars and arrays), every number stored by its bytes, so a result
read back is the computed one bit for bit (dtype, shape, C or Fortran order kept). A
miss computes, writes (a temporary file renamed into place: readers never see half a
file) and returns the result as read back from its encoding — the same objects a hit
returns; a computation that warns is not stored. A file that is unreadable, truncated,
corrupt (its payload digest), of another format or for another key is ignored and
replaced. The directory keeps at most :data:`MAX_FILES` entries (the least recently
used go first); deleting it is always safe.

Memory first: a process keeps the encoded entries it read or wrote (at most
:data:`MEMORY_ENTRIES`), so repeated designs (a sweep worker) touch the disk once.

``PENDHIL_NO_CACHE=1`` switches the cache off: every design is computed, returned as
computed, and nothing is read or written.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.util
import json
import os
import struct
import sys
import tempfile
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from . import __version__

T = TypeVar("T")

#: The environment variable that switches the cache off (any value but "", "0").
NO_CACHE_ENV = "PENDHIL_NO_CACHE"
#: Entries kept in memory per process.
MEMORY_ENTRIES = 64
#: Files kept on disk; beyond it the least recently used (by mtime: a hit touches its file)
#: are removed down to half (checked on the first write of a process and every
#: PRUNE_EVERY writes after).
MAX_FILES = 2000
PRUNE_EVERY = 100
#: The first bytes of every file (the format's version is in it).
MAGIC = b"PENDHIL-DESIGN-CACHE 1\n"

_memory: OrderedDict[str, tuple[bytes, bytes]] = OrderedDict()
_memory_lock = threading.Lock()
_writes = 0


def enabled() -> bool:
    """False when ``PENDHIL_NO_CACHE`` is set (to anything but "" or "0")."""
    return os.environ.get(NO_CACHE_ENV, "") in ("", "0")


def directory() -> Path:
    """Where the files are (need not exist yet)."""
    from .fmu import cache_dir

    return cache_dir() / "designs"


# ---- the tree: JSON nodes, every number's bytes in the payload -------------------------
def _encode(v: Any, payload: bytearray) -> Any:
    if v is None:
        return ["n"]
    if isinstance(v, bool):
        return ["b", v]
    if isinstance(v, np.ndarray | np.generic):
        a = np.asarray(v)
        if a.dtype.kind not in "biufc":
            raise TypeError(f"cannot cache an array of dtype {a.dtype}")
        order: Literal["C", "F"] = ("F" if a.flags.f_contiguous and not a.flags.c_contiguous
                                    else "C")
        raw = a.tobytes(order=order)
        node = ["a" if isinstance(v, np.ndarray) else "g", a.dtype.str, list(a.shape),
                order, len(payload), len(raw)]
        payload += raw
        return node
    if isinstance(v, int):
        return ["i", v]
    if isinstance(v, float):
        node = ["f", len(payload)]
        payload += struct.pack("<d", v)
        return node
    if isinstance(v, complex):
        node = ["c", len(payload)]
        payload += struct.pack("<dd", v.real, v.imag)
        return node
    if isinstance(v, str):
        return ["s", v]
    if isinstance(v, tuple | list):
        return ["t" if isinstance(v, tuple) else "l", [_encode(x, payload) for x in v]]
    if isinstance(v, dict):
        if not all(isinstance(k, str) for k in v):
            raise TypeError("cannot cache a dict with keys that are not strings")
        return ["d", [[k, _encode(x, payload)] for k, x in v.items()]]
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return ["D", type(v).__qualname__,
                [[f.name, _encode(getattr(v, f.name), payload)] for f in dataclasses.fields(v)]]
    raise TypeError(f"cannot cache a {type(v).__name__}")


def _decode(node: Any, payload: bytes, types: Mapping[str, type]) -> Any:
    tag = node[0]
    if tag == "n":
        return None
    if tag in ("b", "i", "s"):
        want = {"b": bool, "i": int, "s": str}[tag]
        if type(node[1]) is not want:
            raise ValueError("bad scalar")
        return node[1]
    if tag == "f":
        return struct.unpack_from("<d", payload, node[1])[0]
    if tag == "c":
        re, im = struct.unpack_from("<dd", payload, node[1])
        return complex(re, im)
    if tag in ("a", "g"):
        _, dtype, shape, order, start, size = node
        dt = np.dtype(dtype)
        if dt.kind not in "biufc" or start < 0 or start + size > len(payload):
            raise ValueError("bad array")
        flat = np.frombuffer(payload, dtype=dt, count=size // dt.itemsize, offset=start)
        a = flat.reshape(shape, order=order).copy(order=order)
        return a if tag == "a" else a[()]
    if tag in ("t", "l"):
        items = [_decode(x, payload, types) for x in node[1]]
        return tuple(items) if tag == "t" else items
    if tag == "d":
        return {k: _decode(x, payload, types) for k, x in node[1]}
    if tag == "D":
        cls = types[node[1]]
        return cls(**{k: _decode(x, payload, types) for k, x in node[2]})
    raise ValueError(f"unknown node {tag!r}")


def encode(value: Any) -> tuple[bytes, bytes]:
    """(tree as JSON bytes, payload) of ``value``; TypeError for what cannot be cached."""
    payload = bytearray()
    tree = json.dumps(_encode(value, payload), separators=(",", ":")).encode()
    return tree, bytes(payload)


def decode(tree: bytes, payload: bytes, types: Iterable[type] = ()) -> Any:
    """The value :func:`encode` encoded; ``types`` the dataclasses it may contain."""
    return _decode(json.loads(tree), payload, {t.__qualname__: t for t in types})


# ---- the key --------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def _source_digest(paths: tuple[str, ...]) -> str:
    h = hashlib.sha256()
    for p in paths:
        path = Path(p)
        files = sorted(path.glob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


#: Environment variables that choose the BLAS/LAPACK kernels or numpy's SIMD loops, whose
#: last bits differ (tests/golden/README.md): part of the key.
KERNEL_ENV = ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES",
              "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS")


def _cpu() -> str:
    """The first processor's identity and feature flags (Linux's /proc/cpuinfo; "" where
    there is none): OpenBLAS and numpy pick their kernels by them."""
    keep = ("vendor_id", "cpu family", "model", "model name", "flags", "CPU implementer",
            "CPU part", "Features")
    lines = []
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if not line.strip():
                    break
                if line.split(":", 1)[0].strip() in keep:
                    lines.append(line.strip())
    except OSError:
        pass
    return "\n".join(lines)


@functools.lru_cache(maxsize=1)
def _environment() -> str:
    """pendhil's, numpy's, scipy's (its version.py, scipy not imported) and Python's
    versions, the machine and its processor, and the kernel-choosing variables
    (:data:`KERNEL_ENV`)."""
    scipy_version = b""
    spec = importlib.util.find_spec("scipy")
    if spec is not None and spec.submodule_search_locations:
        try:
            scipy_version = (Path(next(iter(spec.submodule_search_locations)))
                             / "version.py").read_bytes()
        except OSError:
            pass
    machine = os.uname().machine if hasattr(os, "uname") else ""
    return json.dumps([__version__, np.__version__, np.version.git_revision,
                       hashlib.sha256(scipy_version).hexdigest(), sys.version, sys.platform,
                       machine, sys.byteorder, _cpu(),
                       [os.environ.get(v) for v in KERNEL_ENV]])


def key(kind: str, inputs: Mapping[str, Any], code: Iterable[str | Path]) -> str:
    """The hex SHA-256 naming the result of ``kind`` for ``inputs`` computed by the code
    in ``code`` (files, or directories: their ``.py`` files)."""
    tree, payload = encode(dict(inputs))
    h = hashlib.sha256()
    for part in (MAGIC, kind.encode(), tree, payload,
                 _source_digest(tuple(str(c) for c in code)).encode(),
                 _environment().encode()):
        h.update(len(part).to_bytes(8, "little") + part)
    return h.hexdigest()


# ---- the files ------------------------------------------------------------------------
def _file(kind: str, digest: str) -> Path:
    return directory() / f"{kind}-{digest}.bin"


def _pack(digest: str, tree: bytes, payload: bytes) -> bytes:
    header = json.dumps({"key": digest, "tree": tree.decode(),
                         "sha256": hashlib.sha256(payload).hexdigest()}).encode()
    return MAGIC + len(header).to_bytes(8, "little") + header + payload


def _unpack(data: bytes, digest: str) -> tuple[bytes, bytes] | None:
    """(tree, payload) of a file's bytes, None unless it is whole and for ``digest``."""
    if not data.startswith(MAGIC):
        return None
    at = len(MAGIC)
    n = int.from_bytes(data[at:at + 8], "little")
    try:
        header = json.loads(data[at + 8:at + 8 + n])
    except ValueError:
        return None
    payload = data[at + 8 + n:]
    if not isinstance(header, dict) or header.get("key") != digest or \
            header.get("sha256") != hashlib.sha256(payload).hexdigest() or \
            not isinstance(header.get("tree"), str):
        return None
    return header["tree"].encode(), payload


def _write(file: Path, data: bytes) -> None:
    global _writes
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=file.name, suffix=".tmp", dir=file.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.replace(tmp, file)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        return  # a read-only cache: compute next time as well
    _writes += 1
    if _writes % PRUNE_EVERY == 1:
        prune(file.parent)


def prune(folder: Path, keep: int = MAX_FILES) -> int:
    """Remove the oldest files of ``folder`` down to ``keep // 2`` when it holds more than
    ``keep``; returns how many were removed (files vanishing meanwhile are no error)."""
    try:
        entries = [(e.stat().st_mtime_ns, e.path) for e in os.scandir(folder) if e.is_file()]
    except OSError:
        return 0
    if len(entries) <= keep:
        return 0
    entries.sort()
    removed = 0
    for _, path in entries[:len(entries) - keep // 2]:
        try:
            os.unlink(path)
            removed += 1
        except OSError:
            pass
    return removed


def _remember(digest: str, entry: tuple[bytes, bytes]) -> None:
    with _memory_lock:
        _memory[digest] = entry
        _memory.move_to_end(digest)
        while len(_memory) > MEMORY_ENTRIES:
            _memory.popitem(last=False)


def forget() -> None:
    """Empty this process's memory of entries (the files stay)."""
    with _memory_lock:
        _memory.clear()


def cached(kind: str, inputs: Mapping[str, Any], compute: Callable[[], T], *,
           code: Iterable[str | Path], types: Iterable[type] = ()) -> T:
    """``compute()``'s result for ``inputs``, from memory, from the disk, or computed now
    (and stored). ``kind`` names the design (a file-name prefix), ``code`` the source
    files or folders that compute it, ``types`` the dataclasses the result may contain.
    What ``compute`` raises propagates and nothing is stored; a result whose computation
    warned is returned as computed (the warnings passed on) and not stored, so the warning
    comes again next time; so is one (or one for inputs) that :func:`encode` cannot
    encode."""
    if not enabled():
        return compute()
    try:
        digest = key(kind, inputs, code)
    except TypeError:  # an input that has no exact encoding: not cached
        return compute()
    types = tuple(types)
    hit = _memory.get(digest)
    if hit is None:
        file = _file(kind, digest)
        try:
            got = _unpack(file.read_bytes(), digest)
        except OSError:
            got = None
        if got is not None:
            try:
                value = decode(*got, types)
            except (ValueError, TypeError, KeyError, IndexError, struct.error):
                got = None  # a file of another layout of the tree: recompute
            else:
                _remember(digest, got)
                try:  # used now: the last to be pruned
                    os.utime(file)
                except OSError:
                    pass
                return value  # type: ignore[no-any-return]
        with warnings.catch_warnings(record=True) as caught:
            value = compute()
        for w in caught:  # shown as if not caught; a design that warns is not stored
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
        if caught:
            return value
        try:
            tree, payload = encode(value)
        except TypeError:  # a result that has no exact encoding: not cached
            return value
        _write(file, _pack(digest, tree, payload))
        hit = (tree, payload)
        _remember(digest, hit)
    return decode(*hit, types)  # type: ignore[no-any-return]


__all__ = ["MAX_FILES", "MEMORY_ENTRIES", "NO_CACHE_ENV", "cached", "decode", "directory",
           "enabled", "encode", "forget", "key", "prune"]
