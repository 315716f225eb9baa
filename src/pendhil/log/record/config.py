"""What the recorder hands to its writer — the options' types and the writer
configuration — and what the writer reports back.

Plain classes with ``__slots__``, neither dataclasses nor named tuples: a frozen dataclass
took ~0.3 ms to define and a named tuple ~0.14 ms, part of what importing the recorder
costs every recorded co-simulation (``benchmarks/log_cost.py --sim``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, get_args

#: ``"virtual"``: ``t`` is simulated time (co-simulation, lock-step HIL); ``"wall"``: wall
#: time since the session started (real-time HIL).
Clock = Literal["virtual", "wall"]
#: Where the MCAP writer runs: its own process (no GIL shared with the control loop), a
#: thread of the recording process (where starting a process is not possible), or
#: ``"inline"``: the recording thread itself, synchronously, as the ring fills or reaches
#: the session-time lag bound (virtual clock only: a co-simulation, which has no deadline
#: and gains nothing from a second interpreter; :mod:`pendhil.log.record.inline`).
WriterKind = Literal["process", "thread", "inline"]
#: What a record does when the writer is behind: ``"drop"`` it (counted; a real-time loop
#: never blocks) or ``"wait"`` for the writer (virtual time: nothing is lost, and the
#: un-persisted span stays under ``pendhil.log.record.ring.MAX_LAG_S`` of session time).
OnFull = Literal["drop", "wait"]

CLOCKS: tuple[str, ...] = get_args(Clock)
WRITER_KINDS: tuple[str, ...] = get_args(WriterKind)
ON_FULL: tuple[str, ...] = get_args(OnFull)


def check_options(clock: str, writer: str, on_full: str | None) -> None:
    """:class:`~pendhil.log.errors.RecorderError` naming a bad clock, writer or on_full
    (or the inline writer asked for the wall clock or for dropping)."""
    from ..errors import RecorderError

    if clock not in CLOCKS:
        raise RecorderError(f"clock must be 'virtual' or 'wall', not {clock!r}")
    if writer not in WRITER_KINDS:
        raise RecorderError(f"writer must be 'process', 'thread' or 'inline', not {writer!r}")
    if on_full is not None and on_full not in ON_FULL:
        raise RecorderError(f"on_full must be 'drop' or 'wait', not {on_full!r}")
    if writer == "inline" and (clock == "wall" or on_full == "drop"):
        raise RecorderError("writer 'inline' writes in the recording thread, for the virtual "
                            "clock only (it never drops: a real-time loop would stall)")


class _Record:
    """Fields by name (``__slots__``), compared and shown by their values."""

    __slots__: tuple[str, ...] = ()

    def _values(self) -> tuple[Any, ...]:
        return tuple(getattr(self, name) for name in self.__slots__)

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and self._values() == other._values()

    __hash__ = None  # type: ignore[assignment]  # (mappings inside)

    def __repr__(self) -> str:
        fields = ", ".join(f"{n}={getattr(self, n)!r}" for n in self.__slots__)
        return f"{type(self).__name__}({fields})"


class WriterConfig(_Record):
    """Everything the writer needs to write one session file (pickled to the writer
    process). ``metadata``: MCAP metadata records by name (string values); ``attachments``:
    name → (media type, bytes); ``start_ns`` the session start, ns since the epoch
    (log_time = start_ns + t·1e9); ``nslots`` ring slots (a power of two);
    ``flush_interval`` s of wall time between flushes; ``fsync`` also ``os.fsync`` at
    every flush; ``shm_name`` the shared-memory ring (process writer only); ``nice`` the
    writer process's niceness increment; ``can_log`` also write /can/frames to this CAN
    log (pendhil.log.export.canlog)."""

    __slots__ = ("part_path", "start_ns", "nslots", "flush_interval", "fsync", "metadata",
                 "attachments", "shm_name", "nice", "can_log")

    def __init__(self, part_path: str, start_ns: int, nslots: int, flush_interval: float,
                 fsync: bool, metadata: Mapping[str, Mapping[str, str]],
                 attachments: Mapping[str, tuple[str, bytes]], shm_name: str = "",
                 nice: int = 10, can_log: str = "") -> None:
        self.part_path = part_path
        self.start_ns = start_ns
        self.nslots = nslots
        self.flush_interval = flush_interval
        self.fsync = fsync
        self.metadata = metadata
        self.attachments = attachments
        self.shm_name = shm_name
        self.nice = nice
        self.can_log = can_log

    def replace(self, **changes: Any) -> WriterConfig:
        """A copy with ``changes`` (field → value)."""
        return WriterConfig(**{**{n: getattr(self, n) for n in self.__slots__}, **changes})


class WriterReport(_Record):
    """What the writer reports when it ends (see :meth:`SessionWriter.finish
    <pendhil.log.record.writer.SessionWriter.finish>`): ``path`` the final .mcap, or the
    .part when it could not be closed; ``complete`` summary written and renamed (a
    complete MCAP file); ``error`` the write failure ("" when none: path, errno and its
    text); ``last_t`` session time (s) of the newest record saved; ``messages`` saved;
    ``lost`` records received after a write failure and not saved."""

    __slots__ = ("path", "complete", "error", "last_t", "messages", "lost")

    def __init__(self, path: Path, complete: bool, error: str = "", last_t: float = 0.0,
                 messages: int = 0, lost: int = 0) -> None:
        self.path = path
        self.complete = complete
        self.error = error
        self.last_t = last_t
        self.messages = messages
        self.lost = lost

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> WriterReport:
        """The report from the writer's one JSON line."""
        return cls(path=Path(doc["path"]), complete=bool(doc.get("complete", True)),
                   error=str(doc.get("error", "")), last_t=float(doc.get("last_t", 0.0)),
                   messages=int(doc.get("messages", 0)), lost=int(doc.get("lost", 0)))

    def saved(self) -> str:
        """``PATH (12.250 s of session, 49012 messages)``: what a reader will find."""
        return f"{self.path} ({self.last_t:.3f} s of session, {self.messages} messages)"
