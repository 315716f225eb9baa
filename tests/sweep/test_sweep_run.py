"""Running sweeps: the same table from every executor, --resume, a row reproduced with its
session, a reused FMU instance bit-identical to a fresh one (tiny sweeps of short runs)."""

from __future__ import annotations

import json
import math

import numpy as np
import pyarrow.parquet as pq
import pytest

from helpers.scenarios import TINY_SWEEP
from pendhil.cli import main
from pendhil.cosim.plant import FmuPlant
from pendhil.cosim.session import simulate
from pendhil.scenario import build_run, load_scenario
from pendhil.sweep import SweepError, run_sweep
from pendhil.sweep.replay import replay_row
from pendhil.sweep.results import ResultsWriter, done_runs, read_table
from pendhil.sweep.spec import sweep_from_text
from pendhil.sweep.summary import summarize
from pendhil.sweep.worker import metric_keys

SPEC = TINY_SWEEP + """[summary]
axes = ["delay", "plant.m_s"]
bins = 2
"""


@pytest.fixture(scope="module")
def spec():
    return sweep_from_text(SPEC, name="tiny")


def _rows(path):
    rows = pq.read_table(path).to_pylist()
    for r in rows:
        r.pop("wall_s")
        r.pop("loop_s")
    return rows


def _same(a, b):
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        assert ra.keys() == rb.keys()
        for k in ra:
            va, vb = ra[k], rb[k]
            assert va == vb or (isinstance(va, float) and math.isnan(va) and math.isnan(vb)), k


def test_fmu_reset_gives_the_run_of_a_fresh_instance():
    sc = load_scenario("friction")  # Stribeck: stick-slip modes, the hardest state to reset
    run = sc.runs[0]
    fresh = simulate(build_run(sc, run))
    with FmuPlant() as plant:
        other = load_scenario("default")
        simulate(build_run(other, other.runs[0]), plant=plant)  # leaves modes and state
        again = simulate(build_run(sc, run), plant=plant)
    assert again.status == fresh.status and len(again.t) == len(fresh.t)
    assert np.array_equal(again.outputs, fresh.outputs)
    assert np.array_equal(again.u, fresh.u)


@pytest.fixture(scope="module")
def pool1(spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("pool1")
    outcome = run_sweep(spec, out, workers=1)
    return outcome


def test_table_has_one_row_per_run_with_values_and_metrics(spec, pool1):
    table = read_table(pool1.path)
    assert pool1.ran == pool1.total == spec.n_runs == 8
    assert table.column("run").to_pylist() == list(range(8))
    cols = set(table.column_names)
    assert {"design", "delay", "plant.m_s", "sensors.noise.theta", "seed", "status",
            "wall_s", "loop_s", "values"} <= cols
    assert all(0 < r["loop_s"] <= r["wall_s"] for r in table.to_pylist())
    assert set(metric_keys()) <= cols
    rows = table.to_pylist()
    assert [r["design"] for r in rows] == ["integrate:0"] * 4 + ["ackermann"] * 4
    assert all(r["status"] in ("ok", "fell") for r in rows)
    assert rows[0]["plant.m_s"] == rows[4]["plant.m_s"]  # common draws per sample
    assert json.loads(rows[1]["values"])["plant.m_s"] == rows[1]["plant.m_s"]
    doc = summarize(table)
    for d in ("integrate:0", "ackermann"):
        sel = [r for r in rows if r["design"] == d]
        assert doc["designs"][d]["runs"] == len(sel)
        assert doc["designs"][d]["balanced_fraction"] == sum(
            r["balanced"] for r in sel) / len(sel)


def test_pool_of_two_and_dask_cluster_give_the_same_table(spec, pool1, tmp_path):
    two = run_sweep(spec, tmp_path / "pool2", workers=2)
    _same(_rows(pool1.path), _rows(two.path))
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        dask = run_sweep(spec, tmp_path / "dask", scheduler=cluster.scheduler_address)
    assert dask.executor == "dask"
    _same(_rows(pool1.path), _rows(dask.path))


def test_resume_runs_only_the_missing_rows(spec, pool1, tmp_path):
    full = pq.read_table(pool1.path)
    out = tmp_path / "r"
    out.mkdir()
    part = full.filter(np.isin(full.column("run").to_numpy(), [0, 2, 5]))
    pq.write_table(part, out / "tiny.parquet")
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(spec, out, workers=1)
    outcome = run_sweep(spec, out, workers=1, resume=True)
    assert (outcome.skipped, outcome.ran) == (3, 5)
    _same(_rows(pool1.path), _rows(outcome.path))
    other = sweep_from_text(SPEC.replace("seed = 11", "seed = 12"), name="tiny")
    with pytest.raises(SweepError, match="another sweep spec"):
        run_sweep(other, out, resume=True)


def test_an_interrupted_sweep_keeps_its_written_batches(spec, pool1, tmp_path):
    rows = pq.read_table(pool1.path).to_pylist()
    writer = ResultsWriter(tmp_path / "tiny.parquet", spec, metric_keys(), batch=2)
    writer.add(rows[:2])  # one batch of 2 written
    writer.add(rows[2:3])  # one queued; then the process "dies"
    assert done_runs(tmp_path / "tiny.parquet", spec) == {0, 1}
    outcome = run_sweep(spec, tmp_path, workers=1, resume=True)
    assert outcome.ran == 6
    _same(_rows(pool1.path), _rows(outcome.path))
    assert not (tmp_path / "tiny.parts").exists()


def test_from_sweep_reproduces_a_row_with_its_session(pool1, tmp_path, capsys):
    row = pq.read_table(pool1.path).to_pylist()[7]  # ackermann, one cycle of delay
    assert row["delay"] == 1
    scenario, res, info = replay_row(pool1.path, 7, out_dir=tmp_path)
    assert info["matches"], info["differs"]
    assert res.log_path is not None and res.log_path.is_file()
    assert main(["sim", "--from-sweep", str(pool1.path), "--row", "7", "--out",
                 str(tmp_path), "--json", "--no-plot"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sweep"]["matches"] is True
    for k in ("max_abs_theta", "max_abs_x", "rms_du", "settling_time"):
        v = doc[k]
        assert (v is None and math.isnan(row[k])) or v == row[k]
    assert main(["sim", "--from-sweep", str(pool1.path), "--row", "99"]) == 2


def test_cli_json_summary_and_figure(tmp_path, capsys):
    p = tmp_path / "tiny.toml"
    p.write_text(SPEC.replace("samples = 2", "samples = 1"))
    assert main(["sweep", str(p), "--out", str(tmp_path), "--workers", "1", "--json",
                 "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["runs"] == 4 and set(doc["designs"]) == {"integrate:0", "ackermann"}
    assert doc["status"]["ok"] + doc["status"]["fell"] == 4
    png = tmp_path / "tiny.png"
    assert doc["figure"].endswith("tiny.png") and png.read_bytes()[:4] == b"\x89PNG"


def test_cli_loop_python_gives_the_native_table(spec, pool1, tmp_path, capsys,
                                                monkeypatch):
    """``--loop python``: every run in the Python reference loop (the C loop is made to
    fail; the forked pool worker inherits that), the native table bit for bit (the pool1
    fixture ran the default, native loop)."""
    from pendhil.cosim import native

    def refuse(*_a, **_k):
        raise AssertionError("the native loop ran under --loop python")

    monkeypatch.setattr(native, "run_native", refuse)
    p = tmp_path / "tiny.toml"
    p.write_text(SPEC)
    assert main(["sweep", str(p), "--out", str(tmp_path), "--workers", "1", "--json",
                 "--quiet", "--no-plot", "--loop", "python"]) == 0
    capsys.readouterr()
    _same(_rows(pool1.path), _rows(tmp_path / "tiny.parquet"))
    with pytest.raises(SystemExit) as exc:
        main(["sweep", str(p), "--loop", "fortran"])
    assert exc.value.code == 2
