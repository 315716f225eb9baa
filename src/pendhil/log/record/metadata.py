"""The session's metadata records and attachments, as the writer stores them."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ... import __version__
from ...jsonout import dumps
from ..errors import RecorderError
from ..topics import RECORDED, SCHEMA_VERSION

_MEDIA = {".toml": "application/toml", ".json": "application/json", ".txt": "text/plain",
          ".dbc": "text/plain", ".yaml": "application/yaml", ".yml": "application/yaml",
          ".csv": "text/csv", ".png": "image/png"}
#: metadata record names the recorder writes itself
RESERVED_RECORDS = ("end",)


#: one git call for both (the commit in its "# branch.oid" header line, a changed file
#: in any other line): a session's start used to wait for two
_GIT_STATUS = ["git", "status", "--porcelain=v2", "--branch", "--untracked-files=no",
               "--", "."]
#: git queries started ahead (:func:`prefetch_git_revision`), by directory
_PENDING: dict[Path, subprocess.Popen[str]] = {}


def _package_dir(where: str | os.PathLike[str] | None) -> Path:
    return Path(where) if where is not None else Path(__file__).resolve().parents[2]


def installed(package_dir: Path) -> bool:
    """True when ``package_dir`` lies in an installed environment's ``site-packages`` (or
    Debian's ``dist-packages``): an installed pendhil has no git revision of its own —
    a virtual environment inside some project's checkout would otherwise be given that
    project's commit (and ``-dirty`` state) as pendhil's."""
    return any(part in ("site-packages", "dist-packages") for part in package_dir.parts)


def prefetch_git_revision(where: str | os.PathLike[str] | None = None) -> None:
    """Start the git query of :func:`git_revision` now, in a child process, so that a
    session created later takes its answer without waiting for it (a co-simulation
    prepares its run meanwhile: the query took 3–9 ms of wall time). Nothing for an
    installed package (:func:`installed`)."""
    here = _package_dir(where)
    if installed(here):
        return
    if here not in _PENDING:
        try:
            _PENDING[here] = subprocess.Popen(_GIT_STATUS, cwd=here, text=True,
                                              stdout=subprocess.PIPE,
                                              stderr=subprocess.DEVNULL)
        except OSError:
            pass


def git_revision(where: str | os.PathLike[str] | None = None) -> str:
    """The git revision of pendhil's source tree ("" when not a git checkout), with
    ``-dirty`` appended when files under the package directory (``where``, default the
    installed ``pendhil`` package) differ from that commit (``git status --porcelain``);
    the answer of a :func:`prefetch_git_revision` for it, if one was started; "" for an
    installed package (:func:`installed`: it is not a checkout, whatever encloses it)."""
    here = _package_dir(where)
    if installed(here):
        return ""
    prefetch_git_revision(here)
    proc = _PENDING.pop(here, None)
    if proc is None:  # git cannot be started
        return ""
    try:
        if proc.poll() is not None and proc.stdout is not None:  # done: read what it said
            out = proc.stdout.read()  # (communicate() took 0.2 ms more)
            proc.stdout.close()
        else:
            out, _ = proc.communicate(timeout=5.0)
    except subprocess.SubprocessError:
        proc.kill()
        proc.communicate()
        return ""
    if proc.returncode != 0:
        return ""
    lines = out.splitlines()
    rev = next((ln.split()[2] for ln in lines if ln.startswith("# branch.oid ")), "")
    if rev == "(initial)" or not rev:  # no commit yet
        return ""
    if any(not ln.startswith("#") for ln in lines if ln.strip()):
        rev += "-dirty"
    return rev


def _stringify(value: Any) -> str:
    return value if isinstance(value, str) else dumps(value, indent=None)


def check_metadata_keys(metadata: Mapping[str, Any]) -> None:
    """Raise :class:`RecorderError` for a key the recorder reserves (``end``)."""
    for key in metadata:
        if key in RESERVED_RECORDS:
            raise RecorderError(f"metadata key {key!r} is reserved for the end record")


def metadata_records(scenario: str, metadata: Mapping[str, Any], clock: str, start_ns: int,
                     writer: str) -> dict[str, dict[str, str]]:
    """The MCAP metadata records of a session: ``session`` (pendhil's version, git
    revision, scenario, clock, start, host, the caller's scalars) and one record per dict
    value of ``metadata``. Strings verbatim, everything else as JSON (full precision)."""
    check_metadata_keys(metadata)
    session: dict[str, str] = {}
    records: dict[str, dict[str, str]] = {}
    for key, value in metadata.items():
        if isinstance(value, Mapping):
            records[str(key)] = {str(k): _stringify(v) for k, v in value.items()}
        else:
            session[str(key)] = _stringify(value)
    session.update({
        "pendhil_version": __version__,
        "git_revision": git_revision(),
        "scenario": scenario,
        "clock": clock,
        "start_ns": str(start_ns),
        "start_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(start_ns / 1e9)),
        "host": platform.node(),
        "python": platform.python_version(),
        "topics": json.dumps({s.key: s.topic for s in RECORDED}),
        "schema_version": str(SCHEMA_VERSION),
        "writer": writer,
    })
    return {"session": session, **records}


def attachment_records(attachments: Mapping[str, bytes | str]
                       ) -> dict[str, tuple[str, bytes]]:
    """name → (media type from the suffix, bytes) of the files attached to a session."""
    return {name: (_MEDIA.get(Path(name).suffix.lower(), "application/octet-stream"),
                   data.encode() if isinstance(data, str) else bytes(data))
            for name, data in attachments.items()}
