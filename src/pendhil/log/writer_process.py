"""Entry point of the MCAP writer process: ``python -m pendhil.log.writer_process``.

Started by :class:`pendhil.log.Recorder` (``writer="process"``): reads the session
configuration (pickled) on stdin, attaches the shared-memory ring, prints ``READY`` once the
file's header, metadata, attachments and schemas are written, drains the ring into
:class:`~pendhil.log.writer.SessionWriter` until the close record arrives (or the recording
process disappears) and prints the final path as one JSON line.
"""

from __future__ import annotations

import json
import os
import pickle
import signal
import sys
from typing import Any

from .ring import Consumer
from .writer import SessionWriter, run_consumer


def main() -> int:
    """Process host: config (pickled) on stdin, 'READY' then the final path on stdout."""
    from multiprocessing import shared_memory

    # Ctrl-C goes to the whole process group: the recording process decides what happens
    # (it closes the session); this process must survive it to write the end of the file.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    cfg = pickle.load(sys.stdin.buffer)
    # lower priority than the control loop: on a busy machine the scheduler should rather
    # delay this (the ring buffers seconds) than preempt the loop when this wakes up
    try:
        os.nice(int(cfg.get("nice", 10)))
    except OSError:  # pragma: no cover
        pass
    parent = os.getppid()
    shm = shared_memory.SharedMemory(name=cfg["shm_name"])
    # both ends have it mapped now: remove the name at once, so that no crash of either
    # process can leak the segment (unlink also balances this process's tracker entry)
    shm.unlink()
    try:
        _serve(cfg, shm.buf, parent)
    finally:
        shm.close()
    return 0


def _serve(cfg: dict[str, Any], buf: Any, parent: int) -> None:
    terminated: list[int] = []
    signal.signal(signal.SIGTERM, lambda signum, _frame: terminated.append(signum))
    writer = SessionWriter(cfg)
    consumer = Consumer(buf, cfg["nslots"], writer.on_batch, writer.on_long)
    print("READY", flush=True)
    status, counts, dropped = run_consumer(
        writer, consumer, cfg.get("flush_interval", 0.5),
        alive=lambda: os.getppid() == parent and not terminated)
    if terminated:
        counts = {"reason": "the writer process was terminated (SIGTERM)"}
    path = writer.finish(status, counts, dropped)
    print(json.dumps({"path": str(path)}), flush=True)
    consumer.close()


if __name__ == "__main__":
    sys.exit(main())
