"""Where the runs of a sweep execute: a local process pool, or a Dask distributed cluster.

Both send the same function (:func:`pendhil.sweep.worker.run_chunk`) the same chunks of
rows and yield each chunk's result rows as it finishes. A row's result depends only on
the row (its values and seed; the worker's FMU instance is reset per run), so the table
is the same whichever executor ran it and however many workers it had.
"""

from __future__ import annotations

import logging
import os
import signal
from collections.abc import Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from ..cosim.session import DEFAULT_LOOP, LoopKind
from .lock import drop_inherited
from .sampling import Row
from .spec import SweepError, SweepSpec
from .worker import install, run_chunk, tune_malloc

log = logging.getLogger(__name__)

ResultChunk = list[dict[str, Any]]


def chunked(rows: Sequence[Row], workers: int, *, per_worker: int = 4,
            most: int = 64) -> list[list[Row]]:
    """The rows in consecutive chunks, in order, each of ⌊remaining/(per_worker·workers)⌋
    rows (1 to ``most``): guided self-scheduling. The first chunks are large enough to
    amortise a submission (a ten-second run is ~5 ms in the native loop; a pool submission
    ~0.1 ms), the sizes shrink as the rows run out and the last per_worker·workers − 1
    rows go one a chunk, so no worker is left running a long last chunk while the others
    wait (with equal chunks of len/(16·workers) that tail was up to a whole chunk, ~0.15 s
    of a 1000-run sweep on two workers); ``most`` keeps progress and an interrupted
    sweep's saved rows fine-grained. A Dask task costs far more: :data:`DASK_CHUNKS`."""
    per = per_worker * max(1, workers)
    out: list[list[Row]] = []
    i, n = 0, len(rows)
    while i < n:
        size = max(1, min(most, (n - i) // per))
        out.append(list(rows[i:i + size]))
        i += size
    return out


#: :func:`chunked`'s sizing on a Dask cluster: ⌊remaining/(2·workers)⌋ rows, up to 256 (a
#: chunk ≤ ~1.3 s of native-loop runs). Each Dask task costs ~2 ms of CPU in the client
#: and the scheduler (and on a LocalCluster its nannies) — the process that, on a machine
#: of as many cores as workers, competes with the workers for them; the pool's sizing
#: (4·workers, up to 64: 51 tasks for 1000 runs on 2 workers, 26 on 1) made the 2-worker
#: sweep pay twice the 1-worker sweep's overhead. Measured (``benchmarks/sweep.py``, 1000
#: runs, 2 cores, quiet): 2 vs 1 worker 1.77-1.84 with the pool's sizing, 1.82-1.94 with
#: this (25 and 13 tasks); ⌊remaining/workers⌋ (12 tasks on 1) gave 1.75-1.83 (its last
#: chunks too long: a worker waits).
DASK_CHUNKS: dict[str, int] = {"per_worker": 2, "most": 256}


def default_workers() -> int:
    """The CPUs this process may run on (``os.sched_getaffinity``; ``os.cpu_count``
    elsewhere; 1 when unknown)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def worker_count(requested: int | None, runs: int) -> int:
    """How many local workers a sweep of ``runs`` runs starts: min(requested, runs, CPUs),
    at least 1 (the default ``requested``: the CPUs). More processes than CPUs only
    time-slice (and each holds an FMU instance); more than runs sit idle. A capped
    request is logged (a warning: the note the user sees)."""
    cpus = default_workers()
    want = cpus if requested is None else requested
    n = max(1, min(want, runs, cpus))
    if requested is not None and n < requested:
        log.warning("--workers %d capped at %d (%d run(s) to do, %d CPU(s))", requested, n,
                    runs, cpus)
    return n


def _worker_start(spec: SweepSpec) -> None:
    """Pool worker start: SIGTERM kills (the parent ends its workers that way), Ctrl-C
    is the parent's to handle (it reaches the whole process group), the parent's
    ``--out`` lock is not held by the worker (it ends with the parent), the spec is
    installed (:func:`~pendhil.sweep.worker.install`: chunks name it by its digest) and
    malloc tuned (:func:`~pendhil.sweep.worker.tune_malloc`)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    drop_inherited()  # the --out lock is the parent's alone
    install(spec)
    tune_malloc()


def _stop_workers(ex: ProcessPoolExecutor, grace: float = 5.0) -> None:
    """End the pool's worker processes now (an interrupted sweep): SIGTERM, then SIGKILL
    after ``grace`` s; nothing is left running."""
    procs = list((getattr(ex, "_processes", None) or {}).values())
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(grace)
        if p.is_alive():  # pragma: no cover - SIGTERM is not caught in a worker
            p.kill()
            p.join()


def pool_results(spec: SweepSpec, chunks: Sequence[list[Row]], workers: int,
                 fmu: str | None = None, loop: LoopKind = DEFAULT_LOOP
                 ) -> Generator[ResultChunk, None, None]:
    """Run the chunks on a local :class:`ProcessPoolExecutor` of ``workers`` processes,
    at most 2·workers chunks in flight; yields each chunk's rows as it finishes. Closing
    the generator early (an interrupted sweep) cancels what has not started and ends the
    worker processes (the runs in flight are lost; every finished row was yielded). A
    worker that dies is a :class:`SweepError`."""
    if workers < 1:
        raise SweepError(f"--workers must be >= 1, got {workers}")
    todo = list(chunks)
    ex = ProcessPoolExecutor(max_workers=workers, initializer=_worker_start,
                             initargs=(spec,))
    key = spec.digest()
    pending: set[Future[ResultChunk]] = set()
    finished = False
    try:
        while todo or pending:
            while todo and len(pending) < 2 * workers:
                pending.add(ex.submit(run_chunk, key, todo.pop(0), fmu, loop))
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for f in done:
                try:
                    rows = f.result()
                except BrokenProcessPool as exc:
                    raise SweepError(f"a sweep worker process died ({exc}); the runs "
                                     "finished so far are kept (--resume)") from None
                yield rows
        finished = True
    finally:
        # an interrupted sweep ends the workers without cancelling the futures first: the
        # pool's manager thread then marks every pending future broken; a future cancelled
        # before that makes the manager thread itself fail with InvalidStateError (CPython
        # 3.11's ProcessPoolExecutor.terminate_broken), a traceback on stderr
        if not finished:
            _stop_workers(ex)
        ex.shutdown(wait=True)


#: s a Dask scheduler has to accept the connection and answer the handshake
DASK_TIMEOUT_S = 10.0


def _probe_dask(address: str, timeout: float) -> None:
    """Connect to ``address`` and complete Dask's handshake within ``timeout`` s, else
    :class:`SweepError` naming what happened. (distributed's own connect bounds the TCP
    connect but waits for the handshake forever — a silent service hangs it — and reads
    a non-Dask reply as a frame length: 'Unable to allocate 3.07 EiB'.)"""
    import asyncio
    import socket
    from urllib.parse import urlsplit

    from distributed.comm.core import connect

    url = urlsplit(address if "://" in address else f"tcp://{address}")
    if url.scheme == "tcp" and url.hostname and url.port:
        try:  # nothing listening is said at once (distributed retries until its timeout)
            socket.create_connection((url.hostname, url.port), timeout=timeout).close()
        except ConnectionRefusedError:
            raise SweepError(f"--scheduler {address}: nothing listens there (connection "
                             "refused)") from None
        except OSError as exc:
            raise SweepError(f"--scheduler {address}: cannot connect: {exc}") from None

    async def attempt() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
        await comm.close()

    try:
        asyncio.run(attempt())
    except TimeoutError:
        raise SweepError(f"--scheduler {address}: no Dask scheduler answered within "
                         f"{timeout:g} s (connect and handshake)") from None
    except OSError as exc:
        raise SweepError(f"--scheduler {address}: cannot connect: {exc}") from None
    except (ValueError, TypeError) as exc:
        raise SweepError(f"--scheduler {address}: not a Dask scheduler address "
                         f"(tcp://HOST:PORT): {exc}") from None
    except Exception as exc:  # noqa: BLE001 - whatever a foreign service's reply causes
        raise SweepError(f"--scheduler {address}: the service there is not a Dask "
                         f"scheduler (its reply failed the handshake: "
                         f"{type(exc).__name__}: {str(exc)[:120]})") from None


def connect_dask(address: str, timeout: float = DASK_TIMEOUT_S) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address`` (``tcp://HOST:PORT``).
    Raises :class:`SweepError` when Dask is not installed, or no Dask scheduler answers
    at ``address`` within ``timeout`` s (connect and handshake)."""
    try:
        from distributed import Client
    except ImportError:
        raise SweepError("--scheduler needs Dask distributed: pip install "
                         "'pendhil[dask]'") from None
    _probe_dask(address, timeout)
    try:
        client = Client(address, timeout=timeout)
    except Exception as exc:  # noqa: BLE001 - connect, handshake, identity: all named
        raise SweepError(f"--scheduler {address}: cannot connect: "
                         f"{type(exc).__name__}: {str(exc)[:160]}") from None
    log.info("dask: %d worker(s) at %s", len(client.scheduler_info()["workers"]), address)
    return client


def dask_workers(client: Any) -> int:
    """The workers of the Dask cluster of ``client`` (at least 1: what the chunks are
    sized for)."""
    return max(1, len(client.scheduler_info().get("workers", {})))


def dask_results(spec: SweepSpec, chunks: Sequence[list[Row]], client: Any,
                 fmu: str | None = None, loop: LoopKind = DEFAULT_LOOP
                 ) -> Generator[ResultChunk, None, None]:
    """Run the chunks on the Dask cluster of ``client`` (:func:`connect_dask`; closed at
    the end): the spec is scattered to every worker once and every worker's malloc tuned
    (:func:`~pendhil.sweep.worker.tune_malloc`), each chunk is one task; yields each
    chunk's rows as it finishes."""
    from distributed import as_completed

    with client:
        client.run(tune_malloc)
        spec_f = client.scatter(spec, broadcast=True)
        futures = [client.submit(run_chunk, spec_f, c, fmu, loop, pure=False) for c in chunks]
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            client.cancel(futures)
