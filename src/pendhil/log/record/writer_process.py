"""Entry point of the MCAP writer process: ``python -m pendhil.log.record.writer_process``.

Started by :class:`pendhil.log.record.host.ProcessHost`: reads the
:class:`~pendhil.log.record.config.WriterConfig` (pickled) on stdin, attaches the shared-memory
ring, prints ``READY`` once the file's header, metadata, attachments and schemas are
written (or one JSON line ``{"error": …}`` if that failed), drains the ring into
:class:`~pendhil.log.record.writer.SessionWriter` until the close record arrives (or the recording
process disappears) and prints its report (final path, what was saved, the write failure
if any) as one JSON line.

Signals: SIGINT is ignored (Ctrl-C reaches the whole process group; the recording process
closes the session and this process must live to write its end). SIGTERM likewise gives
the recording process ``TERM_GRACE_S`` to close; after that, or if it is gone, this
process finishes the file itself (status ``aborted``).
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import sys
import time

from ..errors import SessionWriteError
from .config import WriterConfig
from .consumer import Consumer
from .drain import run_consumer
from .writer import SessionWriter

#: s the recording process has to close the session after a SIGTERM reached this one
TERM_GRACE_S = 10.0


def main() -> int:
    """Process host: config (pickled) on stdin, 'READY' then the report on stdout."""
    from multiprocessing import shared_memory

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    cfg: WriterConfig = pickle.load(sys.stdin.buffer)
    # lower priority than the control loop: on a busy machine the scheduler should rather
    # delay this (the ring buffers seconds) than preempt the loop when this wakes up
    try:
        os.nice(cfg.nice)
    except OSError:  # pragma: no cover
        pass
    parent = os.getppid()
    shm = shared_memory.SharedMemory(name=cfg.shm_name)
    # both ends have it mapped now: remove the name at once, so that no crash of either
    # process can leak the segment (unlink also balances this process's tracker entry)
    shm.unlink()
    try:
        return _serve(cfg, shm.buf, parent)
    finally:
        shm.close()


def _serve(cfg: WriterConfig, buf: object, parent: int) -> int:
    terminated: list[float] = []
    signal.signal(signal.SIGTERM, lambda _s, _f: terminated.append(time.monotonic()))
    try:
        writer = SessionWriter(cfg)
    except SessionWriteError as exc:
        print(json.dumps({"error": str(exc)}), flush=True)
        return 1
    consumer = Consumer(buf, cfg.nslots, writer.on_batch, writer.on_long)
    print("READY", flush=True)

    def alive() -> bool:
        if os.getppid() != parent:
            return False
        return not terminated or time.monotonic() - terminated[0] < TERM_GRACE_S

    status, counts, dropped = run_consumer(writer, consumer, cfg.flush_interval, alive=alive)
    if status == "aborted" and terminated:
        counts = {"reason": "the writer process was terminated (SIGTERM) and the recording "
                            "process did not close the session"}
    report = writer.finish(status, counts, dropped)
    print(json.dumps(report), flush=True)
    consumer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
