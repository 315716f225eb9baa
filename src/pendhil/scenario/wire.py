"""The wire's sensor frames for a simulation, without parsing the DBC on every run.

A simulation over the wire (``sensors.resolution = "wire"``, the default scenario) needs
only the ``Encoder`` and ``Pressure`` frames' signal layouts: the quantiser
(:class:`pendhil.can.sensors.SensorModel`) and the steps y is quantised to
(:func:`pendhil.can.contract.wire_resolution`). Loading the DBC with cantools costs
≈ 0.5 s of imports (cantools pulls in python-can and its MF4 reader) for 6 ms of parsing.

:func:`wire_frames` therefore keeps, per DBC file (resolved path, ``st_mtime_ns`` and
size), a snapshot of what cantools parsed of those two frames — every attribute
:class:`~pendhil.can.codec.FrameCodec` reads of a message, plus its E2E data IDs, counter
tolerance and cycle time — in ``$XDG_CACHE_HOME/pendhil/<version>/wire/``. The snapshot is
written only after :func:`pendhil.can.contract.load_contract` loaded and checked that very
file (same mtime and size), and the codecs are rebuilt from it by ``FrameCodec`` itself,
so the quantiser is the wire's one implementation fed the DBC's numbers, not a copy of
them. Edit the DBC and the next run parses it again. A cache that cannot be read or
written is ignored (the DBC is parsed, as without it).
"""

from __future__ import annotations

import functools
import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any, cast

from ..can.codec import FrameCodec
from ..can.contract import ROLES, dbc_path
from ..can.contract import wire_resolution as _contract_resolution
from ..fmu import cache_dir

#: snapshot format; bump when its fields change
SNAPSHOT_VERSION = 1
#: the frames a simulation's sensors read, by role
SENSOR_ROLES = ("encoder", "pressure")
_SIGNAL_FIELDS = ("name", "start", "length", "byte_order", "is_signed", "is_float",
                  "scale", "offset", "minimum", "maximum", "unit")


@dataclass(frozen=True)
class WireFrames:
    """The sensor frames of one DBC: what :class:`~pendhil.can.sensors.SensorModel` and
    :func:`~pendhil.can.contract.wire_resolution` read of a ``WireContract``."""

    path: Path
    encoder: FrameCodec
    pressure: FrameCodec

    @property
    def frames(self) -> dict[str, FrameCodec]:
        """Role → codec (``encoder``, ``pressure``)."""
        return {"encoder": self.encoder, "pressure": self.pressure}


def _key(path: Path) -> tuple[str, int, int]:
    st = os.stat(path)  # one system call: a sweep asks for every run's world and design
    return os.path.abspath(path), st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=8)
def _default_path(env_dbc: str | None, env_drivers: str | None) -> Path:
    """:func:`dbc_path` for these values of ``$PENDHIL_DBC`` and ``$PENDHIL_DRIVERS``
    (finding the shipped drivers resolves paths: ≈ 0.4 ms a call)."""
    del env_dbc, env_drivers  # the cache key: dbc_path reads them itself
    return dbc_path()


def _snapshot(contract: Any, key: tuple[str, int, int]) -> dict[str, Any]:
    frames = {}
    for role in SENSOR_ROLES:
        msg = contract.db.get_message_by_name(ROLES[role])
        codec = contract.frames[role]
        frames[role] = {
            "name": msg.name, "frame_id": int(msg.frame_id), "length": int(msg.length),
            "is_extended_frame": bool(msg.is_extended_frame),
            "signals": [{f: getattr(s, f) for f in _SIGNAL_FIELDS} for s in msg.signals],
            "data_ids": list(codec.data_ids), "max_delta": codec.max_delta,
            "cycle_time": codec.cycle_time}
    return {"version": SNAPSHOT_VERSION, "key": list(key), "frames": frames}


def _codec(frame: dict[str, Any]) -> FrameCodec:
    msg = SimpleNamespace(name=frame["name"], frame_id=frame["frame_id"],
                          length=frame["length"],
                          is_extended_frame=frame["is_extended_frame"],
                          signals=[SimpleNamespace(**s) for s in frame["signals"]])
    return FrameCodec(msg, frame["data_ids"], frame["max_delta"], frame["cycle_time"])


def _cache_file(key: tuple[str, int, int]) -> Path:
    name = "".join(c if c.isalnum() else "_" for c in key[0])[-80:]
    return cache_dir() / "wire" / f"{name}.json"


def _read(file: Path, key: tuple[str, int, int]) -> dict[str, Any] | None:
    try:
        doc = json.loads(file.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("version") != SNAPSHOT_VERSION or \
            doc.get("key") != list(key):
        return None
    return doc


def _write(file: Path, doc: dict[str, Any]) -> None:
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=file.name, suffix=".tmp", dir=file.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(doc, fh)
        os.replace(tmp, file)
    except OSError:
        pass  # a read-only cache: parse the DBC next time as well


@functools.lru_cache(maxsize=4)
def _frames(key: tuple[str, int, int]) -> WireFrames:
    path = Path(key[0])
    file = _cache_file(key)
    doc = _read(file, key)
    if doc is None:
        from ..can.contract import load_contract

        # cantools parses and checks the whole DBC — this version of it: load_contract's
        # own cache is by path only
        contract = load_contract.__wrapped__(path)
        if _key(path) != key:  # changed while we read it: do not cache a mix
            return WireFrames(path, contract.encoder, contract.pressure)
        doc = _snapshot(contract, key)
        _write(file, doc)
    f = doc["frames"]
    return WireFrames(path, _codec(f["encoder"]), _codec(f["pressure"]))


def wire_frames(path: str | os.PathLike[str] | None = None) -> WireFrames:
    """The sensor frames of the DBC at ``path`` (default :func:`dbc_path`), from the
    snapshot cache when the file is unchanged, else loaded (and checked) with cantools.
    Raises what :func:`~pendhil.can.contract.load_contract` raises for a bad file."""
    p = Path(path) if path is not None else _default_path(
        os.environ.get("PENDHIL_DBC"), os.environ.get("PENDHIL_DRIVERS"))
    try:
        key = _key(p)
    except OSError:
        from ..can.contract import load_contract

        load_contract(p)  # its error names the missing file
        raise
    return _frames(key)


def wire_resolution(A_p: float, path: str | os.PathLike[str] | None = None
                    ) -> tuple[float, float, float]:
    """:func:`pendhil.can.contract.wire_resolution` (the steps of y = [x (m), θ (rad),
    F (N)] over CAN; ``A_p`` the piston area, m²) from :func:`wire_frames`."""
    return _contract_resolution(A_p, cast(Any, wire_frames(path)))


__all__ = ["SENSOR_ROLES", "WireFrames", "wire_frames", "wire_resolution"]
