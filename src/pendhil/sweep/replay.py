"""One row of a sweep's results, run again from the results file alone, with its session."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..cosim.session import RunResult
from ..scenario import Scenario
from .columns import metric_keys
from .results import read_metadata, read_table, row_dict, same_value
from .sampling import row_at
from .spec import SweepError, sweep_from_text
from .worker import execute_row


def replay_row(path: str | Path, run: int, *, out_dir: str | Path | None = None,
               record: bool = True,
               fmu: str | None = None) -> tuple[Scenario, RunResult, dict[str, Any]]:
    """Run index ``run`` of the results at ``path`` again: the spec and scenario text
    stored in the file rebuild the row (its values are checked against the table's),
    the run goes through the sweep's own run function on a fresh FMU instance and, with
    ``record``, into an MCAP session in ``out_dir``. Returns the run's scenario, its
    result and ``{"file", "row", "values", "matches", "differs"}``: ``matches`` is True
    when every metric equals the table's (``differs`` names those that do not)."""
    p = Path(path)
    if not p.is_file():
        raise SweepError(f"--from-sweep {p}: no such file")
    meta = read_metadata(p)
    spec = sweep_from_text(meta["spec"], name=meta["name"],
                           scenario_source=meta["scenario"])
    if spec.digest() != meta.get("digest"):
        raise SweepError(f"--from-sweep {p}: the stored spec does not rebuild its digest")
    table = read_table(p)
    stored = row_dict(table, run)
    if not 0 <= run < spec.n_runs:
        raise SweepError(f"--row {run}: the sweep has runs 0..{spec.n_runs - 1}")
    row = row_at(spec, run)  # that row alone, whatever the sweep's size
    if row.values_json() != stored["values"]:
        raise SweepError(f"--row {run}: the rebuilt values {row.values_json()} differ "
                         f"from the table's {stored['values']}")
    res, out = execute_row(spec, row, fmu=fmu, record=record, out_dir=out_dir, reuse=False)
    from .worker import result_row

    again = result_row(spec, row, res, out, 0.0)
    differs = [k for k in ("status", *metric_keys())
               if not same_value(again[k], stored[k])]
    info = {"file": str(p), "row": run, "values": dict(row.values), "delay": res.delay,
            "matches": not differs, "differs": differs}
    return res.world, out, info
