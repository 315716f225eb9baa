"""Where the MCAP writer runs: its own process (the default) or a thread.

Both hosts take a :class:`~pendhil.log.record.config.WriterConfig`, give the recorder the ring's
buffer once the writer has written the file's header, metadata, attachments and schemas,
say whether the writer is alive, and at the end return the writer's report
(:class:`WriterReport`): where the file is, whether it could be closed, and what was
saved. A failure to write (disk full, read-only) is a :class:`SessionWriteError` naming the
file and the errno — one line, never a traceback of the writer.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from ..errors import RecorderError, SessionWriteError
from .config import WriterConfig, WriterReport
from .consumer import Consumer
from .ring import ring_size

log = logging.getLogger(__name__)


class ProcessHost:
    """The writer in ``python -m pendhil.log.record.writer_process``, fed through shared memory."""

    kind = "process"

    def __init__(self) -> None:
        self._proc: subprocess.Popen[bytes] | None = None
        self._shm: Any = None
        self._shm_named = True

    def start(self, cfg: WriterConfig) -> Any:
        """Start the writer; the ring's buffer once it has written the file's head."""
        from multiprocessing import shared_memory

        self._shm = shared_memory.SharedMemory(create=True, size=ring_size(cfg.nslots))
        # touch every page now: a first-touch page fault (~µs) must not hit the control thread
        self._shm.buf[:] = bytes(len(self._shm.buf))
        cfg = cfg.replace(shm_name=self._shm.name)
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[3])  # src/
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                   else "")
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "pendhil.log.record.writer_process"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, env=env, start_new_session=False)
        assert self._proc.stdin is not None and self._proc.stdout is not None
        try:
            self._proc.stdin.write(pickle.dumps(cfg))
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        self._proc.stdin = None  # closed: communicate() must not flush it
        line = self._proc.stdout.readline()
        if line.strip() == b"READY":
            # the writer has unlinked the name (see writer_process): not ours to clean up
            from multiprocessing import resource_tracker

            resource_tracker.unregister(self._shm._name, "shared_memory")
            self._shm_named = False
            return self._shm.buf
        self._proc.wait(timeout=10)
        if line.startswith(b"{"):
            doc = json.loads(line)
            raise SessionWriteError(doc.get("error") or f"cannot write {cfg.part_path}")
        raise RecorderError(f"the MCAP writer process failed to start writing "
                            f"{cfg.part_path} (exit {self._proc.returncode})")

    def alive(self) -> bool:
        """True while the writer process runs."""
        return self._proc is not None and self._proc.poll() is None

    def wait(self, timeout: float, part: Path) -> WriterReport:
        """Wait for the writer to finish (after the close record); its report."""
        assert self._proc is not None and self._proc.stdout is not None
        try:
            out, _ = self._proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired as exc:
            self._proc.kill()
            self._proc.wait()
            raise RecorderError(f"the MCAP writer did not finish within {timeout} s; the "
                                f"data is in {part} (pendhil log recover)") from exc
        for line in out.decode(errors="replace").splitlines():
            if line.startswith("{"):
                return WriterReport.from_json(json.loads(line))
        raise RecorderError(f"the MCAP writer failed (exit {self._proc.returncode}); the "
                            f"data is in {part} (pendhil log recover)")

    def release(self, producer: Any = None) -> None:
        """Free the shared memory (the producer's closures then drop their records)."""
        if self._shm is None:
            return
        if producer is not None:
            producer.buf = None
            producer.state[1] = -1
        try:
            self._shm.close()
        except BufferError:  # a view still exported somewhere: freed with the process
            pass
        if self._shm_named:
            try:
                self._shm.unlink()
            except FileNotFoundError:  # the writer had unlinked it already
                from multiprocessing import resource_tracker

                resource_tracker.unregister(self._shm._name, "shared_memory")
        self._shm = None


class ThreadHost:
    """The same writer in a daemon thread of this process (GIL stalls, no process)."""

    kind = "thread"

    def __init__(self) -> None:
        self._thread: threading.Thread | None = None
        self._result: list[WriterReport] = []
        self._failure: list[BaseException] = []

    def start(self, cfg: WriterConfig) -> Any:
        """Start the writer thread; the ring's buffer once the file's head is written."""
        from .drain import run_consumer
        from .writer import SessionWriter

        buf = memoryview(bytearray(ring_size(cfg.nslots)))
        buf[:] = bytes(len(buf))  # fault every page in now, not on the control thread
        sw = SessionWriter(cfg)  # raises SessionWriteError
        consumer = Consumer(buf, cfg.nslots, sw.on_batch, sw.on_long)

        def work() -> None:
            try:
                status, counts, dropped = run_consumer(
                    sw, consumer, cfg.flush_interval,
                    alive=lambda: threading.main_thread().is_alive())
                self._result.append(WriterReport.from_json(sw.finish(status, counts,
                                                                     dropped)))
            except BaseException as exc:  # noqa: BLE001 - reported by wait()
                log.exception("the MCAP writer thread failed")
                self._failure.append(exc)

        self._thread = threading.Thread(target=work, name="pendhil-mcap-writer", daemon=True)
        self._thread.start()
        return buf

    def alive(self) -> bool:
        """True while the writer thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def wait(self, timeout: float, part: Path) -> WriterReport:
        """Join the writer thread; its report."""
        assert self._thread is not None
        self._thread.join(timeout)
        if self._thread.is_alive() or not self._result:
            why = f": {self._failure[0]}" if self._failure else ""
            raise RecorderError(f"the MCAP writer thread did not finish{why}; the data is "
                                f"in {part} (pendhil log recover)")
        return self._result[0]

    def release(self, producer: Any = None) -> None:
        """Nothing shared to free (the ring is this process's memory)."""
        if producer is not None:
            producer.buf = None
            producer.state[1] = -1
