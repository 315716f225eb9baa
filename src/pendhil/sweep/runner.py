"""Running a sweep: check every run, execute the missing ones, keep the table up to date."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..cosim.session import DEFAULT_LOOP, LoopKind
from ..log.errors import SessionTerminated
from ..log.naming import os_error_text
from ..log.record.sigterm import SigtermAsInterrupt
from ..names import slug
from .columns import metric_keys
from .executors import (
    DASK_CHUNKS,
    chunked,
    connect_dask,
    dask_results,
    dask_workers,
    pool_results,
    worker_count,
)
from .lock import OutputLock
from .results import ResultsWriter, done_runs
from .sampling import Row, check_rows, resolve, row_at, rows
from .spec import SweepError, SweepSpec
from .worker import warm, warm_plant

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


#: the run-count limit of a sweep unless ``max_runs`` says otherwise: the shipped study is
#: ~1000 runs (~0.1 s each on a core); 100 000 is hours on this kind of machine, and the
#: rows, their checks and the table grow with the count (a billion would exhaust memory
#: before the first run)
DEFAULT_MAX_RUNS = 100_000


#: runs a dry run times (spread over the sweep) for its per-run figure
PROBE_RUNS = 4


def results_path(spec: SweepSpec, out_dir: Path) -> Path:
    """``<out_dir>/<sweep name>.parquet``."""
    return out_dir / f"{slug(spec.name)}.parquet"


def check_size(spec: SweepSpec, max_runs: int) -> None:
    """:class:`SweepError` naming the count when the sweep has more than ``max_runs`` runs
    (checked from the spec alone, before a row is built)."""
    if max_runs < 1:
        raise SweepError(f"--max-runs must be >= 1, got {max_runs}")
    n = spec.n_runs
    if n > max_runs:
        points = n // spec.samples
        raise SweepError(f"sweep {spec.name!r} has {n} runs ({points} grid point(s) x "
                         f"{spec.samples} sample(s)), more than --max-runs {max_runs}; "
                         "see the time it takes with --dry-run, then raise --max-runs")


def check_out(out_dir: Path, path: Path) -> None:
    """The output places are usable before any run: ``out_dir`` a directory (or absent),
    the results file and its parts neither of the wrong kind."""
    if out_dir.exists() and not out_dir.is_dir():
        raise SweepError(f"--out {out_dir}: exists and is not a directory")
    if path.exists() and not path.is_file():
        raise SweepError(f"the sweep results path {path} exists and is not a regular file "
                         "(a directory?); move it away or give another --out")
    parts = path.with_suffix(".parts")
    if parts.exists() and not parts.is_dir():
        raise SweepError(f"{parts} exists and is not a directory (the sweep keeps its "
                         "batches there); move it away or give another --out")


@dataclass(frozen=True)
class DryRun:
    """What :func:`dry_run` found: runs in the spec and to do, the workers it would
    start, the measured time of one run (s) and the estimated wall time (s)."""

    total: int
    todo: int
    workers: int
    executor: str
    per_run_s: float
    estimate_s: float
    over_limit: bool


def dry_run(spec: SweepSpec, out_dir: Path, *, workers: int | None = None,
            scheduler: str | None = None, resume: bool = False, fmu: str | None = None,
            max_runs: int = DEFAULT_MAX_RUNS, loop: LoopKind = DEFAULT_LOOP) -> DryRun:
    """Count the runs and estimate the time without running the sweep or writing a file.

    The per-run figure is measured in this process: the mean time of up to
    ``PROBE_RUNS`` runs spread evenly over the run indices (a sweep's runs differ: one
    that falls early ends early), each run twice and timed the second time (the first
    builds the FMU instance and the design, which a worker does once per design).
    Estimate = runs to do x that figure / workers (local pool; with a scheduler, per Dask
    worker). Only the probed runs are checked; nothing is written.
    """
    from .worker import run_chunk

    if max_runs < 1:
        raise SweepError(f"--max-runs must be >= 1, got {max_runs}")
    total = spec.n_runs
    over = total > max_runs
    done = 0
    path = results_path(spec, out_dir)
    if resume:
        check_out(out_dir, path)
        done = len(done_runs(path, spec))
    todo = max(0, total - done)
    k = min(PROBE_RUNS, total)
    probes = [row_at(spec, i * total // k) for i in range(k)]
    for r in probes:
        resolve(spec, r)
    times = [float(run_chunk(spec, [r, r], fmu, loop)[-1]["wall_s"]) for r in probes]
    per_run = sum(times) / len(times)
    n_workers = 1 if scheduler is not None else worker_count(workers, todo)
    return DryRun(total=total, todo=todo, workers=n_workers,
                  executor="dask" if scheduler is not None else "pool",
                  per_run_s=per_run, estimate_s=todo * per_run / n_workers,
                  over_limit=over)


def run_sweep(spec: SweepSpec, out_dir: Path, *, workers: int | None = None,
              scheduler: str | None = None, resume: bool = False, fmu: str | None = None,
              max_runs: int = DEFAULT_MAX_RUNS,
              progress: Callable[[int], None] | None = None,
              on_start: Callable[[int], None] | None = None,
              loop: LoopKind = DEFAULT_LOOP) -> SweepOutcome:
    """Run the sweep into ``<out_dir>/<name>.parquet``; every run in ``loop`` (the native
    C loop, default, or the Python reference loop: the same numbers).

    The run count is checked against ``max_runs`` first; every run is resolved (and so
    validated) and the output places checked before the first starts. Without ``resume``
    an existing result is an error (nothing is overwritten); with it, only the run
    indices missing from the file (and its parts) run. One sweep at a time writes into
    ``out_dir`` (:class:`~pendhil.sweep.lock.OutputLock`). Local workers:
    min(``workers``, runs, CPUs). Rows are written in batches as they finish; an
    interrupted sweep (Ctrl-C, or SIGTERM, which ends it the same way) ends its workers,
    merges what finished into the file and re-raises, with a note saying what was saved.
    A results file that cannot be written (full or read-only disk) is a
    :class:`SweepError` naming it. ``on_start(n)``: the number of runs about to execute;
    ``progress(n)``: n more runs finished.
    """
    if workers is not None and workers < 1:
        raise SweepError(f"--workers must be >= 1, got {workers}")
    check_size(spec, max_runs)
    path = results_path(spec, out_dir)
    check_out(out_dir, path)
    all_rows = rows(spec)
    check_rows(spec, all_rows)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(f"--out {out_dir}: cannot create the directory: "
                         f"{os_error_text(exc)}") from None
    with OutputLock(out_dir):
        return _run_locked(spec, out_dir, path, all_rows, workers=workers,
                           scheduler=scheduler, resume=resume, fmu=fmu, progress=progress,
                           on_start=on_start, loop=loop)


def _run_locked(spec: SweepSpec, out_dir: Path, path: Path, all_rows: list[Row], *,
                workers: int | None, scheduler: str | None, resume: bool, fmu: str | None,
                progress: Callable[[int], None] | None,
                on_start: Callable[[int], None] | None,
                loop: LoopKind = DEFAULT_LOOP) -> SweepOutcome:
    parts = path.with_suffix(".parts")
    check_out(out_dir, path)  # again, now that no other sweep can be making them
    if not resume and (path.exists() or parts.exists()):
        raise SweepError(f"{path} exists: --resume to run only what is missing, or "
                         "remove it")
    done = done_runs(path, spec) if resume else set()
    todo = [r for r in all_rows if r.index not in done]
    n_workers = worker_count(workers, len(todo)) if scheduler is None else 0
    # connected before anything is written: an unreachable scheduler leaves nothing
    client = connect_dask(scheduler) if scheduler is not None else None
    try:
        writer = ResultsWriter(path, spec, metric_keys())
    except SweepError:
        if client is not None:
            client.close()
        raise
    if on_start is not None:
        on_start(len(todo))
    chunks = (chunked(todo, max(1, n_workers)) if client is None
              else chunked(todo, dask_workers(client), **DASK_CHUNKS))
    sigterm = SigtermAsInterrupt()  # SIGTERM ends the sweep as Ctrl-C does
    sigterm.install()
    t0 = time.perf_counter()
    finished = 0
    try:
        if scheduler is None:
            warm(spec, todo)  # the forked workers inherit the designs …
            warm_plant(fmu, loop)  # … and the FMU's description, the loop's library
        results = (dask_results(spec, chunks, client, fmu, loop) if client is not None
                   else pool_results(spec, chunks, n_workers, fmu, loop))
        last_flush = t0
        try:
            for chunk in results:
                writer.add(chunk)
                finished += len(chunk)
                now = time.perf_counter()
                if now - last_flush > 2.0:
                    writer.flush()
                    last_flush = now
                if progress is not None:
                    progress(len(chunk))
        finally:
            results.close()  # cancels what has not started, ends the pool's workers
    except BaseException as exc:
        _finish_after(writer, exc, finished, len(todo), path)
        raise
    finally:
        sigterm.restore()
    wall = time.perf_counter() - t0
    writer.finish()
    log.info("sweep %s: %d runs in %.1f s", spec.name, len(todo), wall)
    return SweepOutcome(path=path, total=len(all_rows), ran=len(todo), skipped=len(done),
                        wall=wall, workers=n_workers,
                        executor="dask" if scheduler is not None else "pool")


def _finish_after(writer: ResultsWriter, exc: BaseException, finished: int, todo: int,
                  path: Path) -> None:
    """Merge what finished after ``exc`` ended the sweep early; say what was saved as a
    note on ``exc`` (never raises: the first error is the one reported)."""
    try:
        writer.finish()
    except SweepError as err:
        if err is not exc and writer.error is not exc:
            exc.add_note(f"pendhil: {err}")
        return
    except Exception as err:  # noqa: BLE001 - the original exception must win
        exc.add_note(f"pendhil: the finished runs could not be merged ({err}); they are "
                     f"in {writer.parts} (pendhil sweep --resume)")
        return
    what = ("terminated by SIGTERM" if isinstance(exc, SessionTerminated) else
            "interrupted" if isinstance(exc, KeyboardInterrupt) else "stopped")
    if not path.exists():
        exc.add_note(f"pendhil: sweep {what} before its first run finished: nothing written")
        return
    exc.add_note(f"pendhil: sweep {what}: {finished} of {todo} run(s) finished and saved "
                 f"in {path} (pendhil sweep --resume runs the rest)")
