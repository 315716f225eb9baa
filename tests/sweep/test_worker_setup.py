"""The sweep worker's cheap per-run set-up gives what the plain way gives: the designer's
scenario parsed once per design input equals one parsed for the row itself, a fresh block
and estimator copied from the cached templates are independent of them and of each other,
and a chunk's rows do not depend on the order the worker runs them in."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from pendhil.loop import Measurement
from pendhil.scenario import parse_scenario
from pendhil.sweep import resolve, rows
from pendhil.sweep.sampling import _with_fixed, apply_value, is_design_side
from pendhil.sweep.spec import sweep_from_text
from pendhil.sweep.worker import build, run_chunk

SPEC = """
name = "setup"
scenario = "default"
seed = 3
samples = 3
[set]
duration = 0.3
"disturbances.0.t" = 0.15
[grid]
design = ["integrate:0", "ackermann"]
"estimator.force_noise" = [20.0, 40.0]
[random]
"plant.m_s" = { dist = "uniform", rel = 0.2 }
"""


@pytest.fixture(scope="module")
def spec():
    return sweep_from_text(SPEC, name="setup")


def _designer_the_plain_way(spec, row):
    d = copy.deepcopy(_with_fixed(spec))
    for k, v in row.values:
        if is_design_side(k):
            apply_value(d, k, v)
    d["sensors"]["seed"] = row.seed  # the wire's table names a seed (pendhil.sweep.sampling)
    name = f"{spec.name}-run{row.index}"
    d["name"] = name
    return parse_scenario(d, name=name)


def test_cached_designer_equals_the_rows_own(spec):
    for row in rows(spec):
        res = resolve(spec, row)
        assert res.designer == _designer_the_plain_way(spec, row)
        assert res.designer.name == res.world.name == f"setup-run{row.index}"
        assert res.world.runs[0].plant.m_s != res.designer.runs[0].plant.m_s


def test_fresh_block_and_estimator_are_independent_copies(spec):
    res = resolve(spec, rows(spec)[0])
    a, b = build(res), build(res)
    assert a.block is not b.block and a.estimator is not b.estimator
    est_b0 = list(b.estimator.xhat)
    w_b0 = b.block.w
    m = Measurement(0.0, 0.01, 0.02, 1.0)
    for _ in range(50):
        a.block.step(a.estimator.update(m, a.block.u))
    assert a.estimator.xhat != est_b0 and a.block.w != w_b0  # a has moved …
    assert b.estimator.xhat == est_b0 and b.block.w == w_b0  # … b (and the template) not
    c = build(res)
    assert c.estimator.xhat == est_b0 and c.block.w == w_b0 and c.block.k == 0
    with pytest.raises(ValueError):  # the shared matrices cannot be written
        c.estimator.Ad[0, 0] = 1.0
    assert np.shares_memory(c.estimator.Ad, a.estimator.Ad)


def test_rows_do_not_depend_on_the_order_they_run_in(spec):
    all_rows = rows(spec)
    fwd = {r["run"]: r for r in run_chunk(spec, all_rows)}
    back = {r["run"]: r for r in run_chunk(spec, all_rows[::-1])}
    assert fwd.keys() == back.keys() == set(range(spec.n_runs))
    for i, r in fwd.items():
        for k, v in r.items():
            if k in ("wall_s", "loop_s"):
                continue
            w = back[i][k]
            assert v == w or (isinstance(v, float) and math.isnan(v) and math.isnan(w)), k
