"""What the recorder hands to its writer — the options' types and the writer
configuration — and what the writer reports back.

Named tuples, not dataclasses: a frozen dataclass took ~0.3 ms to define, part of what
importing the recorder costs every recorded co-simulation (``benchmarks/log_cost.py
--sim``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, NamedTuple, get_args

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


class WriterConfig(NamedTuple):
    """Everything the writer needs to write one session file (pickled to the writer
    process). ``metadata``: MCAP metadata records by name (string values); ``attachments``:
    name → (media type, bytes)."""

    part_path: str
    start_ns: int  # session start, ns since the epoch (log_time = start_ns + t·1e9)
    nslots: int  # ring slots (power of two)
    flush_interval: float  # s of wall time between flushes
    fsync: bool  # also os.fsync at every flush
    metadata: Mapping[str, Mapping[str, str]]
    attachments: Mapping[str, tuple[str, bytes]]
    shm_name: str = ""  # the shared-memory ring (process writer only)
    nice: int = 10  # the writer process's niceness increment
    can_log: str = ""  # also write /can/frames to this CAN log (pendhil.log.export.canlog)


class WriterReport(NamedTuple):
    """What the writer reports when it ends (see :meth:`SessionWriter.finish
    <pendhil.log.record.writer.SessionWriter.finish>`)."""

    path: Path  # the final .mcap, or the .part when it could not be closed
    complete: bool  # summary written and renamed: a complete MCAP file
    error: str = ""  # the write failure ("" when none): path, errno and its text
    last_t: float = 0.0  # session time (s) of the newest record saved
    messages: int = 0  # messages saved
    lost: int = 0  # records received after a write failure and not saved

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> WriterReport:
        """The report from the writer's one JSON line."""
        return cls(path=Path(doc["path"]), complete=bool(doc.get("complete", True)),
                   error=str(doc.get("error", "")), last_t=float(doc.get("last_t", 0.0)),
                   messages=int(doc.get("messages", 0)), lost=int(doc.get("lost", 0)))

    def saved(self) -> str:
        """``PATH (12.250 s of session, 49012 messages)``: what a reader will find."""
        return f"{self.path} ({self.last_t:.3f} s of session, {self.messages} messages)"
