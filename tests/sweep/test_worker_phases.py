"""A sweep worker's per-run set-up cut without changing a row: the phases it times add up
to the rows' own times, a chunk that names an installed spec by its digest gives the rows
a chunk carrying the spec gives, a row resolved once by ``check_rows`` is the scenario a
fresh parse gives, the chunks cover every row once, in order, sized for the workers, and
a tuned worker's malloc reuses a run's pages."""

from __future__ import annotations

import copy
import math
import os
import platform
import subprocess
import sys

import pytest

from pendhil.sweep import resolve, rows
from pendhil.sweep.executors import DASK_CHUNKS, chunked
from pendhil.sweep.sampling import Row, _copy_table, _with_fixed, check_rows
from pendhil.sweep.spec import SweepError, sweep_from_text
from pendhil.sweep.worker import PHASES, PhaseClock, install, run_chunk

SPEC = """
name = "phases"
scenario = "default"
seed = 5
samples = 3
[set]
duration = 0.4
"disturbances.0.t" = 0.2
[grid]
design = ["integrate:0", "ackermann"]
[random]
"plant.m_s" = { dist = "uniform", rel = 0.2 }
"plant.b" = { dist = "uniform", rel = 0.2 }
"""


@pytest.fixture(scope="module")
def spec():
    return sweep_from_text(SPEC, name="phases")


def _same_rows(a, b):
    assert [r["run"] for r in a] == [r["run"] for r in b]
    for ra, rb in zip(a, b, strict=True):
        for k, v in ra.items():
            if k in ("wall_s", "loop_s"):
                continue
            w = rb[k]
            assert v == w or (isinstance(v, float) and math.isnan(v) and math.isnan(w)), k


def test_the_phases_add_up_to_the_rows_times(spec):
    all_rows = rows(spec)
    clock = PhaseClock()
    out = run_chunk(spec, all_rows, clock=clock)
    assert clock.runs == len(all_rows) == len(out)
    s = clock.seconds
    assert set(s) == set(PHASES) and all(v > 0.0 for v in s.values())
    # the step loop's own time is what each row reports, summed in the same order
    assert s["loop"] == sum(r["loop_s"] for r in out)
    # a row's wall time runs from resolving it to its metrics (the table row is after)
    in_wall = sum(v for k, v in s.items() if k != "row")
    assert in_wall <= sum(r["wall_s"] for r in out)
    assert in_wall > 0.9 * sum(r["wall_s"] for r in out)
    us = clock.us_per_run()
    assert us["loop"] == pytest.approx(s["loop"] / len(out) * 1e6)
    _same_rows(out, run_chunk(spec, all_rows))  # timing changes nothing


def test_a_chunk_naming_an_installed_spec_gives_the_same_rows(spec):
    all_rows = rows(spec)
    key = install(spec)
    assert key == spec.digest()
    _same_rows(run_chunk(key, all_rows[:4]), run_chunk(spec, all_rows[:4]))
    with pytest.raises(SweepError, match="no sweep spec 0123 is installed"):
        run_chunk("0123", all_rows[:1])


def test_a_row_checked_once_is_the_scenario_a_fresh_parse_gives(spec):
    all_rows = rows(spec)
    check_rows(spec, all_rows)
    kept = resolve(spec, all_rows[4])
    assert resolve(spec, all_rows[4]) is kept  # not parsed again
    fresh_spec = sweep_from_text(SPEC, name="phases")  # no cache of its own yet
    assert resolve(fresh_spec, all_rows[4]) == kept
    # the same index with other values is resolved for those values, not looked up
    other = Row(4, all_rows[4].sample, all_rows[4].seed,
                tuple((k, v * 1.1 if k == "plant.m_s" else v) for k, v in all_rows[4].values))
    res = resolve(spec, other)
    assert res is not kept
    assert res.world.runs[0].plant.m_s == pytest.approx(kept.world.runs[0].plant.m_s * 1.1)
    # checking another sweep lets this one's rows go (one sweep's rows are kept at a time)
    check_rows(fresh_spec, rows(fresh_spec))
    assert resolve(spec, all_rows[4]) is not kept
    assert resolve(fresh_spec, all_rows[4]) is resolve(fresh_spec, all_rows[4])


def test_a_copied_scenario_table_equals_deepcopy_and_shares_nothing(spec):
    base = _with_fixed(spec)
    c = _copy_table(base)
    assert c == copy.deepcopy(base)

    def containers(v):
        if isinstance(v, dict):
            yield v
            for x in v.values():
                yield from containers(x)
        elif isinstance(v, list):
            yield v
            for x in v:
                yield from containers(x)

    ids = {id(x) for x in containers(base)}
    assert not ids & {id(x) for x in containers(c)}


@pytest.mark.parametrize("sizing", [{}, DASK_CHUNKS], ids=["pool", "dask"])
@pytest.mark.parametrize("n, workers", [(1000, 2), (1000, 1), (100_000, 2), (10, 2), (1, 3),
                                        (0, 2)])
def test_chunks_cover_every_row_once_in_order_shrinking_to_single_rows(n, workers, sizing):
    per, most = sizing.get("per_worker", 4), sizing.get("most", 64)
    items = list(range(n))
    chunks = chunked(items, workers, **sizing)
    assert [x for c in chunks for x in c] == items
    sizes = [len(c) for c in chunks]
    assert all(1 <= s <= most for s in sizes)
    assert sizes == sorted(sizes, reverse=True)  # guided: never a larger chunk later
    if n:
        assert sizes[0] == max(1, min(most, n // (per * workers)))
        # the tail: the last rows one a chunk, so no worker waits on a long last chunk
        tail = min(n, per * workers - 1)
        assert sizes[-tail:] == [1] * tail
    if n == 1000 and workers == 2:
        # still few submissions: ~1/20 of the rows on the pool, ~1/40 on Dask
        assert len(chunks) < (64 if not sizing else 32)


_FAULTS = """
import resource, sys
import numpy as np
from pendhil.sweep.worker import tune_malloc
tuned = tune_malloc() if sys.argv[1] == "tune" else None
for _ in range(20):  # settle
    np.ones((10001, 9)).sum()
f0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(200):  # a run's outputs, allocated, written and freed
    np.ones((10001, 9)).sum()
print(tuned, resource.getrusage(resource.RUSAGE_SELF).ru_minflt - f0)
"""


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="mallopt is glibc's")
def test_tuned_malloc_reuses_a_runs_pages_under_dasks_trim_threshold(tmp_path):
    """Under Dask's MALLOC_TRIM_THRESHOLD_=65536 every 720 kB array is mapped afresh (its
    176 pages faulted in again); tuned, the same pages are reused."""
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    faults = {}
    for mode in ("plain", "tune"):
        p = subprocess.run([sys.executable, "-c", _FAULTS, mode], capture_output=True,
                           text=True, env=env, timeout=120, check=True)
        tuned, n = p.stdout.split()
        faults[mode] = int(n)
        assert tuned == ("True" if mode == "tune" else "None")
    assert faults["plain"] > 200 * 100  # ≥ 100 of the 176 pages, every time
    assert faults["tune"] < 200 * 5
