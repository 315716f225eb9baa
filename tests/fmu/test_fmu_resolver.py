"""pendhil.fmu.resolve: a cached or installed FMU is used only while its build key matches
the sources; an edit of a copy of the sources makes the resolver rebuild (or refuse with
``build_if_missing=False``) instead of loading the old FMU, for all four FMUs.

The check of the rebuilt FMU is independent of the key: every FMU carries the C sources
it was built from (``sources/`` in the archive), which must be the edited ones.
"""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import pytest

from pendhil import fmu

ALL = [(fmu.FMU_NAME, 2), (fmu.FMU_NAME, 3), (fmu.CONTROLLER_FMU_NAME, 2),
       (fmu.CONTROLLER_FMU_NAME, 3)]


@pytest.fixture
def sources(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """A copy of the FMU source tree as the resolver's sources, an empty cache, no
    overrides."""
    src = fmu.source_dir()
    assert src is not None, "the FMU sources (fmu/ or the installed copy) are needed"
    copy = tmp_path / "fmu"
    shutil.copytree(src, copy)
    monkeypatch.setattr(fmu, "source_dir", lambda: copy)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    for var in fmu.ENV_VARS.values():
        monkeypatch.delenv(var, raising=False)
    return copy


def _source_in(path: Path, member: str) -> bytes:
    with zipfile.ZipFile(path) as z:
        return z.read(f"sources/{member}")


@pytest.mark.slow
def test_an_edited_model_is_rebuilt_not_loaded_stale(sources: Path) -> None:
    first = {k: fmu.resolve(*k) for k in ALL}
    for path, how in first.values():
        assert how in ("built-now", "build", "package") and path.is_file()
    # the cache is now current: found without a build
    assert fmu.resolve(fmu.FMU_NAME, 2)[1] in ("build", "package")
    assert fmu.resolve(fmu.FMU_NAME, 3)[1] in ("build", "package")

    model = sources / "PneumaticPendulum" / "model.c"
    edited = model.read_bytes() + b"\n/* edited after the build (test_fmu_resolver) */\n"
    model.write_bytes(edited)
    for name, v in ALL:  # every FMU of the build is now stale: refused without building
        with pytest.raises(fmu.FmuError, match="other sources|not built"):
            fmu.resolve(name, v, build_if_missing=False)

    path, how = fmu.resolve(fmu.FMU_NAME, 2)
    assert how == "built-now" and path == fmu.cache_dir() / fmu.FMU_NAME
    assert _source_in(path, "model.c") == edited
    path3, how3 = fmu.resolve(fmu.FMU_NAME, 3)  # rebuilt by the same build
    assert how3 == "build" and _source_in(path3, "model.c") == edited
    assert fmu.recorded_key(path) == (fmu.source_key(sources), "Release")


@pytest.mark.slow
def test_an_edited_shared_glue_file_rebuilds_the_controller(sources: Path) -> None:
    fmu.build()
    assert fmu.resolve(fmu.CONTROLLER_FMU_NAME, 2)[1] == "build"
    glue = sources / "src" / "fmi2.c"
    edited = glue.read_bytes() + b"\n/* edited glue */\n"
    glue.write_bytes(edited)
    path, how = fmu.resolve(fmu.CONTROLLER_FMU_NAME, 2)
    assert how == "built-now" and _source_in(path, "fmi2.c") == edited


def test_a_new_file_in_a_model_folder_changes_the_key(sources: Path) -> None:
    """Not a list of today's files: any file added to the tree moves the key, build
    folders and binaries do not."""
    key = fmu.source_key(sources)
    (sources / "build").mkdir()
    (sources / "build" / "CMakeCache.txt").write_text("x")
    (sources / "PneumaticPendulum" / "old.fmu").write_bytes(b"zip")
    assert fmu.source_key(sources) == key
    (sources / "PneumaticPendulum" / "valve.c").write_text("/* new */\n")
    assert fmu.source_key(sources) != key
    assert fmu.source_key(sources, "Debug") != fmu.source_key(sources, "Release")


def test_a_cached_fmu_without_key_is_not_trusted(sources: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fmu, "packaged_fmu", lambda name=fmu.FMU_NAME: None)  # cache only
    cached = fmu.cache_dir() / fmu.FMU_NAME
    cached.parent.mkdir(parents=True)
    cached.write_bytes(b"an FMU from before build keys")
    assert fmu.recorded_key(cached) is None
    with pytest.raises(fmu.FmuError, match="other sources"):
        fmu.resolve(fmu.FMU_NAME, 2, build_if_missing=False)


@pytest.mark.parametrize(("name", "version"), ALL)
def test_each_fmu_has_its_override(sources: Path, monkeypatch: pytest.MonkeyPatch,
                                   tmp_path: Path, name: str, version: int) -> None:
    var = fmu.ENV_VARS[(name, version)]
    other = tmp_path / "Other.fmu"
    other.write_bytes(b"used as given")
    monkeypatch.setenv(var, str(other))
    assert fmu.resolve(name, version) == (other.resolve(), "env")
    monkeypatch.setenv(var, str(tmp_path / "missing.fmu"))
    with pytest.raises(fmu.FmuError, match=var):
        fmu.resolve(name, version)


def test_without_sources_the_fmu_is_used_with_a_warning(sources: Path,
                                                         monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    cached = fmu.cache_dir() / fmu.FMU_NAME
    cached.parent.mkdir(parents=True)
    cached.write_bytes(b"cannot be checked")
    monkeypatch.setattr(fmu, "source_dir", lambda: None)
    monkeypatch.setattr(fmu, "packaged_fmu", lambda name=fmu.FMU_NAME: None)
    with pytest.warns(fmu.StaleFmuWarning, match="cannot be checked"):
        assert fmu.resolve(fmu.FMU_NAME, 2) == (cached, "build")
    with pytest.raises(fmu.FmuError, match="sources are not available"):
        fmu.resolve(fmu.FMU_NAME, 3)


def test_unknown_fmu_is_a_named_error() -> None:
    with pytest.raises(fmu.FmuError, match="no FMI 3 FMU 'Other.fmu'"):
        fmu.resolve("Other.fmu", 3)
