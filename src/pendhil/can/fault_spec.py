"""The vocabulary of fault injection: a fault's parameters (:class:`FaultKey`), one
injected fault (:class:`Fault`), what a kind's strategy sees (:class:`FaultContext`) and
the registry of kinds (:func:`fault_kind`, :data:`REGISTRY`). The kinds themselves and the
bus that applies them are in :mod:`pendhil.can.faults`, which re-exports these names."""

from __future__ import annotations

import math
import random
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

import can

from ..errors import PendhilError
from .codec import FrameCodec
from .contract import ROLES, WireContract, load_contract


class FaultParamError(PendhilError):
    """A fault parameter outside its type or range (the message names key and range)."""


@dataclass(frozen=True)
class FaultKey:
    """One parameter of a fault kind: its key, what it means, its type (``int``: a whole
    number, ``float``: any finite number), its range ``[lo, hi]`` in ``unit``, its default
    (None: no default, e.g. a random byte)."""

    key: str
    meaning: str
    default: float | None
    type: type = float
    lo: float = 0.0
    hi: float = math.inf
    unit: str = ""
    hex: bool = False  # shown in hex (masks, CAN IDs)

    def check(self, value: float) -> str | None:
        """Why ``value`` is not allowed ('' reasons in words), None when it is."""
        if not math.isfinite(value):
            return f"{self.key}={value!r} is not a finite number"
        if self.type is int and value != int(value):
            return f"{self.key}={value:g} is not a whole number"
        if not self.lo <= value <= self.hi:
            return f"{self.key}={self._fmt(value)} outside {self.range_text()}"
        return None

    def _fmt(self, v: float) -> str:
        if self.hex and v == int(v) and v >= 0:
            return f"{int(v):#x}"
        return str(int(v)) if self.type is int and v == int(v) else f"{v:g}"

    def range_text(self) -> str:
        """``lo..hi unit``, e.g. ``0..0x7ff`` or ``0..60 s``."""
        hi = "inf" if math.isinf(self.hi) else self._fmt(self.hi)
        return f"{self._fmt(self.lo)}..{hi}" + (f" {self.unit}" if self.unit else "")




@dataclass
class Fault:
    """One fault: ``kind`` on ``frame`` (a role name, None = every frame) in
    ``[start, end)`` seconds of the session clock (``end`` None: until the end)."""

    kind: str
    frame: str | None = None
    start: float = 0.0
    end: float | None = None
    params: dict[str, float] = field(default_factory=dict)
    hits: int = 0  # frames this fault acted on

    def active(self, t: float) -> bool:
        return t >= self.start and (self.end is None or t < self.end)

    def get(self, key: str) -> float:
        """The parameter ``key`` as given, else its kind's default (:data:`REGISTRY`)."""
        if key in self.params:
            return float(self.params[key])
        default = REGISTRY[self.kind].default(key)
        if default is None:
            raise KeyError(f"{self.kind}: {key} has no default")
        return float(default)

    def check(self, contract: WireContract | None = None) -> None:
        """Raise :class:`FaultParamError` unless kind, frame, window and every parameter
        are within :data:`KEYS` (types, ranges; ``corrupt byte`` below the DLC of every
        frame it acts on, ``flood id`` not an ID of the DBC)."""
        if self.kind not in REGISTRY:
            raise FaultParamError(f"unknown fault kind {self.kind!r}; one of "
                                  f"{', '.join(REGISTRY)}")
        if self.frame is not None and self.frame not in ROLES:
            raise FaultParamError(f"unknown frame {self.frame!r}; one of {', '.join(ROLES)}")
        if not math.isfinite(self.start) or self.start < 0 or (
                self.end is not None and not (math.isfinite(self.end) and self.end > self.start)):
            raise FaultParamError(f"{self.describe()}: the window must be finite seconds, "
                                  "0 <= START < END")
        keys = {fk.key: fk for fk in REGISTRY[self.kind].keys}
        for key, value in self.params.items():
            fk = keys.get(key)
            if fk is None:
                raise FaultParamError(f"{self.kind} has no key {key!r} (keys: "
                                      f"{', '.join(keys) or 'none'})")
            why = fk.check(float(value))
            if why is not None:
                raise FaultParamError(f"{self.kind}: {why}")
        c = contract or load_contract()
        if self.kind == "corrupt" and "byte" in self.params:
            roles = [self.frame] if self.frame else ["encoder", "pressure", "status"]
            dlc = min(c.frames[r].length for r in roles)
            if self.params["byte"] >= dlc:
                raise FaultParamError(f"corrupt: byte={self.params['byte']:g} is beyond "
                                      f"the {dlc}-byte frame ({'/'.join(roles)}: bytes "
                                      f"0..{dlc - 1})")
        if self.kind == "flood" and "id" in self.params and int(self.params["id"]) in c.by_id:
            raise FaultParamError(f"flood: id={int(self.params['id']):#x} is the DBC's "
                                  f"{c.by_id[int(self.params['id'])].name}; flood sends "
                                  "unknown IDs")

    def describe(self) -> str:
        win = f"{self.start:g}-" + ("" if self.end is None else f"{self.end:g}")
        extra = "".join(f",{k}={v:g}" for k, v in self.params.items())
        return f"{self.kind}{':' + self.frame if self.frame else ''}@{win}{extra}"


# ---- the kinds: one registration each (name, meaning, keys, direction, apply) ----------

#: the frames a kind acts on when its fault names none: ``"rx"`` every frame the rig sends
#: (received at the controller's end), ``"tx"`` the controller's valve commands
Direction = Literal["rx", "tx"]
#: what a kind makes of one frame: (release time s on the session clock, frame) each
Released = list[tuple[float, can.Message]]


@dataclass
class FaultContext:
    """What a kind's ``apply`` may use besides the frame: the bus's seeded random source
    (the same seed and traffic give the same faults), the DBC codecs by ID, and the state
    a fault keeps across frames (by ``id(fault)``; ``held``: a frame held back, released
    by the bus when the fault's window closes)."""

    rng: random.Random
    codecs: dict[int, FrameCodec]
    held: dict[int, can.Message] = field(default_factory=dict)
    state: dict[tuple[int, Any], Any] = field(default_factory=dict)


#: ``apply(ctx, fault, release, frame)``: the frames to deliver instead of ``frame`` (due
#: at ``release`` s), counting in ``fault.hits`` the frames it acted on
Apply = Callable[[FaultContext, "Fault", float, can.Message], Released]


@dataclass(frozen=True)
class FaultKind:
    """One fault kind: its ``name`` (the SPEC's KIND), what it does, its parameters
    (:class:`FaultKey`, the one table the injection, the SPEC parser and ``--help``
    read), its :data:`Direction` and its strategy ``apply``. ``refuses_send``: the send
    itself fails (``can.CanOperationError``; nothing goes out) — ``apply`` is then not
    reached for that frame."""

    name: str
    meaning: str
    keys: tuple[FaultKey, ...]
    direction: Direction
    apply: Apply
    refuses_send: bool = False

    def default(self, key: str) -> float | None:
        """The default of parameter ``key`` (None: none). KeyError for an unknown key."""
        for fk in self.keys:
            if fk.key == key:
                return fk.default
        raise KeyError(f"{self.name} has no key {key!r}")


#: name → kind, in registration order (the order of ``--help`` and the completions)
REGISTRY: dict[str, FaultKind] = {}


def fault_kind(name: str, meaning: str, *keys: FaultKey, direction: Direction = "rx",
               refuses_send: bool = False) -> Callable[[Apply], Apply]:
    """Register the decorated ``apply`` as the strategy of kind ``name`` (named here
    only). ``corrupt byte`` is further checked against the DLC of the frames it acts on
    and ``flood id`` against the DBC's IDs (:meth:`Fault.check`)."""
    def register(apply: Apply) -> Apply:
        if name in REGISTRY:
            raise ValueError(f"fault kind {name!r} registered twice")
        REGISTRY[name] = FaultKind(name, meaning, tuple(keys), direction, apply,
                                   refuses_send)
        return apply
    return register
