"""pendhil.fmu: the documented resolution order of fmu_path(), build() from the sources,
and the `pendhil fmu` command."""

from __future__ import annotations

import json
import shutil
import zipfile

import pytest
from fmpy.validation import validate_fmu

from pendhil import fmu
from pendhil.cli import main
from pendhil.errors import PendhilError


@pytest.fixture
def no_override(monkeypatch, tmp_path):
    monkeypatch.delenv(fmu.ENV_VAR, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path


def test_env_var_overrides_and_must_exist(no_override, monkeypatch):
    other = no_override / "Other.fmu"
    other.write_bytes(b"not checked here")
    monkeypatch.setenv(fmu.ENV_VAR, str(other))
    assert fmu.locate() == (other.resolve(), "env")
    monkeypatch.setenv(fmu.ENV_VAR, str(no_override / "missing.fmu"))
    with pytest.raises(PendhilError, match="PENDHIL_FMU"):
        fmu.fmu_path()


def test_rebuilt_fmu_wins_over_the_installed_one(no_override):
    packaged = fmu.packaged_fmu()
    assert packaged is not None and packaged.is_file()  # pip install put it there
    assert fmu.locate(build_if_missing=False) == (packaged, "package")
    cached = fmu.cache_dir() / fmu.FMU_NAME
    cached.parent.mkdir(parents=True)
    shutil.copyfile(packaged, cached)  # without a build key: not trusted
    assert fmu.locate(build_if_missing=False) == (packaged, "package")
    src = fmu.source_dir()
    fmu._write_key(cached, fmu.source_key(src), "Release", src)  # as `fmu build` does
    assert fmu.locate() == (cached, "build")
    assert fmu.clean() == [cached]
    assert fmu.locate()[1] == "package"


def test_build_from_sources_gives_a_valid_fmu(no_override, capsys):
    assert main(["fmu", "build", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    built = fmu.cache_dir() / fmu.FMU_NAME
    assert doc["path"] == str(built) and doc["found_by"] == "build"
    assert validate_fmu(str(built)) == []
    names = zipfile.ZipFile(built).namelist()
    assert "modelDescription.xml" in names and "sources/model.c" in names
    assert any(n.startswith("binaries/") and n.endswith((".so", ".dll", ".dylib"))
               for n in names)
    assert main(["fmu", "path"]) == 0
    assert capsys.readouterr().out.strip() == str(built)


def test_build_reports_missing_sources(no_override):
    with pytest.raises(PendhilError, match="sources"):
        fmu.build(no_override / "out", source=no_override / "nowhere")
