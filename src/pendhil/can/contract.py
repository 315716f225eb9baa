"""The wire contract: ``drivers/pendulum.dbc`` loaded with cantools, codecs per frame.

:func:`load_contract` is the one place the DBC is read. The four frames have fixed roles
(looked up by message name in the DBC): ``ValveCmd`` (controller → rig), ``Encoder``,
``Pressure`` and ``RigStatus`` (rig → controller). Their IDs, lengths, cycle times
(``GenMsgCycleTime``), E2E data IDs (``E2EDataIDList``) and counter tolerance
(``E2EMaxDeltaCounter``) all come from the DBC.

Valve voltage convention: the frame carries the absolute valve voltage 0 … 10 V with the
neutral at 5 V (:data:`VALVE_NEUTRAL`); pendhil's u is relative to the neutral, so
``voltage = 5 V + u`` (clamped to the valve range).
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import PendhilError
from .codec import DbcLayoutError, FrameCodec, role_signal

#: Valve neutral (V): the valve is closed in its centre position, no net flow.
VALVE_NEUTRAL = 5.0
#: Valve input range (V).
VALVE_RANGE = (0.0, 10.0)

ROLES = {"valve": "ValveCmd", "encoder": "Encoder", "pressure": "Pressure",
         "status": "RigStatus"}

#: Bits of RigStatus' faults, by signal name (also the order of :attr:`RigFaults`).
FAULT_SIGNALS = ("EndStopNeg", "EndStopPos", "OverPressure", "CmdTimeout", "CmdE2EError",
                 "SensorFault", "CmdAuthError", "SecondSender")
#: The frame that carries the freshness epoch of the authenticated commands
#: (:mod:`pendhil.can.secoc`); not E2E protected (its MAC is).
SYNC_FRAME = "FreshnessSync"
#: RigStatus.State values.
STATE_INIT, STATE_SAFE, STATE_ACTIVE, STATE_FAULT = 0, 1, 2, 3


def drivers_dir() -> Path:
    """The ``drivers/`` directory: ``$PENDHIL_DRIVERS``, else the one shipped next to this
    module (a link into the repository's ``drivers/`` in a source tree), else the source
    tree's ``drivers/``."""
    env = os.environ.get("PENDHIL_DRIVERS")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    for cand in (Path(__file__).parent / "drivers", here.parents[2] / "drivers"):
        if (cand / "pendulum.dbc").is_file():
            return cand
    raise PendhilError("cannot find drivers/pendulum.dbc; set PENDHIL_DRIVERS to the "
                       "directory that holds it")


def dbc_path() -> Path:
    """Path of the DBC (``$PENDHIL_DBC`` overrides)."""
    env = os.environ.get("PENDHIL_DBC")
    return Path(env) if env else drivers_dir() / "pendulum.dbc"


@dataclass(frozen=True)
class WireContract:
    """Codecs of the four frames and the DBC they came from."""

    db: Any  # cantools.database.can.Database
    path: Path
    valve: FrameCodec
    encoder: FrameCodec
    pressure: FrameCodec
    status: FrameCodec
    #: ``FreshnessSync`` (controller → rig): the epoch of the commands' freshness value
    sync: FrameCodec

    @property
    def stamp_wrap_counts(self) -> int:
        """Raw counts after which the Encoder's ``SampleTime`` wraps (2^bits of the
        signal in the DBC: 65536)."""
        p = self.encoder.signals[self.encoder.roles["stamp"]]
        return p.mask + 1

    @property
    def stamp_wrap(self) -> float:
        """Seconds after which the Encoder's ``SampleTime`` wraps (its counts × the DBC's
        scale: 65.536 ms); the Pressure frame's coarser stamp wraps with it."""
        p = self.encoder.signals[self.encoder.roles["stamp"]]
        return (p.mask + 1) * p.scale

    @property
    def frames(self) -> dict[str, FrameCodec]:
        """Role → codec (``valve``, ``encoder``, ``pressure``, ``status``)."""
        return {"valve": self.valve, "encoder": self.encoder, "pressure": self.pressure,
                "status": self.status}

    @property
    def by_id(self) -> dict[int, FrameCodec]:
        """Arbitration ID → codec."""
        return {c.frame_id: c for c in self.frames.values()}

    def signal_range(self, role: str, signal: str) -> tuple[float, float]:
        """(minimum, maximum) of a signal in physical units: the DBC's range, within what
        its raw bits can hold (e.g. ``("encoder", "Position")`` → (−0.32768, 0.32767) m).
        Raises KeyError for a role or signal not in the contract."""
        c = self.frames[role]
        p = c.signals[c.index[signal]]
        return p.minimum, p.maximum

    def value_name(self, role: str, signal: str, value: float) -> str | None:
        """The DBC value table's name of a signal's value (``VAL_``, e.g. RigStatus.State
        2 → ``"ACTIVE"``), None when the table has no entry for it."""
        msg = self.db.get_message_by_name(ROLES[role])
        choices = msg.get_signal_by_name(signal).choices or {}
        name = choices.get(int(value)) if float(value).is_integer() else None
        return None if name is None else str(name)


def _attr(msg: Any, db: Any, name: str) -> Any:
    a = msg.dbc.attributes.get(name) if msg.dbc is not None else None
    if a is not None:
        return a.value
    d = db.dbc.attribute_definitions.get(name) if db.dbc is not None else None
    return None if d is None else d.default_value


def _message(db: Any, name: str) -> Any:
    try:
        return db.get_message_by_name(name)
    except KeyError:
        raise DbcLayoutError(f"the DBC has no message {name!r}") from None


def _check_mac(msg: Any, db: Any, start: int) -> None:
    """The SecOC layout :mod:`pendhil.can.secoc` implements: a 32-bit ``Mac`` at ``start``
    to the frame's end, SecOCAuthInfoTruncLength 32."""
    try:
        mac = msg.get_signal_by_name(role_signal(msg.name, "mac"))
    except KeyError:
        raise DbcLayoutError(f"{msg.name}: no {role_signal(msg.name, 'mac')} signal "
                             "(authenticated frame)") from None
    if (mac.start, mac.length, msg.length) != (start, 32, 8) or \
            _attr(msg, db, "SecOCAuthInfoTruncLength") != 32:
        raise DbcLayoutError(f"{msg.name}: {mac.name} must be 32 bits at bit {start} of an "
                             "8-byte frame with SecOCAuthInfoTruncLength 32")


def _sync_codec(db: Any) -> FrameCodec:
    msg = _message(db, SYNC_FRAME)
    names = [s.name for s in msg.signals]
    epoch = msg.get_signal_by_name("Epoch") if "Epoch" in names else None
    if names != ["Epoch", role_signal(SYNC_FRAME, "mac")] or epoch is None or \
            epoch.start != 0 or epoch.length != 32:
        raise DbcLayoutError(f"{SYNC_FRAME}: expected Epoch (bits 0-31) and "
                             f"{role_signal(SYNC_FRAME, 'mac')} (32-63)")
    _check_mac(msg, db, 32)
    return FrameCodec(msg, (), 0, 0.0)


def _codec(db: Any, name: str) -> FrameCodec:
    msg = _message(db, name)
    ids_text = _attr(msg, db, "E2EDataIDList") or ""
    try:
        data_ids = [int(v, 0) for v in str(ids_text).replace(",", " ").split()]
    except ValueError:
        raise DbcLayoutError(f"{name}: E2EDataIDList {ids_text!r} is not a list of "
                             "integers") from None
    if len(data_ids) != 16 or not all(0 <= d <= 255 for d in data_ids):
        raise DbcLayoutError(f"{name}: E2EDataIDList must hold 16 bytes, got {ids_text!r}")
    if (_attr(msg, db, "E2EProfile") or "") != "P02":
        raise DbcLayoutError(f"{name}: E2EProfile must be P02")
    names = [s.name for s in msg.signals]
    crc, counter = role_signal(name, "crc"), role_signal(name, "counter")
    if names[:2] != [crc, counter] or msg.get_signal_by_name(crc).start != 0 or \
            msg.get_signal_by_name(counter).start != 8 or \
            msg.get_signal_by_name(counter).length != 4:
        raise DbcLayoutError(f"{name}: profile 2 needs {crc} at bit 0 and {counter} at "
                             "bits 8-11")
    cycle = msg.cycle_time
    if not cycle:
        raise DbcLayoutError(f"{name}: no GenMsgCycleTime")
    max_delta = int(_attr(msg, db, "E2EMaxDeltaCounter") or 3)
    if name == ROLES["valve"]:
        _check_mac(msg, db, 32)
        if _attr(msg, db, "SecOCFreshnessValueTruncLength") != 4:
            raise DbcLayoutError(f"{name}: the truncated freshness value is the 4-bit E2E "
                                 "Counter (SecOCFreshnessValueTruncLength 4)")
    return FrameCodec(msg, data_ids, max_delta, cycle / 1000.0)


@functools.lru_cache(maxsize=4)
def load_contract(path: str | os.PathLike[str] | None = None) -> WireContract:
    """Load and check the DBC (cached per path); raises :class:`DbcLayoutError`."""
    import cantools

    p = Path(path) if path is not None else dbc_path()
    if not p.is_file():
        raise PendhilError(f"DBC not found: {p}")
    try:
        db = cantools.database.load_file(str(p), strict=True)
    except Exception as exc:  # cantools raises many types on a bad file
        raise DbcLayoutError(f"cannot load {p}: {exc}") from exc
    return WireContract(db, p, valve=_codec(db, ROLES["valve"]),
                        encoder=_codec(db, ROLES["encoder"]),
                        pressure=_codec(db, ROLES["pressure"]),
                        status=_codec(db, ROLES["status"]), sync=_sync_codec(db))


def u_to_voltage(u: float) -> float:
    """Absolute valve voltage for a command u relative to neutral, clamped to 0 … 10 V."""
    v = VALVE_NEUTRAL + u
    lo, hi = VALVE_RANGE
    return lo if v < lo else hi if v > hi else v


def signal_scale(role: str, signal: str, contract: WireContract | None = None) -> float:
    """The DBC's scale of one signal (physical units per raw count, e.g.
    ``("encoder", "Position")`` → m per count). Raises KeyError for a role or signal not
    in the contract."""
    c = (contract or load_contract()).frames[role]
    return c.signals[c.index[signal]].scale


def wire_resolution(A_p: float, contract: WireContract | None = None
                    ) -> tuple[float, float, float]:
    """Quantisation steps of y = [x (m), θ (rad), F (N)] as a controller receives them
    over CAN: the encoder's Position and Angle scales, and A_p · q_p · √2 for the force
    F = A_p (p_A − p_B) computed from two pressures quantised at q_p (Pa per count).
    ``A_p`` is the piston area, m²."""
    c = contract or load_contract()
    return (signal_scale("encoder", "Position", c), signal_scale("encoder", "Angle", c),
            A_p * signal_scale("pressure", "PressureA", c) * math.sqrt(2.0))
