"""Shared by every test folder.

The folders under tests/ mirror the packages of src/pendhil (tests/can/ tests pendhil.can,
tests/hil/ pendhil.hil, …); the cross-cutting tests — the layers, the golden runs, the
command line, metrics and plots — stay here, beside what every folder may use:
``helpers/`` (one copy of each helper several tests share: the CLI in a subprocess, a free
port, the remote bus server, the HIL test scenario, the crash harness, the numpy reference
model of the plant), ``data/`` (inputs of some tests) and ``golden/`` (the CLI's JSON of
whole runs). The fixtures below wrap the helpers.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

# `import helpers` from every folder (pytest puts only each test's own folder on sys.path)
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))

from helpers.cli import Result, cli_cmd, cli_env  # noqa: E402
from helpers.remote_bus import RemoteServer  # noqa: E402
from helpers.scenarios import hil_scenario  # noqa: E402


@pytest.fixture
def pendhil() -> Callable[..., Result]:
    """``pendhil(*args, timeout=120, extra_env=None, umask=None, cwd=None)``: the CLI in a
    subprocess, its `Result`."""

    def run(*args: str, timeout: float = 120, extra_env: dict[str, str] | None = None,
            umask: int | None = None, cwd: Path | None = None) -> Result:
        pre = (lambda: os.umask(umask)) if umask is not None else None
        p = subprocess.run(cli_cmd(*args), capture_output=True, text=True, timeout=timeout,
                           env=cli_env(**(extra_env or {})), preexec_fn=pre, cwd=cwd,
                           errors="replace")
        return Result(p.returncode, p.stdout, p.stderr)

    return run


@pytest.fixture
def remote_server(tmp_path: Path) -> Iterator[RemoteServer]:
    """A python-can-remote server on 127.0.0.1 (a free port, a virtual bus private to this
    test), its output in ``tmp_path / "server.log"``; ended after the test. Skips where
    python-can-remote is not installed."""
    pytest.importorskip("can_remote", reason="python-can-remote is not installed")
    from helpers.remote_bus import remote_server as start

    with start(log=tmp_path / "server.log") as server:
        yield server


@pytest.fixture(scope="session")
def hil_scenario_file(tmp_path_factory: pytest.TempPathFactory) -> Callable[..., Path]:
    """``hil_scenario_file(name, duration)``: the HIL test scenario (helpers.scenarios)
    of that name and length, its sensors at the wire's resolution, written once."""
    made: dict[tuple[str, float], Path] = {}

    def make(name: str, duration: float) -> Path:
        key = (name, float(duration))
        if key not in made:
            made[key] = hil_scenario(tmp_path_factory.mktemp(name), name, duration)
        return made[key]

    return make
