"""Running a sweep: check every run, execute the missing ones, keep the table up to date."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..names import slug
from .executors import chunked, dask_results, default_workers, pool_results
from .results import ResultsWriter, done_runs
from .sampling import check_rows, rows
from .spec import SweepError, SweepSpec
from .worker import metric_keys, warm

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepOutcome:
    """What :func:`run_sweep` did: the results file, runs in the spec, runs executed now,
    runs found already done (``--resume``), wall time of the execution (s)."""

    path: Path
    total: int
    ran: int
    skipped: int
    wall: float
    workers: int
    executor: str


def results_path(spec: SweepSpec, out_dir: Path) -> Path:
    """``<out_dir>/<sweep name>.parquet``."""
    return out_dir / f"{slug(spec.name)}.parquet"


def run_sweep(spec: SweepSpec, out_dir: Path, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, fmu: str | None = None,
              progress: Callable[[int], None] | None = None,
              on_start: Callable[[int], None] | None = None) -> SweepOutcome:
    """Run the sweep into ``<out_dir>/<name>.parquet``.

    Every run is resolved (and so validated) before the first starts. Without ``resume``
    an existing result is an error (nothing is overwritten); with it, only the run
    indices missing from the file (and its parts) run. Rows are written in batches as
    they finish; an interrupted sweep (KeyboardInterrupt) still merges what finished into
    the file before the exception propagates. ``on_start(n)``: the number of runs about
    to execute; ``progress(n)``: n more runs finished.
    """
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be >= 1, got {workers}")
    all_rows = rows(spec)
    check_rows(spec, all_rows)
    path = results_path(spec, out_dir)
    parts = path.with_suffix(".parts")
    if not resume and (path.exists() or parts.exists()):
        raise SweepError(f"{path} exists: --resume to run only what is missing, or "
                         "remove it")
    done = done_runs(path, spec) if resume else set()
    todo = [r for r in all_rows if r.index not in done]
    n_workers = workers if workers is not None else default_workers()
    if on_start is not None:
        on_start(len(todo))
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"--out {out_dir}: cannot create the directory: {exc}") from None
    writer = ResultsWriter(path, spec, metric_keys())
    chunks = chunked(todo, n_workers)
    t0 = time.perf_counter()
    if scheduler is None:
        warm(spec, todo)  # the forked workers inherit the designs
    results = (dask_results(spec, chunks, scheduler, fmu) if scheduler is not None
               else pool_results(spec, chunks, n_workers, fmu))
    last_flush = t0
    try:
        for chunk in results:
            writer.add(chunk)
            now = time.perf_counter()
            if now - last_flush > 2.0:
                writer.flush()
                last_flush = now
            if progress is not None:
                progress(len(chunk))
    finally:
        results.close()
        wall = time.perf_counter() - t0
        writer.finish()
    log.info("sweep %s: %d runs in %.1f s", spec.name, len(todo), wall)
    return SweepOutcome(path=path, total=len(all_rows), ran=len(todo), skipped=len(done),
                        wall=wall, workers=n_workers,
                        executor="dask" if scheduler is not None else "pool")
