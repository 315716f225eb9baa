"""What the recorder hands to its writer: the options' types and the writer configuration."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal, get_args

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


@dataclass(frozen=True)
class WriterConfig:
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
