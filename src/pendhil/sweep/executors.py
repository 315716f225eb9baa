"""Where the runs of a sweep execute: a local process pool, or a Dask distributed cluster.

Both send the same function (:func:`pendhil.sweep.worker.run_chunk`) the same chunks of
rows and yield each chunk's result rows as it finishes. A row's result depends only on
the row (its values and seed; the worker's FMU instance is reset per run), so the table
is the same whichever executor ran it and however many workers it had.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Generator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from .sampling import Row
from .spec import SweepError, SweepSpec
from .worker import run_chunk

log = logging.getLogger(__name__)

ResultChunk = list[dict[str, Any]]


def chunked(rows: Sequence[Row], workers: int, *, most: int = 8) -> list[list[Row]]:
    """The rows in consecutive chunks of about len/(16·workers), 1 to ``most`` rows each:
    enough rows to amortise a submission (a run is ~0.1 s, a submission ~1 ms), small
    enough that the last chunks leave no worker idle for long."""
    size = max(1, min(most, len(rows) // max(1, 16 * workers)))
    return [list(rows[i:i + size]) for i in range(0, len(rows), size)]


def default_workers() -> int:
    """``os.cpu_count()`` (1 when unknown)."""
    return os.cpu_count() or 1


def pool_results(spec: SweepSpec, chunks: Sequence[list[Row]], workers: int,
                 fmu: str | None = None) -> Generator[ResultChunk, None, None]:
    """Run the chunks on a local :class:`ProcessPoolExecutor` of ``workers`` processes,
    at most 2·workers chunks in flight; yields each chunk's rows as it finishes. Closing
    the generator (an interrupted sweep) cancels what has not started."""
    if workers < 1:
        raise SweepError(f"--workers must be >= 1, got {workers}")
    todo = list(chunks)
    with ProcessPoolExecutor(max_workers=workers) as ex:
        pending: set[Future[ResultChunk]] = set()
        try:
            while todo or pending:
                while todo and len(pending) < 2 * workers:
                    pending.add(ex.submit(run_chunk, spec, todo.pop(0), fmu))
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield f.result()
        finally:
            for f in pending:
                f.cancel()


def dask_results(spec: SweepSpec, chunks: Sequence[list[Row]], address: str,
                 fmu: str | None = None) -> Generator[ResultChunk, None, None]:
    """Run the chunks on the Dask distributed cluster whose scheduler is at ``address``
    (``tcp://HOST:PORT``): the spec is scattered to every worker once, each chunk is one
    task; yields each chunk's rows as it finishes. Raises :class:`SweepError` when Dask
    is not installed or the scheduler cannot be reached."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise SweepError("--scheduler needs Dask distributed: pip install "
                         "'pendhil[dask]'") from None
    try:
        client = Client(address, timeout=15)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"--scheduler {address}: cannot connect: {exc}") from None
    with client:
        log.info("dask: %d worker(s) at %s", len(client.scheduler_info()["workers"]),
                 address)
        spec_f = client.scatter(spec, broadcast=True)
        futures = [client.submit(run_chunk, spec_f, c, fmu, pure=False) for c in chunks]
        try:
            for f in as_completed(futures):
                yield f.result()
        finally:
            client.cancel(futures)
