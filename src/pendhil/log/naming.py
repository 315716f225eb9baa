"""Session file names: ``YYYYmmdd-HHMMSS-<scenario>[-n].mcap``, never overwriting a file.

Session files are created with mode 0o666 less the user's umask (0644 under umask 022,
0664 under 002), like any file a command writes."""

from __future__ import annotations

import os
import time
from pathlib import Path

from ..names import numbered, slug


def safe_scenario(scenario: str) -> str:
    """``scenario`` as a file-name part (:func:`pendhil.names.slug`: runs of other
    characters than ``[A-Za-z0-9_.-]`` become ``_``, at most 80 characters, ``session`` if
    nothing is left)."""
    return slug(scenario, "session")


def reserve_path(out_dir: Path, scenario: str, when: float | None = None) -> Path:
    """Create (exclusively) and return a fresh ``…/YYYYmmdd-HHMMSS-<scenario>[-n].mcap.part``.

    Neither the ``.part`` nor the final ``.mcap`` of the chosen name exists yet. Raises
    ``OSError`` when the directory cannot take a file.
    """
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    stem = f"{stamp}-{safe_scenario(scenario)}"
    for name in numbered(stem):
        final = out_dir / f"{name}.mcap"
        part = out_dir / f"{name}.mcap.part"
        if not final.exists():
            try:
                fd = os.open(part, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
            except FileExistsError:
                pass
            else:
                os.close(fd)
                return part
    raise AssertionError("unreachable")  # numbered() never ends


def place_unique(src: Path, dest: Path) -> Path:
    """Move file ``src`` to ``dest``, or ``<stem>-n.mcap`` if taken; never overwrites."""
    stem = dest.name[: -len(".mcap")] if dest.name.endswith(".mcap") else dest.name
    n = 0
    while True:
        target = dest if n == 0 else dest.with_name(f"{stem}-{n}.mcap")
        try:
            os.link(src, target)  # fails if target exists: no overwrite, no race
        except FileExistsError:
            n += 1
            continue
        except OSError:  # filesystem without hard links
            if target.exists():
                n += 1
                continue
            os.rename(src, target)
            return target
        os.unlink(src)
        return target


def finalize_name(part: Path) -> Path:
    """Move ``NAME.mcap.part`` to ``NAME.mcap`` (``NAME-n.mcap`` if taken)."""
    base = part.name[: -len(".part")] if part.name.endswith(".part") else part.name + ".mcap"
    return place_unique(part, part.with_name(base))


def os_error_text(exc: OSError) -> str:
    """``[Errno 28] No space left on device (ENOSPC)``: the errno, its text and its name."""
    import errno

    if exc.errno is None:
        return str(exc)
    name = errno.errorcode.get(exc.errno, "")
    return f"[Errno {exc.errno}] {exc.strerror or os.strerror(exc.errno)}" + (
        f" ({name})" if name else "")
