"""Finding and reading scenario files: the shipped ones (``scenarios/*.toml`` in this
package) by name, any other by path."""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from .checks import ScenarioError
from .runspec import Scenario
from .spec import parse_scenario

#: The scenario ``pendhil sim`` runs without ``--scenario``.
DEFAULT_SCENARIO = "default"


def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package (sorted)."""
    folder = resources.files(__package__).joinpath("scenarios")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_scenario(name_or_path: str | Path | None = None) -> Scenario:
    """The scenario named ``name_or_path`` (shipped) or read from that TOML file.

    A value that names an existing file, or ends in ``.toml``, is a path; otherwise it is
    the name of a shipped scenario (:func:`shipped_scenarios`). ``None`` gives
    :data:`DEFAULT_SCENARIO`. Raises :class:`ScenarioError` naming the problem.
    """
    ref = DEFAULT_SCENARIO if name_or_path is None else str(name_or_path)
    path = Path(ref)
    if path.is_file() or ref.endswith(".toml"):
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {path}")
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"cannot read scenario file {path}: {exc}") from None
        stem, src_path = path.stem, path
    else:
        names = shipped_scenarios()
        if ref not in names:
            raise ScenarioError(f"unknown scenario {ref!r} (shipped: {', '.join(names)}; "
                                "or give a path to a .toml file)")
        res = resources.files(__package__).joinpath("scenarios", f"{ref}.toml")
        text = res.read_text(encoding="utf-8")
        stem, src_path = ref, None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        where = f"{stem!r}" + (f" ({src_path})" if src_path is not None else "")
        raise ScenarioError(f"scenario {where} is not valid TOML: {exc}") from None
    return parse_scenario(data, name=stem, source=text, path=src_path)
