"""The results table of a sweep: one Parquet file, one row per run, written as runs finish.

While a sweep runs, finished rows are appended in batches as complete Parquet files in
``<name>.parts/`` next to the result; each part is readable on its own, so a sweep that is
interrupted — even killed — keeps every batch written. When the sweep ends the parts and
any earlier result are merged into ``<name>.parquet`` (sorted by run index; the parts are
then removed). Every file carries the sweep's spec text, its scenario's text and their
digest in the schema metadata (``pendhil.sweep``): ``--resume`` refuses a file of another
spec and ``pendhil sim --from-sweep`` rebuilds a row from the file alone.
"""

from __future__ import annotations

import json
import math
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..log.naming import os_error_text
from .spec import SweepError, SweepSpec

META_KEY = b"pendhil.sweep"
#: columns every table has besides the swept keys and the metrics
FIXED_COLUMNS = ("run", "sample", "seed", "design", "status", "message", "wall_s", "loop_s",
                 "values")


def axis_column(key: str, metric_keys: Sequence[str] = ()) -> str | None:
    """The column of swept ``key``: the key itself, ``axis.<key>`` when that name is taken
    by a fixed or metric column (``duration``), None for ``design`` (the ``design``
    column holds it)."""
    if key == "design":
        return None
    if key in FIXED_COLUMNS or key in metric_keys or key == "duration":
        return f"axis.{key}"
    return key


def _pa() -> Any:
    import pyarrow

    return pyarrow


def _pq() -> Any:
    import pyarrow.parquet

    return pyarrow.parquet


def spec_metadata(spec: SweepSpec) -> dict[str, Any]:
    """What a results file records about the sweep that made it."""
    return {"name": spec.name, "digest": spec.digest(), "n_runs": spec.n_runs,
            "spec": spec.source, "scenario": spec.scenario.source,
            "scenario_name": spec.scenario.name, "run": spec.run.label,
            "keys": list(spec.keys)}


def schema(spec: SweepSpec, metric_keys: Sequence[str]) -> Any:
    """The table's columns: run, sample, seed, design, each swept key (float64, int64 or
    string — vectors and poles as JSON text), status, message, wall_s (the row's time in
    its worker, s), loop_s (of which the step loop), the metrics
    (balanced and limit_cycle bool, samples and saturated_steps int64, others float64),
    values (the row's values as JSON)."""
    pa = _pa()
    cols = [("run", pa.int64()), ("sample", pa.int64()), ("seed", pa.int64()),
            ("design", pa.string())]
    for a in spec.grid + spec.random:
        col = axis_column(a.key, metric_keys)
        if col is None:
            continue
        vals = a.values
        if a.dist is not None or all(isinstance(v, float) for v in vals):
            typ = pa.float64()
        elif all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            typ = pa.int64()
        else:
            typ = pa.string()
        cols.append((col, typ))
    cols += [("status", pa.string()), ("message", pa.string()), ("wall_s", pa.float64()),
             ("loop_s", pa.float64())]
    for k in metric_keys:
        typ = (pa.bool_() if k in ("balanced", "limit_cycle") else
               pa.int64() if k in ("samples", "saturated_steps") else pa.float64())
        cols.append((k, typ))
    cols.append(("values", pa.string()))
    meta = {META_KEY: json.dumps(spec_metadata(spec)).encode()}
    return pa.schema(cols, metadata=meta)


def _column(rows: Sequence[dict[str, Any]], name: str, text: bool) -> list[Any]:
    """Column ``name`` of the rows; a text column's non-text values as JSON."""
    col = [r.get(name) for r in rows]
    if text:
        return [v if isinstance(v, str) else json.dumps(v) for v in col]
    return col


class ResultsWriter:
    """Appends finished rows to ``<out>/<name>.parts/`` in batches (:meth:`add`,
    :meth:`flush`) and merges everything into ``<out>/<name>.parquet`` (:meth:`finish`)."""

    def __init__(self, path: Path, spec: SweepSpec, metric_keys: Sequence[str], *,
                 batch: int = 64) -> None:
        self.path = path
        self.parts = path.with_suffix(".parts")
        self.schema = schema(spec, metric_keys)
        self.batch = batch
        self._rows: list[dict[str, Any]] = []
        #: the part files this writer wrote, as written (the merge need not read them back)
        self._mine: dict[Path, Any] = {}
        pa = _pa()
        self._text = {f.name: f.type == pa.string() for f in self.schema}
        _pq()  # the writing and the merge's sort (pyarrow.compute), imported before any run
        import pyarrow.compute  # noqa: F401
        #: the first write failure (a SweepError naming the file); nothing is written after
        self.error: SweepError | None = None
        self.written = 0  # rows in the part files of this writer
        try:
            self.parts.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _write_error(self.parts, exc, "") from None
        self._n = len(list(self.parts.glob("part-*.parquet")))

    def add(self, rows: Sequence[dict[str, Any]]) -> None:
        """Queue finished rows; a full batch is written at once."""
        self._rows.extend(rows)
        if len(self._rows) >= self.batch:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows as one more part file (nothing when none is queued)."""
        if self.error is not None:
            raise self.error
        if not self._rows:
            return
        pa, pq = _pa(), _pq()
        cols = {k: _column(self._rows, k, text) for k, text in self._text.items()}
        table = pa.Table.from_pydict(cols, schema=self.schema)
        tmp = self.parts / f".part-{self._n:05d}.tmp"
        try:
            pq.write_table(table, tmp)
            part = self.parts / f"part-{self._n:05d}.parquet"
            tmp.rename(part)  # complete or absent
        except OSError as exc:
            _remove(tmp)
            self.error = _write_error(tmp, exc, self._saved())
            raise self.error from None
        self._mine[part] = table
        self._n += 1
        self.written += len(self._rows)
        self._rows.clear()

    def _saved(self) -> str:
        return (f"; the {self.written} row(s) written before are kept in {self.parts} "
                "(pendhil sweep --resume merges them, on a disk with room)"
                if self.written else "")

    def finish(self) -> Path:
        """Flush, merge the earlier result and every part into the one file (sorted by
        run index, one row per index), remove the parts; returns the file (not written
        when there is nothing at all to merge)."""
        self.flush()
        pa, pq = _pa(), _pq()
        tables = [t.cast(self.schema) for t in _tables(self.path, self.parts, self._mine)]
        if not tables:  # nothing finished (a sweep stopped before its first batch)
            shutil.rmtree(self.parts, ignore_errors=True)
            return self.path
        table = pa.concat_tables(tables)
        table = _dedupe(table.sort_by("run"))
        tmp = self.path.with_suffix(".parquet.tmp")
        try:
            pq.write_table(table, tmp)
            tmp.replace(self.path)
        except OSError as exc:
            _remove(tmp)
            self.error = _write_error(tmp, exc, self._saved() or (
                f"; the finished rows are kept in {self.parts}" if self.parts.exists()
                else ""))
            raise self.error from None
        shutil.rmtree(self.parts, ignore_errors=True)
        return self.path


def _write_error(path: Path, exc: OSError, saved: str) -> SweepError:
    """The one-line error of a results file that cannot be written."""
    return SweepError(f"cannot write the sweep results {path}: {os_error_text(exc)}{saved}")


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass


def _dedupe(table: Any) -> Any:
    runs = table.column("run").to_pylist()
    keep = [i for i, r in enumerate(runs) if i == 0 or runs[i - 1] != r]
    return table if len(keep) == len(runs) else table.take(keep)


def _tables(path: Path, parts: Path, known: dict[Path, Any] | None = None) -> list[Any]:
    """The tables of the result file and of every part file (``known``: parts already in
    memory, as written)."""
    pq = _pq()
    known = known or {}
    files = ([path] if path.is_file() else []) + sorted(parts.glob("part-*.parquet"))
    return [known[f] if f in known else pq.read_table(f) for f in files]


def read_metadata(path: Path) -> dict[str, Any]:
    """The ``pendhil.sweep`` record of a results file; :class:`SweepError` if it has none
    or cannot be read."""
    try:
        meta = _pq().read_schema(path).metadata or {}
    except (OSError, ValueError) as exc:
        raise SweepError(f"cannot read the sweep results {path}: {exc}") from None
    if META_KEY not in meta:
        raise SweepError(f"{path} is not a pendhil sweep result (no {META_KEY.decode()} "
                         "metadata)")
    try:
        out = json.loads(meta[META_KEY])
    except (ValueError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: its {META_KEY.decode()} metadata is corrupt (not JSON: "
                         f"{exc})") from None
    bad = ([k for k in _META_TEXT if not isinstance(out.get(k), str)]
           if isinstance(out, dict) else ["the record itself (not a JSON object)"])
    if bad:
        raise SweepError(f"{path}: its {META_KEY.decode()} metadata is corrupt "
                         f"({', '.join(bad)} missing or not text)")
    return dict(out)


#: the text fields of a results file's ``pendhil.sweep`` record that rebuild its spec
_META_TEXT = ("name", "digest", "spec", "scenario")


def done_runs(path: Path, spec: SweepSpec) -> set[int]:
    """Run indices already in the result file and its parts; raises :class:`SweepError`
    when they were written by another spec (or scenario)."""
    parts = path.with_suffix(".parts")
    files = ([path] if path.is_file() else []) + sorted(parts.glob("part-*.parquet"))
    done: set[int] = set()
    for f in files:
        meta = read_metadata(f)
        if meta.get("digest") != spec.digest():
            raise SweepError(f"--resume: {f} was written by another sweep spec or scenario "
                             f"({meta.get('name')!r}, digest {meta.get('digest')}; this "
                             f"spec: {spec.digest()})")
        try:
            runs = _pq().read_table(f, columns=["run"]).column("run").to_pylist()
        except (OSError, ValueError, KeyError) as exc:
            raise SweepError(f"--resume: cannot read the runs of {f}: {exc}") from None
        done.update(runs)
    return done


def read_table(path: Path) -> Any:
    """The results file as a pyarrow Table (:class:`SweepError` if unreadable)."""
    try:
        return _pq().read_table(path)
    except (OSError, ValueError) as exc:
        raise SweepError(f"cannot read the sweep results {path}: {exc}") from None


def row_dict(table: Any, run: int) -> dict[str, Any]:
    """The row of run index ``run`` as a dict; :class:`SweepError` when absent."""
    runs = table.column("run").to_pylist()
    if run not in runs:
        raise SweepError(f"--row {run}: the results have no run {run} "
                         f"({len(runs)} rows, runs {min(runs, default=0)}.."
                         f"{max(runs, default=-1)})")
    i = runs.index(run)
    return {c: table.column(c)[i].as_py() for c in table.column_names}


def same_value(a: Any, b: Any) -> bool:
    """Equality with NaN equal to NaN (for comparing metrics)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return bool(a == b)
