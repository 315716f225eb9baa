"""Where ``pendhil export`` writes: the target path of ``--out`` and a write that either
lands whole or leaves nothing behind.

``--out`` names a file, or a directory for the default file name: an existing directory,
a path ending in a separator (``build/`` is created) or a new name without a suffix. An
existing file is replaced only with ``force`` (``--force``); an existing path that is not
a regular file (a device such as ``/dev/full``, a FIFO) is never written. The archive is
written to a temporary file beside the target and moved onto it when complete, so a full
or read-only disk leaves the old file (or none) and raises :class:`ExportError` naming
the path and the reason; the file gets the user's umask (not ``mkstemp``'s 0600).
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

from ..errors import PendhilError


class ExportError(PendhilError):
    """The requested export cannot be made (the message names the reason)."""


def output_path(out: str | os.PathLike[str], default_name: str, *, force: bool) -> Path:
    """The file that ``--out out`` names (see the module docstring); raises
    :class:`ExportError` if it exists and ``force`` is false, or is not a regular file."""
    raw = os.fspath(out)
    if not raw:
        raise ExportError("--out is empty: give a file or a directory")
    path = Path(raw).expanduser()
    as_dir = (raw.endswith(("/", os.sep)) or path.is_dir()
              or (not path.suffix and not os.path.lexists(path)))
    if as_dir:
        if path.exists() and not path.is_dir():
            raise ExportError(f"--out {raw}: exists and is not a directory")
        path = path / default_name
    if path.is_symlink() or path.exists():
        if not path.is_file() or path.is_symlink():
            raise ExportError(f"--out {path}: exists and is not a regular file; "
                              "nothing written")
        if not force:
            raise ExportError(f"{path} exists; use --force to overwrite it")
    return path


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_entry(z: zipfile.ZipFile, name: str, data: bytes | str) -> None:
    """Add ``data`` to the archive ``z`` as the entry ``name``, recorded as a regular file
    with the user's umask (0o666 & ~umask), like every file pendhil writes: zipfile's
    ``writestr(name, …)`` records 0600, which an unzip of the archive would keep."""
    info = zipfile.ZipInfo(name, date_time=time.localtime(time.time())[:6])
    info.compress_type = z.compression
    info.external_attr = (stat.S_IFREG | (0o666 & ~_umask())) << 16
    z.writestr(info, data)


@contextlib.contextmanager
def atomic_output(target: Path) -> Iterator[Path]:
    """A temporary file beside ``target`` to write; moved onto ``target`` when the block
    ends without an exception, removed otherwise. OSErrors (no space, read-only file
    system, no permission) become :class:`ExportError`."""
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part",
                                    dir=target.parent)
        os.close(fd)
    except OSError as exc:
        raise ExportError(f"cannot write {target}: {exc.strerror or exc}") from None
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, target)
    except OSError as exc:
        raise ExportError(f"cannot write {target}: {exc.strerror or exc}; "
                          "nothing written") from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()
