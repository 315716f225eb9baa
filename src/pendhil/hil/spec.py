"""The fault SPEC of ``pendhil hil --fault``: ``KIND[:FRAME]@START[-END][,key=value...]``.

KIND is one of :data:`pendhil.can.faults.KINDS`, FRAME one of ``valve``, ``encoder``,
``pressure``, ``status`` (when omitted: all frames of the rig — encoder, pressure and
status; ``send-error`` always acts on the valve commands the loop sends),
START and END seconds on the session clock (no END: until the end of the run), and the
keys are the kind's parameters (numbers; ``0x`` hex allowed), each with the type and
range of :data:`pendhil.can.faults.KEYS` — checked here, before any run. Examples: ``silence@1.0``
(the whole rig falls silent at t = 1 s), ``drop:encoder@2-4,p=0.3``,
``corrupt:pressure@1.5-1.6``.
"""

from __future__ import annotations

import re

from ..can.contract import ROLES
from ..can.faults import KEYS, KINDS, Fault, FaultParamError
from ..errors import PendhilError

_KEYS: dict[str, tuple[str, ...]] = {k: tuple(fk.key for fk in KEYS[k]) for k in KINDS}
_RE = re.compile(r"^(?P<kind>[a-z-]+)(?::(?P<frame>[a-z]+))?@(?P<start>[0-9.eE+]+)"
                 r"(?:-(?P<end>[0-9.eE+]+))?(?P<rest>(?:,[^,]+)*)$")


def keys_help() -> str:
    """Every kind with its keys: meaning, type, range with unit, default — from
    :data:`pendhil.can.faults.KEYS`, the table the parser checks against."""
    parts = []
    for kind in KINDS:
        keys = KEYS[kind]
        if keys:
            txt = "; ".join(
                f"{fk.key}={fk.meaning}, {fk.type.__name__} {fk.range_text()}" + (
                    "" if fk.default is None else f", default {int(fk.default):#x}"
                    if fk.hex else f", default {fk.default:g}") for fk in keys)
            parts.append(f"{kind} [{txt}]")
        else:
            parts.append(kind)
    return ", ".join(parts)


class FaultSpecError(PendhilError):
    """A --fault SPEC that does not parse; the message names the part that is wrong."""


def parse_fault(spec: str) -> Fault:
    """The :class:`~pendhil.can.faults.Fault` a SPEC describes (see the module doc)."""
    text = spec.strip()
    m = _RE.match(text)
    if m is None:
        raise FaultSpecError(f"fault {spec!r}: expected KIND[:FRAME]@START[-END][,key=value...]"
                             f", e.g. drop:encoder@2-4,p=0.3")
    kind, frame = m["kind"], m["frame"]
    if kind not in KINDS:
        raise FaultSpecError(f"fault {spec!r}: unknown kind {kind!r}; one of "
                             f"{', '.join(KINDS)}")
    if frame is not None and frame not in ROLES:
        raise FaultSpecError(f"fault {spec!r}: unknown frame {frame!r}; one of "
                             f"{', '.join(ROLES)}")
    if kind == "send-error" and frame not in (None, "valve"):
        raise FaultSpecError(f"fault {spec!r}: send-error acts on frames the controller "
                             "sends (valve)")
    try:
        start = float(m["start"])
        end = float(m["end"]) if m["end"] is not None else None
    except ValueError:
        raise FaultSpecError(f"fault {spec!r}: START/END must be seconds") from None
    if end is not None and end <= start:
        raise FaultSpecError(f"fault {spec!r}: END {end:g} must be after START {start:g}")
    params: dict[str, float] = {}
    for item in filter(None, m["rest"].split(",")):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq:
            raise FaultSpecError(f"fault {spec!r}: {item!r} is not key=value")
        if key not in _KEYS[kind]:
            allowed = ", ".join(_KEYS[kind]) or "none"
            raise FaultSpecError(f"fault {spec!r}: {kind} has no key {key!r} (keys: "
                                 f"{allowed})")
        try:
            params[key] = float(int(value, 0)) if value.strip().lower().startswith("0x") \
                else float(value)
        except ValueError:
            raise FaultSpecError(f"fault {spec!r}: {key}={value!r} is not a number") from None
    fault = Fault(kind, frame, start, end, params)
    try:
        fault.check()
    except FaultParamError as exc:
        raise FaultSpecError(f"fault {spec!r}: {exc}") from None
    return fault
