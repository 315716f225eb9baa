"""The topics of a pendhil session and their wire formats (MCAP channels and schemas).

Encoding, and why
    Every numeric topic is a *fixed-size* ``cdr`` message (little-endian CDR, the ROS 2
    wire format) described by a ``ros2msg`` schema. Foxglove decodes cdr/ros2msg natively
    and plots every numeric field; mcap-ros2-support decodes it independently (our tests);
    and because each topic's payload has one fixed size and layout, the reader gathers all
    messages of a topic through the chunk's message index straight into a numpy structured
    array (no per-message Python decoding). json would cost 2× on the writer and needs a
    parse per message; protobuf is variable-length. Fields are ordered float64 first, then
    uint32, then 8-bit types, so CDR's natural alignment (relative to the byte after the
    4-byte encapsulation header) inserts no padding and the struct layout below is exact.
    ROS 2 field names must be lower-case, so F, Ḟ, p_A, p_B, F_fr, F_dist are stored as
    ``force``, ``force_dot``, ``p_a``, ``p_b``, ``friction``, ``f_dist``.

Time
    Every message carries its sample time twice: the field ``t`` (float64 seconds on the
    session clock, exactly as the caller passed it) and the MCAP ``log_time``
    (= ``publish_time``) = ``start_ns + round(t·1e9)``, where ``start_ns`` is the wall
    clock (Unix ns) when the session started, stored in the ``session`` metadata record.
    With the virtual clock (co-simulation) ``t`` is simulated time, so Foxglove shows the
    simulated run as if it had started at the real start time and run in real time.

Events
    Events use the well-known Foxglove log schema in JSON: schema name ``foxglove.Log``
    (the exact name Foxglove requires for JSON), encoding ``jsonschema``, message encoding
    ``json``; fields ``timestamp {sec, nsec}``, ``level`` (foxglove.LogLevel: 0 UNKNOWN,
    1 DEBUG, 2 INFO, 3 WARNING, 4 ERROR, 5 FATAL), ``message``, ``name``, ``file``,
    ``line``. The Foxglove Log panel shows them.
"""

from __future__ import annotations

import json
import struct
from typing import Any, Literal

import numpy as np

from ..loop import FLAG_ANTIWINDUP, FLAG_HELD, FLAG_RATE_LIMITED, FLAG_SAFE, FLAG_SATURATED

#: ros2msg primitive → (struct code, numpy dtype, size)
_PRIMS: dict[str, tuple[str, str, int]] = {
    "float64": ("d", "<f8", 8),
    "uint32": ("I", "<u4", 4),
    "int32": ("i", "<i4", 4),
    "uint8": ("B", "u1", 1),
    "bool": ("?", "?", 1),
}

CDR_HEADER = b"\x00\x01\x00\x00"  # CDR_LE encapsulation, options 0


_NO_UNITS: dict[str, str] = {}  # shared, never changed
_NO_CONSTANTS: dict[str, tuple[tuple[str, int], ...]] = {}  # shared, never changed


class TopicSpec:
    """One fixed-size numeric topic: MCAP topic name, ros2msg schema, field layout. A
    plain class with ``__slots__``, fixed once made (a frozen dataclass took ~0.35 ms to
    define at every recorder's import, a named tuple ~0.14 ms).

    ``key`` the Recorder method that writes it; ``fields`` (name, ros2 type), "uint8[8]"
    for fixed arrays; ``units`` field → unit. ``constants``: ros2msg constants per field,
    field → ((NAME, value), …), written right before the field with its type, the block
    Foxglove and Lichtblick read as that field's enum (``enumValuesByDatatypeAndField``):
    the StateTransitions and Raw Messages panels then show ``STATE_ACTIVE (2)`` for
    ``state 2``. ``tick``: how the topic rides in the ring's per-tick record (one slot for
    everything one control tick records, :meth:`pendhil.log.Recorder.tick_writer`): ""
    not at all (it gets its own slots), "fields" its fields after ``t`` one by one,
    "vector" its fields after ``t`` as ONE sequence argument, "own_time" its fields one by
    one INCLUDING its own sample time (a HIL measurement is sampled by the rig before the
    tick reads it); the tick record must fit one ring slot: :data:`TICK_TOPICS` together.
    ``steps``: stored as steps (a piecewise-constant input recorded at its changes,
    :mod:`pendhil.log.record.steps`). ``derived_from``: a derived topic, which the writer
    decodes from this recorded topic (key), never recorded through the ring; its decoder
    is ``pendhil.log.analysis.DECODERS[key]``. ``derived_when``: a derived topic exists in
    the sessions whose metadata has this record (e.g. ``hil``: a bus session); "" = in
    every session.
    """

    __slots__ = ("key", "topic", "schema_name", "fields", "doc", "units", "constants",
                 "tick", "steps", "derived_from", "derived_when")

    def __init__(self, key: str, topic: str, schema_name: str,
                 fields: tuple[tuple[str, str], ...], doc: str,
                 units: dict[str, str] = _NO_UNITS,
                 constants: dict[str, tuple[tuple[str, int], ...]] = _NO_CONSTANTS,
                 tick: Literal["", "fields", "vector", "own_time"] = "",
                 steps: bool = False, derived_from: str = "", derived_when: str = "") -> None:
        self.key = key
        self.topic = topic
        self.schema_name = schema_name
        self.fields = fields
        self.doc = doc
        self.units = units
        self.constants = constants
        self.tick = tick
        self.steps = steps
        self.derived_from = derived_from
        self.derived_when = derived_when

    def replace(self, **changes: Any) -> TopicSpec:
        """A copy with ``changes`` (field → value)."""
        return TopicSpec(**{**{n: getattr(self, n) for n in self.__slots__}, **changes})

    def __repr__(self) -> str:
        return f"TopicSpec({self.key!r}, {self.topic!r})"

    @property
    def struct_fmt(self) -> str:
        """struct format of the CDR body (after the 4-byte header), no '<'."""
        out = []
        for _name, typ in self.fields:
            base, n = _split(typ)
            out.append(f"{n}s" if base == "uint8" and n > 1 else _PRIMS[base][0] * n)
        return "".join(out)

    @property
    def size(self) -> int:
        """Size of the CDR body in bytes (the payload is 4 bytes longer)."""
        return struct.calcsize("<" + self.struct_fmt)

    @property
    def dtype(self) -> np.dtype:
        """numpy dtype of the CDR body (packed, little-endian)."""
        parts: list[tuple[str, str] | tuple[str, str, tuple[int, ...]]] = []
        for name, typ in self.fields:
            base, n = _split(typ)
            parts.append((name, _PRIMS[base][1], (n,)) if n > 1 else (name, _PRIMS[base][1]))
        return np.dtype(parts)

    @property
    def ros2msg(self) -> str:
        """The ros2msg schema text (with the field comments)."""
        lines = [f"# {self.schema_name}: {self.doc}"]
        for name, typ in self.fields:
            lines += [f"{typ} {c}={v}" for c, v in self.constants.get(name, ())]
            unit = self.units.get(name)
            lines.append(f"{typ} {name}" + (f"  # {unit}" if unit else ""))
        return "\n".join(lines) + "\n"


def _split(typ: str) -> tuple[str, int]:
    if typ.endswith("]"):
        base, n = typ[:-1].split("[")
        return base, int(n)
    return typ, 1


_F = "float64"
#: the controller's flag bits (:mod:`pendhil.loop`), as ros2msg constants of /controller
FLAG_CONSTANTS: tuple[tuple[str, int], ...] = (
    ("FLAG_SATURATED", FLAG_SATURATED), ("FLAG_ANTIWINDUP", FLAG_ANTIWINDUP),
    ("FLAG_HELD", FLAG_HELD), ("FLAG_RATE_LIMITED", FLAG_RATE_LIMITED),
    ("FLAG_SAFE", FLAG_SAFE))
#: a received frame's E2E class (``pendhil.can.e2e.FrameClass``; the tests check the
#: values), as ros2msg constants of /can/frames and /rig/status
CLS_CONSTANTS: tuple[tuple[str, int], ...] = tuple(
    (f"CLS_{name}", k) for k, name in enumerate(
        ("OK", "REPEATED", "WRONG_SEQUENCE", "CRC_ERROR", "WRONG_LENGTH", "UNKNOWN_ID",
         "OUT_OF_ORDER", "AUTH_ERROR")))
#: THE topic table: every numeric topic of a session, in channel order. The recorded ones
#: first (their index + 1 is their ring record kind), then the derived ones (the writer
#: decodes them; their channels follow /events). A new topic is one entry here.
TOPICS: tuple[TopicSpec, ...] = (
    TopicSpec("plant", "/plant/state", "pendhil_msgs/msg/PlantState",
              (("t", _F), ("x", _F), ("x_dot", _F), ("theta", _F), ("theta_dot", _F),
               ("force", _F), ("force_dot", _F), ("p_a", _F), ("p_b", _F), ("friction", _F)),
              "true plant state (co-simulation / virtual rig); force F, friction F_fr",
              {"t": "s", "x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s",
               "force": "N", "force_dot": "N/s", "p_a": "Pa", "p_b": "Pa",
               "friction": "N"}, tick="vector"),
    TopicSpec("measurement", "/measurement", "pendhil_msgs/msg/Measurement",
              (("t", _F), ("x", _F), ("theta", _F), ("force", _F), ("valid", "bool")),
              "measured outputs y = [x, theta, F] of eq. (25)",
              {"t": "s", "x": "m", "theta": "rad", "force": "N"}, tick="own_time"),
    TopicSpec("estimate", "/estimate", "pendhil_msgs/msg/StateEstimate",
              (("t", _F), ("x", _F), ("x_dot", _F), ("theta", _F), ("theta_dot", _F),
               ("force", _F), ("force_dot", _F)),
              "state estimate x-hat, named like /plant/state (the order of eq. (22))",
              {"t": "s", "x": "m", "x_dot": "m/s", "theta": "rad", "theta_dot": "rad/s",
               "force": "N", "force_dot": "N/s"}, tick="vector"),
    TopicSpec("controller", "/controller", "pendhil_msgs/msg/ControllerOutput",
              (("t", _F), ("u_req", _F), ("u_applied", _F), ("w", _F), ("flags", "uint32")),
              "u = Kp x + w (V rel. neutral); w the integrator; flags pendhil.loop.FLAG_*",
              {"t": "s", "u_req": "V", "u_applied": "V", "w": "V"},
              {"flags": FLAG_CONSTANTS}, tick="fields"),
    TopicSpec("disturbance", "/disturbance", "pendhil_msgs/msg/Disturbance",
              (("t", _F), ("f_dist", _F), ("tau_dist", _F)),
              "external disturbance inputs: force F_dist and torque tau_dist",
              {"t": "s", "f_dist": "N", "tau_dist": "N*m"}, tick="fields", steps=True),
    TopicSpec("can", "/can/frames", "pendhil_msgs/msg/CanFrame",
              (("t", _F), ("can_id", "uint32"), ("dlc", "uint8"), ("rx", "bool"),
               ("cls", "uint8"), ("data", "uint8[8]")),
              "raw CAN frame; rx true = received, false = sent; cls: classification",
              {"t": "s"}, {"cls": CLS_CONSTANTS}),
    TopicSpec("timing", "/loop/timing", "pendhil_msgs/msg/LoopTiming",
              (("t", _F), ("lateness", _F), ("cycle", _F), ("latency", _F),
               ("overrun", "bool")),
              "loop timing: lateness of the tick, cycle period, sensor-to-actuator latency",
              {"t": "s", "lateness": "s", "cycle": "s", "latency": "s"}, tick="fields"),
    TopicSpec("rig_status", "/rig/status", "pendhil_msgs/msg/RigStatus",
              (("t", _F), ("valve_applied", _F), ("uptime", _F), ("cmd_errors", "uint32"),
               ("state", "uint8"), ("counter", "uint8"), ("cls", "uint8"),
               ("end_stop_neg", "bool"), ("end_stop_pos", "bool"), ("over_pressure", "bool"),
               ("cmd_timeout", "bool"), ("cmd_e2e_error", "bool"), ("sensor_fault", "bool")),
              "the rig's RigStatus frames as the controller received and used them; state 0 "
              "INIT, 1 SAFE, 2 ACTIVE, 3 FAULT; cls the frame's E2E class",
              {"t": "s", "valve_applied": "V", "uptime": "s"},
              {"state": (("STATE_INIT", 0), ("STATE_SAFE", 1), ("STATE_ACTIVE", 2),
                         ("STATE_FAULT", 3)),
               "cls": CLS_CONSTANTS}, derived_from="can", derived_when="hil"),
)
#: the topics recorded through the ring (a prefix of TOPICS: index + 1 = ring record kind)
RECORDED: tuple[TopicSpec, ...] = tuple(s for s in TOPICS if not s.derived_from)
#: the topics the writer derives from recorded ones (channels after /events)
DERIVED: tuple[TopicSpec, ...] = tuple(s for s in TOPICS if s.derived_from)
#: the topics of the per-tick ring record, in the order of their regions in the slot and
#: of a tick writer's arguments
TICK_TOPICS: tuple[TopicSpec, ...] = tuple(s for s in RECORDED if s.tick)
TOPIC_BY_KEY: dict[str, TopicSpec] = {s.key: s for s in TOPICS}

#: the layout version in the ``session`` metadata record (``schema_version``):
#: 1 (files without the key) named the estimate's fields x1 … x6; 2 names them like
#: ``/plant/state`` and adds ``/rig/status``
SCHEMA_VERSION = 2
#: field renames the reader applies to files written before: topic → {old: new}
LEGACY_FIELDS: dict[str, dict[str, str]] = {
    "/estimate": {"x1": "x", "x2": "x_dot", "x3": "theta", "x4": "theta_dot", "x5": "force",
                  "x6": "force_dot"},
}
TOPIC_BY_NAME: dict[str, TopicSpec] = {s.topic: s for s in TOPICS}


def topic_name(topic: str) -> str:
    """The MCAP topic of a topic given by key (``"plant"`` → ``"/plant/state"``); any
    other string (a topic name, or one the table does not know) as it is."""
    spec = TOPIC_BY_KEY.get(topic)
    return spec.topic if spec else topic


EVENTS_TOPIC = "/events"
LOG_SCHEMA_NAME = "foxglove.Log"
LOG_LEVELS = {"unknown": 0, "debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}
LOG_LEVEL_NAMES = {v: k for k, v in LOG_LEVELS.items()}

LOG_JSONSCHEMA: dict[str, Any] = {
    "title": "foxglove.Log",
    "description": "A log message",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object", "title": "time",
            "properties": {"sec": {"type": "integer", "minimum": 0},
                           "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
            "description": "Timestamp of log message",
        },
        "level": {
            "title": "foxglove.LogLevel", "description": "Log level",
            "oneOf": [{"title": k.upper(), "const": v} for k, v in LOG_LEVELS.items()],
        },
        "message": {"type": "string", "description": "Log message"},
        "name": {"type": "string", "description": "Process or node name"},
        "file": {"type": "string", "description": "Filename"},
        "line": {"type": "integer", "minimum": 0, "description": "Line number in the file"},
    },
    "required": ["timestamp", "level", "message", "name", "file", "line"],
}
LOG_SCHEMA_BYTES = json.dumps(LOG_JSONSCHEMA, indent=None).encode()



class TopicTableError(ValueError):
    """The topic table is inconsistent (raised when :mod:`pendhil.log` is imported)."""


def check_table(topics: tuple[TopicSpec, ...] = TOPICS, payload: int = 240) -> None:
    """Raise :class:`TopicTableError`, naming the topic, for an entry that cannot work:
    a duplicate key or topic name, a recorded topic after a derived one, a derived topic
    whose source is missing, a body larger than a ring slot's ``payload``, or a tick record
    (:data:`TICK_TOPICS` together, see :func:`tick_layout`) larger than one slot."""
    keys = [s.key for s in topics]
    names = [s.topic for s in topics]
    for what, seq in (("key", keys), ("topic", names)):
        dup = sorted({x for x in seq if seq.count(x) > 1})
        if dup:
            raise TopicTableError(f"topic table: duplicate {what} {dup[0]!r}")
    seen_derived = False
    for s in topics:
        if s.fields[:1] != (("t", "float64"),):
            raise TopicTableError(f"topic {s.topic}: the first field must be float64 t")
        if s.derived_from:
            seen_derived = True
            src = next((x for x in topics if x.key == s.derived_from), None)
            if src is None or src.derived_from:
                raise TopicTableError(f"topic {s.topic}: derived from {s.derived_from!r}, "
                                      "which is not a recorded topic")
            if s.tick:
                raise TopicTableError(f"topic {s.topic}: a derived topic is not recorded, "
                                      "so it cannot ride in the tick record")
        elif seen_derived:
            raise TopicTableError(f"topic {s.topic}: recorded topics come before the "
                                  "derived ones (their index is their ring record kind)")
        if not s.derived_from and s.size > payload:
            raise TopicTableError(f"topic {s.topic}: its body ({s.size} bytes) does not fit "
                                  f"a ring slot ({payload} bytes)")
    tick_layout(tuple(s for s in topics if s.tick and not s.derived_from), payload)


def tick_layout(tick_topics: tuple[TopicSpec, ...] = TICK_TOPICS,
                payload: int = 240) -> dict[str, int]:
    """Byte offset in a ring slot of each tick topic's region (its body without ``t``,
    unless ``tick == "own_time"``), after the 8-byte slot head and the tick's f8 ``t``.

    Raises :class:`TopicTableError` naming the first topic that does not fit one slot
    (its ``payload`` bytes; the ring's slot is 256 bytes with its 8-byte head and seq)."""
    off, out = 16, {}
    for s in tick_topics:
        out[s.key] = off
        off += s.size - (0 if s.tick == "own_time" else 8)
        if off > 8 + payload:
            raise TopicTableError(
                f"topic {s.topic} does not fit in the tick record: the tick topics up to it "
                f"take {off - 8} of a slot's {payload} bytes; give it tick=\"\" (its own "
                "slots) or move a tick topic out")
    return out


check_table()
