"""The run function of a sweep, the same in a process pool and on a Dask worker.

:func:`run_chunk` runs a few rows and returns one result dict each. Per worker process it
keeps one :class:`~pendhil.cosim.plant.FmuPlant` per FMU file, reset for every run
(``fmi2Reset``: the run a fresh instance gives, bit for bit), and the designed gains and
estimators keyed by what they are designed from (the designer's plant, controller or
estimator spec and Ts), so a design is computed once per worker, not once per run. No
MCAP session is written unless asked (:func:`execute_row` with ``record``).
"""

from __future__ import annotations

import atexit
import copy
import ctypes
import dataclasses
import functools
import math
import multiprocessing.util
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..cosim.master import run_built, run_metrics
from ..cosim.plant import FmuPlant, default_fmu, read_model_description
from ..cosim.session import DEFAULT_LOOP, LoopKind, RunResult, SimSession
from ..fmu import FmuError
from ..scenario import (
    BuiltRun,
    DisturbanceSchedule,
    EstimatorChoice,
    ScenarioError,
    build_controller,
    build_estimator,
    metrics_options,
)
from .columns import metric_keys
from .results import axis_column
from .sampling import Resolved, Row, designer, resolve
from .spec import SweepError, SweepSpec

_PLANTS: dict[str, FmuPlant] = {}
_GAINS: dict[Any, tuple[Any, dict[str, Any]]] = {}
_ESTIMATORS: dict[Any, EstimatorChoice] = {}
_CACHE_MAX = 256
_SPECS: dict[str, SweepSpec] = {}

#: a sweep worker's phases of one run, in order: the row's scenarios (``resolve``), the
#: run built from the cached design (``build``), the FMU reset with the run's parameters
#: and the rig (``reset``), the loop's own set-up and result arrays (``loop_setup``), the
#: step loop itself (``loop``), the metrics (``metrics``), the table row (``row``)
PHASES = ("resolve", "build", "reset", "loop_setup", "loop", "metrics", "row")


@dataclasses.dataclass
class PhaseClock:
    """Seconds spent in each of :data:`PHASES` over ``runs`` runs (perf_counter)."""

    seconds: dict[str, float] = dataclasses.field(
        default_factory=lambda: dict.fromkeys(PHASES, 0.0))
    runs: int = 0

    def add(self, phase: str, s: float) -> None:
        self.seconds[phase] += s

    def us_per_run(self) -> dict[str, float]:
        """µs per run of each phase."""
        return {k: v / max(1, self.runs) * 1e6 for k, v in self.seconds.items()}


@functools.lru_cache(maxsize=8)
def _plant_key(fmu: str | None) -> str:
    """The FMU file of ``fmu`` (None: the default plant FMU), found once per worker
    process: finding the default one checks it against the C sources (hashing them,
    ≈ 10 ms), more than a run's loop costs."""
    return str(Path(fmu) if fmu is not None else default_fmu())


def _plant(fmu: str | None) -> FmuPlant | None:
    key = _plant_key(fmu)
    p = _PLANTS.get(key)
    if p is None or p.failed or p.closed:
        return None
    return p


def close_plants() -> None:
    """Close this process's reused FMU instances (and remove their extracted files)."""
    while _PLANTS:
        _PLANTS.popitem()[1].close()


def _new_plant(fmu: str | None) -> FmuPlant:
    if not _PLANTS:  # pool workers leave by os._exit: only multiprocessing's finalizers run
        atexit.register(close_plants)
        multiprocessing.util.Finalize(None, close_plants, exitpriority=10)
    key = _plant_key(fmu)
    old = _PLANTS.pop(key, None)
    if old is not None:
        old.close()
    p = FmuPlant(None, key)
    _PLANTS[key] = p
    return p


def _cached(cache: dict[Any, Any], key: Any, make: Any) -> Any:
    v = cache.get(key)
    if v is None:
        if len(cache) >= _CACHE_MAX:
            cache.clear()
        v = cache[key] = make()
    return v


_IMMUTABLE = (int, float, complex, str, bytes, bool, type(None), tuple, frozenset)


def _frozen(template: Any) -> Any:
    """``template`` with its numpy arrays made read-only: the copies :func:`_fresh` makes
    share them, so nothing may write into them (an attempt raises, never leaks state
    between runs)."""
    for v in vars(template).values():
        if isinstance(v, np.ndarray):
            v.setflags(write=False)
    return template


def _fresh(template: Any) -> Any:
    """A copy of a never-stepped block or estimator whose per-step state is its own, at a
    tenth of ``copy.deepcopy``'s cost: a shallow copy whose lists are copied (the
    estimator's x̂ and scratch lists; the blocks hold scalars and tuples); the read-only
    arrays (:func:`_frozen`) are shared. Anything else mutable: ``copy.deepcopy``."""
    new = copy.copy(template)
    state = vars(new)
    for k, v in state.items():
        if isinstance(v, list) and all(isinstance(e, _IMMUTABLE) for e in v):
            state[k] = list(v)
        elif not (isinstance(v, _IMMUTABLE) or (isinstance(v, np.ndarray)
                                                 and not v.flags.writeable)):
            return copy.deepcopy(template)
    return new


def build(res: Resolved) -> BuiltRun:
    """The world's run with the designer's gains and estimator: a fresh block and
    estimator (copies of cached, never-stepped templates), the world's disturbances,
    metrics measured against the designer's output limit."""
    w, d = res.world, res.designer
    wrun, drun = w.runs[0], d.runs[0]
    ts = d.ts
    (block, gains), est = _design(drun, ts)
    metrics = metrics_options(wrun)
    metrics["u_limit"] = drun.u_limit()
    fresh_est = est if est.estimator is None else dataclasses.replace(
        est, estimator=_fresh(est.estimator))
    return BuiltRun(scenario=w, run=wrun, ts=ts, block=_fresh(block),
                    gains=gains, estimation=fresh_est,
                    schedule=DisturbanceSchedule(wrun.disturbances), metrics=metrics)


def _design_block(run: Any, ts: float) -> tuple[Any, dict[str, Any]]:
    block, gains = build_controller(run, ts)
    return _frozen(block), gains


def _design_estimator(run: Any, ts: float) -> EstimatorChoice:
    est = build_estimator(run, ts)
    if est.estimator is not None:
        _frozen(est.estimator)
    return est


def warm(spec: SweepSpec, rows: list[Row]) -> int:
    """Design every distinct design of ``rows`` into this process's caches (and import
    what designing needs); a process pool forked afterwards starts with them. Returns the
    number of distinct designs."""
    seen: set[Any] = set()
    for row in rows:
        dsc = designer(spec, row) if spec.design_model != "actual" else None
        if dsc is None:  # designed on each row's world: resolve it
            dsc = resolve(spec, row).designer
        d = dsc.runs[0]
        key = (d.plant, d.controller, d.estimator,
               dataclasses.replace(d.sensors, seed=0), dsc.ts)
        if key not in seen:
            seen.add(key)
            _design(d, dsc.ts)
    return len(seen)


#: bytes: freed memory a sweep worker's malloc (glibc) keeps, and the allocation size
#: below which it serves from its heap, rather than giving memory back to the system at
#: once: a run's arrays (a ten-second run's outputs: 10 001 × 9 doubles, 720 kB) then
#: reuse the same pages instead of being mapped and page-faulted afresh every run. Dask
#: starts its workers with MALLOC_TRIM_THRESHOLD_=65536 (which also fixes the mapping
#: threshold at 128 kB): a run there cost ~1 ms more CPU (5.9 vs 4.9 ms) before this.
MALLOC_KEEP = 32 * 2**20

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters


def tune_malloc() -> bool:
    """Set this process's malloc to keep :data:`MALLOC_KEEP` bytes (a sweep worker's
    start: the pool's initializer, every Dask worker once per sweep); True when set,
    False where the C library has no ``mallopt`` (not glibc: nothing changes)."""
    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    return bool(mallopt(_M_TRIM_THRESHOLD, MALLOC_KEEP)) and bool(
        mallopt(_M_MMAP_THRESHOLD, MALLOC_KEEP))


def warm_plant(fmu: str | None = None, loop: LoopKind = DEFAULT_LOOP) -> None:
    """Load here what a worker's first run loads (a pool forked afterwards inherits it, so
    no worker spends its start on it): the FMU file found (the default one checked
    against its sources), its model description parsed, fmpy's FMI 2.0 layer imported,
    the native loop's library loaded. A failure is left to the runs to report (each a row
    with status ``error``)."""
    try:
        read_model_description(Path(_plant_key(fmu)))
        import fmpy.fmi2  # noqa: F401

        if loop == "native":
            from ..cosim.native import library

            library()
    except (FmuError, OSError):
        pass


def _design(d: Any, ts: float) -> tuple[tuple[Any, dict[str, Any]], EstimatorChoice]:
    """The cached (block, gains) and estimator of the designer's run ``d`` at ``ts``."""
    gkey = (d.plant, d.controller, ts)
    # the estimator is designed on design_params(d): controller.model and .at choose it
    ekey = (d.plant, d.controller.model, d.controller.at, d.estimator,
            dataclasses.replace(d.sensors, seed=0), ts)
    return (_cached(_GAINS, gkey, lambda: _design_block(d, ts)),
            _cached(_ESTIMATORS, ekey, lambda: _design_estimator(d, ts)))


def execute_row(spec: SweepSpec, row: Row, *, fmu: str | None = None, record: bool = False,
                out_dir: str | Path | None = None,
                reuse: bool = True, loop: LoopKind = DEFAULT_LOOP) -> tuple[Resolved, RunResult]:
    """Build and run one row: on this worker's reused FMU instance (``reuse``), recorded
    into an MCAP session with ``record`` (its metadata names the sweep and the row);
    ``loop``: the native or the Python loop (the same numbers)."""
    res = resolve(spec, row)
    return res, execute_resolved(spec, res, fmu=fmu, record=record, out_dir=out_dir,
                                 reuse=reuse, loop=loop)


def execute_resolved(spec: SweepSpec, res: Resolved, *, fmu: str | None = None,
                     record: bool = False, out_dir: str | Path | None = None,
                     reuse: bool = True, loop: LoopKind = DEFAULT_LOOP,
                     clock: PhaseClock | None = None) -> RunResult:
    """:func:`execute_row` of a resolved row; ``clock`` (a sweep's unrecorded runs on the
    reused instance) adds each phase's time to it."""
    if reuse and not record:
        try:
            return _run_phases(res, fmu, loop, clock)
        except FmuError:
            _new_plant(fmu)  # a reset the instance refused: a fresh one, and again
            return _run_phases(res, fmu, loop, clock)
    row = res.row
    meta = {"sweep": {"name": spec.name, "digest": spec.digest(), "run": row.index,
                      "sample": row.sample, "seed": row.seed, "delay": res.delay,
                      "values": row.values_json()}}
    plant = (_plant(fmu) or _new_plant(fmu)) if reuse else None
    try:
        return run_built(res.world, build(res), fmu=fmu, out_dir=out_dir, record=record,
                         plant=plant, delay=res.delay, metadata=meta, loop=loop)
    except FmuError:
        if plant is None:
            raise
        _new_plant(fmu)  # a reset the instance refused: a fresh one, and again
        return run_built(res.world, build(res), fmu=fmu, out_dir=out_dir, record=record,
                         plant=_plant(fmu), delay=res.delay, metadata=meta, loop=loop)


def _run_phases(res: Resolved, fmu: str | None, loop: LoopKind,
                clock: PhaseClock | None) -> RunResult:
    """An unrecorded run on this worker's reused FMU instance, phase by phase (what
    :func:`~pendhil.cosim.master.run_built` does without a recorder: the same numbers)."""
    t0 = time.perf_counter()
    built = build(res)
    plant = _plant(fmu) or _new_plant(fmu)
    t1 = time.perf_counter()
    session = SimSession(built, plant=plant, delay=res.delay)  # fmi2Reset, parameters
    t2 = time.perf_counter()
    out = session.run(loop=loop)
    t3 = time.perf_counter()
    out.metrics = run_metrics(built, out)
    if clock is not None:
        clock.add("build", t1 - t0)
        clock.add("reset", t2 - t1)
        clock.add("loop_setup", t3 - t2 - out.loop_s)
        clock.add("loop", out.loop_s)
        clock.add("metrics", time.perf_counter() - t3)
    return out


def result_row(spec: SweepSpec, row: Row, res: Resolved | None, out: RunResult | None,
               wall: float, error: str = "") -> dict[str, Any]:
    """One table row: index, sample, seed, design, the swept values, status, message,
    wall time (s), every scalar metric (NaN / False where the run gave none)."""
    rec: dict[str, Any] = {"run": row.index, "sample": row.sample, "seed": row.seed,
                           "design": res.design if res is not None else ""}
    keys = metric_keys()
    for k, v in row.values:
        col = axis_column(k, keys)
        if col is not None:
            rec[col] = v
    m = out.metrics if out is not None else {}
    rec["status"] = out.status if out is not None else "error"
    rec["message"] = out.message if out is not None else error
    rec["wall_s"] = wall
    rec["loop_s"] = out.loop_s if out is not None else 0.0
    for k in keys:
        v = m.get(k)
        if k == "balanced":
            v = bool(v) and rec["status"] == "ok"
        elif k in ("limit_cycle",):
            v = bool(v)
        elif k in ("samples", "saturated_steps"):
            v = int(v) if v is not None else 0
        else:
            v = float(v) if isinstance(v, (int, float)) else math.nan
        rec[k] = v
    rec["values"] = row.values_json()
    return rec


def install(spec: SweepSpec) -> str:
    """Keep ``spec`` in this worker process under its digest (a pool worker's start): a
    chunk then names it (:func:`run_chunk`) instead of carrying it, so the spec is not
    pickled per chunk and this process's per-spec caches stay warm. Returns the digest."""
    key = spec.digest()
    _SPECS[key] = spec
    return key


def _installed(spec: SweepSpec | str) -> SweepSpec:
    if not isinstance(spec, str):
        return spec
    try:
        return _SPECS[spec]
    except KeyError:
        raise SweepError(f"no sweep spec {spec} is installed in this worker") from None


def run_chunk(spec: SweepSpec | str, chunk: list[Row], fmu: str | None = None,
              loop: LoopKind = DEFAULT_LOOP,
              clock: PhaseClock | None = None) -> list[dict[str, Any]]:
    """Run the rows of ``chunk`` in order on this worker (see the module doc) in the
    ``loop`` (native or the Python reference: the same numbers); a run whose FMU or
    design fails is a row with status ``error`` and the message, never an exception.
    ``spec``: the spec, or the digest of one :func:`install` ed here; ``clock``: adds
    each phase's time (:data:`PHASES`) to it."""
    spec = _installed(spec)
    out = []
    for row in chunk:
        t0 = time.perf_counter()
        res = resolve(spec, row)
        t1 = time.perf_counter()
        try:
            r = execute_resolved(spec, res, fmu=fmu, loop=loop, clock=clock)
        except (FmuError, ScenarioError) as exc:
            r, error = None, str(exc)
        else:
            error = ""
        t2 = time.perf_counter()
        out.append(result_row(spec, row, res, r, t2 - t0, error))
        if clock is not None:
            clock.add("resolve", t1 - t0)
            clock.add("row", time.perf_counter() - t2)
            clock.runs += 1
    return out
