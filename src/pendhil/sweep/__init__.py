"""Robustness sweeps: one scenario, many co-simulations, a table and a figure.

:mod:`.spec` reads and checks a sweep spec (TOML), :mod:`.sampling` turns it into runs
(grid × Monte Carlo, each validated as a scenario), :mod:`.worker` runs them (one reused
FMU instance per process, designs cached), :mod:`.executors` on a process pool or a Dask
cluster, :mod:`.results` keeps the Parquet table, :mod:`.summary` counts and draws.
"""

from .runner import SweepOutcome, results_path, run_sweep
from .sampling import Resolved, Row, resolve, rows
from .spec import SweepError, SweepSpec, load_sweep, parse_sweep, shipped_sweeps, sweep_from_text

__all__ = ["Resolved", "Row", "SweepError", "SweepOutcome", "SweepSpec", "load_sweep",
           "parse_sweep", "resolve", "results_path", "rows", "run_sweep", "shipped_sweeps",
           "sweep_from_text"]
