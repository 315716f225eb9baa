"""Sweep specs: a base scenario and the axes a robustness study varies, as TOML.

A sweep file (the shipped ones are in ``sweeps/*.toml`` next to this module)::

    name = "robustness"            # optional, default: the file stem
    description = "…"
    scenario = "default"           # a shipped scenario name or a .toml path (relative to
                                   # this file); run = "label" picks one of its [[runs]]
    seed = 2026                    # the one seed every run's draws and noise derive from
    samples = 100                  # Monte Carlo draws per grid point (default 1)
    design_model = "nominal"       # gains and estimator designed on the scenario as given
                                   # (+ the design-side axes), the plant varied under them;
                                   # "actual": designed on each run's varied plant
    [set]                          # fixed changes of every run, same keys as the axes
    "sensors.resolution" = [1e-5, 1.6e-4, 5e-3]
    [grid]                         # every combination of these values
    design = ["paper", "integrate:0", "ackermann"]
    delay = [0, 1]                 # whole controller periods between u and the valve
    [random]                       # drawn per sample (the same draws for every grid point)
    "plant.m_s" = { dist = "uniform", rel = 0.2 }        # base × U(0.8, 1.2)
    "sensors.noise.theta" = { dist = "log-uniform", low = 1e-5, high = 1e-3 }
    "initial.x0.theta" = { dist = "normal", mean = 0.01, std = 0.003 }
    [summary]
    axes = ["plant.m_s", "plant.b"]  # the heat map's two axes (random ones are binned)
    bins = 5
    metrics = ["max_abs_theta", "settling_time"]

Keys: ``design`` (``paper``, ``min-norm``, ``integrate:N``: state-PI members; ``ackermann``:
state-P at the first six poles), ``delay``, ``ts``, ``duration``, ``plant.<any
PendulumParams field>`` (also ``plant.actuator`` = ``"paper"`` | ``"pneumatic"`` and the
pneumatic actuator's ``plant.V_dead``, ``plant.C_valve``, …), ``controller.<key>``,
``estimator.<key>``, ``sensors.noise`` / ``sensors.resolution`` (or one channel: ``.x``,
``.theta``, ``.F``), ``initial.x0`` (or one state: ``.x``, ``.x_dot``, ``.theta``,
``.theta_dot``, ``.F``, ``.F_dot``), ``disturbances.<i>.<t|duration|amplitude|kind>``.
``design``, ``controller.*``, ``estimator.*`` and ``ts`` are the designer's choices; every
other key is the world the design meets. Everything is checked before anything runs; errors
name the key (:class:`SweepError`).
"""

from __future__ import annotations

import hashlib
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, fields
from importlib import resources
from pathlib import Path
from typing import Any, Literal, cast

from ..errors import PendhilError
from ..plant import TEXT_PARAMETERS, PendulumParams
from ..scenario import RunSpec, Scenario, ScenarioError, load_scenario, parse_scenario
from ..scenario.spec import ControllerSpec, EstimatorSpec
from .columns import TIMING_COLUMNS, metric_keys

DistKind = Literal["uniform", "normal", "log-uniform"]
DIST_KINDS: tuple[str, ...] = ("uniform", "normal", "log-uniform")
CHANNELS = ("x", "theta", "F")
STATE_NAMES = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot")
DESIGN_SIDE = ("design", "ts")  # plus every controller.* and estimator.* key
_TOP = ("name", "description", "scenario", "run", "seed", "samples", "design_model",
        "set", "grid", "random", "summary")
_DIST_KEYS = {"uniform": ("low", "high"), "normal": ("mean", "std"),
              "log-uniform": ("low", "high")}


class SweepError(PendhilError):
    """A sweep spec (or a results file) that cannot be run; the message names the key."""


@dataclass(frozen=True)
class Distribution:
    """A Monte Carlo axis: ``uniform`` on [a, b], ``normal`` (mean a, std b) or
    ``log-uniform`` on [a, b] (a > 0). ``relative``: a and b are factors of the base
    value (``rel = r`` is uniform [1 − r, 1 + r] or normal (1, r))."""

    kind: DistKind
    a: float
    b: float
    relative: bool = False


@dataclass(frozen=True)
class Axis:
    """One swept key: grid ``values`` or a ``dist`` drawn per sample."""

    key: str
    values: tuple[Any, ...] = ()
    dist: Distribution | None = None


@dataclass(frozen=True)
class SummarySpec:
    """What the summary figure shows: the heat map's axes, bins of a random axis, the
    metrics whose distributions are drawn."""

    axes: tuple[str, ...] = ()
    bins: int = 5
    metrics: tuple[str, ...] = ("max_abs_theta", "max_abs_x", "settling_time")


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: the base scenario (one run), fixed changes, grid and random axes."""

    name: str
    description: str
    scenario: Scenario
    run: RunSpec
    seed: int
    samples: int
    design_model: Literal["nominal", "actual"]
    fixed: tuple[tuple[str, Any], ...]
    grid: tuple[Axis, ...]
    random: tuple[Axis, ...]
    summary: SummarySpec
    source: str = ""

    @property
    def n_runs(self) -> int:
        """Grid points × samples."""
        return math.prod(len(a.values) for a in self.grid) * self.samples

    @property
    def keys(self) -> tuple[str, ...]:
        """Every swept key: grid axes first, then random ones (the table's columns)."""
        return tuple(a.key for a in self.grid + self.random)

    def digest(self) -> str:
        """A hash of the spec and its scenario's text: a results file belongs to it."""
        h = hashlib.sha256(self.source.encode())
        h.update(b"\0" + self.scenario.source.encode() + b"\0" + self.run.label.encode())
        return h.hexdigest()[:16]


def _fail(where: str, key: str, msg: str) -> SweepError:
    return SweepError(f"sweep {where}: {key}: {msg}")


def is_design_side(key: str) -> bool:
    """Whether ``key`` is the designer's choice (also changes the model designed on)."""
    return key in DESIGN_SIDE or key.startswith(("controller.", "estimator."))


def check_key(where: str, key: str, n_dist: int) -> str:
    """The kind of value ``key`` takes (``number``, ``int``, ``str``, ``any``); raises
    :class:`SweepError` for an unknown key."""
    parts = key.split(".")
    head = parts[0]
    plant = {f.name for f in fields(PendulumParams)}
    if key == "design":
        return "str"
    if key == "delay":
        return "int"
    if key in ("ts", "duration"):
        return "number"
    if head == "plant" and len(parts) == 2 and parts[1] in plant:
        return "str" if parts[1] in TEXT_PARAMETERS else "number"
    if head in ("controller", "estimator") and len(parts) == 2:
        cls = ControllerSpec if head == "controller" else EstimatorSpec
        if parts[1] in {f.name for f in fields(cls)}:
            return "any"
    if key in ("sensors.noise", "sensors.resolution", "initial.x0"):
        return "any"
    if head == "sensors" and len(parts) == 3 and parts[1] in ("noise", "resolution") \
            and parts[2] in CHANNELS:
        return "number"
    if key.startswith("initial.x0.") and len(parts) == 3 and parts[2] in STATE_NAMES:
        return "number"
    if head == "disturbances" and len(parts) == 3 and parts[1].isdigit() \
            and parts[2] in ("t", "duration", "amplitude", "kind"):
        if int(parts[1]) >= n_dist:
            raise _fail(where, key, f"the scenario has {n_dist} disturbance(s)")
        return "str" if parts[2] == "kind" else "number"
    raise _fail(where, key, "not a sweepable key (design, delay, ts, duration, plant.*, "
                "controller.*, estimator.*, sensors.noise[.ch], sensors.resolution[.ch], "
                "initial.x0[.state], disturbances.<i>.<field>)")


def _value(where: str, key: str, kind: str, v: Any) -> Any:
    if kind == "number" and (isinstance(v, bool) or not isinstance(v, (int, float))):
        raise _fail(where, key, f"must be a number, got {v!r}")
    if kind == "int" and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
        raise _fail(where, key, f"must be a whole number of cycles >= 0, got {v!r}")
    if kind == "str" and not isinstance(v, str):
        raise _fail(where, key, f"must be a string, got {v!r}")
    if key.split(".", 1)[-1] == "design" and not (v in ("paper", "min-norm", "ackermann")
                                or (v.startswith("integrate:") and v[10:].isdigit())):
        raise _fail(where, key, f"must be paper, min-norm, integrate:N or ackermann, got {v!r}")
    return float(v) if kind == "number" else v


def _dist(where: str, key: str, t: Any) -> Distribution:
    if not isinstance(t, Mapping):
        raise _fail(where, f"random.{key}", "must be a table { dist = …, … }")
    kind = t.get("dist")
    if kind not in DIST_KINDS:
        raise _fail(where, f"random.{key}.dist", f"must be one of {DIST_KINDS}, got {kind!r}")
    want = _DIST_KEYS[kind]
    allowed = {"dist", "rel", *want}
    for k in t:
        if k not in allowed:
            raise _fail(where, f"random.{key}.{k}", f"unknown (a {kind} takes "
                        f"{' and '.join(want)}" + (", or rel)" if kind != "log-uniform" else ")"))
    nums = {k: v for k, v in t.items() if k != "dist"}
    for k, v in nums.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _fail(where, f"random.{key}.{k}", f"must be a finite number, got {v!r}")
    if "rel" in nums:
        if set(nums) != {"rel"} or kind == "log-uniform":
            raise _fail(where, f"random.{key}.rel", "rel stands alone (uniform or normal)")
        r = float(nums["rel"])
        if not 0 < r < 1:
            raise _fail(where, f"random.{key}.rel", f"must be in (0, 1), got {r}")
        return (Distribution("uniform", 1 - r, 1 + r, True) if kind == "uniform"
                else Distribution("normal", 1.0, r, True))
    for k in want:
        if k not in nums:
            raise _fail(where, f"random.{key}.{k}", "missing")
    a, b = float(nums[want[0]]), float(nums[want[1]])
    if kind == "normal" and b < 0:
        raise _fail(where, f"random.{key}.std", f"must be >= 0, got {b}")
    if kind != "normal" and not a < b:
        raise _fail(where, f"random.{key}.high", f"must exceed low = {a}, got {b}")
    if kind == "log-uniform" and a <= 0:
        raise _fail(where, f"random.{key}.low", f"must be > 0, got {a}")
    return Distribution(cast(DistKind, kind), a, b, False)


def _summary(where: str, t: Any, keys: tuple[str, ...]) -> SummarySpec:
    if not isinstance(t, Mapping):
        raise _fail(where, "summary", "must be a table")
    for k in t:
        if k not in ("axes", "bins", "metrics"):
            raise _fail(where, f"summary.{k}", "unknown key (axes, bins, metrics)")
    axes = t.get("axes", [k for k in keys if k != "design"][:2])
    if not isinstance(axes, list) or len(axes) > 2 or any(a not in keys for a in axes):
        raise _fail(where, "summary.axes", f"must name up to two swept keys of {list(keys)}, "
                    f"got {axes!r}")
    if "design" in axes:
        raise _fail(where, "summary.axes", "design has a heat map of its own per value")
    bins = t.get("bins", 5)
    if isinstance(bins, bool) or not isinstance(bins, int) or not 1 <= bins <= 50:
        raise _fail(where, "summary.bins", f"must be an integer in 1..50, got {bins!r}")
    metrics = t.get("metrics", list(SummarySpec.metrics))
    if not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics):
        raise _fail(where, "summary.metrics", f"must be a list of metric names, got {metrics!r}")
    known = metric_keys() + TIMING_COLUMNS
    unknown = [m for m in metrics if m not in known]
    if unknown:
        raise _fail(where, "summary.metrics", f"unknown metric(s) {', '.join(unknown)} "
                    f"(known: {', '.join(known)})")
    return SummarySpec(tuple(axes), bins, tuple(metrics))


def _base(where: str, data: Mapping[str, Any], base_dir: Path | None,
          scenario_source: str | None) -> tuple[Scenario, RunSpec]:
    ref = data.get("scenario", "default")
    if not isinstance(ref, str) or not ref:
        raise _fail(where, "scenario", f"must be a scenario name or path, got {ref!r}")
    try:
        if scenario_source is not None:  # a results file's own copy of the scenario
            sc = parse_scenario(tomllib.loads(scenario_source), name=Path(ref).stem,
                                source=scenario_source)
        else:
            p = Path(ref)
            if base_dir is not None and not p.is_absolute() and ref.endswith(".toml"):
                p = base_dir / p
            sc = load_scenario(p if ref.endswith(".toml") else ref)
    except ScenarioError as exc:
        raise _fail(where, "scenario", str(exc)) from None
    label = data.get("run")
    if label is None:
        return sc, sc.runs[0]
    for r in sc.runs:
        if r.label == label:
            return sc, r
    raise _fail(where, "run", f"scenario {sc.name!r} has no run {label!r} "
                f"(runs: {', '.join(r.label for r in sc.runs)})")


def _int(where: str, key: str, v: Any, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise _fail(where, key, f"must be an integer >= {low}, got {v!r}")
    return v


def parse_sweep(data: Mapping[str, Any], *, name: str, source: str = "",
                base_dir: Path | None = None,
                scenario_source: str | None = None) -> SweepSpec:
    """A validated :class:`SweepSpec` from the parsed TOML table (keys checked, axes
    typed, the base scenario loaded). Every run's values are checked by
    :func:`pendhil.sweep.sampling.check_rows` before a run starts."""
    where = repr(name)
    for k in data:
        if k not in _TOP:
            raise _fail(where, k, f"unknown key (allowed: {', '.join(_TOP)})")
    nm = data.get("name", name)
    if not isinstance(nm, str) or not nm:
        raise _fail(where, "name", f"must be a non-empty string, got {nm!r}")
    where = repr(nm)
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _fail(where, "description", f"must be a string, got {desc!r}")
    scenario, run = _base(where, data, base_dir, scenario_source)
    n_dist = len(run.disturbances)
    seed = _int(where, "seed", data.get("seed", 0), 0)
    samples = _int(where, "samples", data.get("samples", 1), 1)
    model = data.get("design_model", "nominal")
    if model != "nominal" and model != "actual":
        raise _fail(where, "design_model", f"must be 'nominal' or 'actual', got {model!r}")
    tabs = {}
    for t in ("set", "grid", "random"):
        tabs[t] = data.get(t, {})
        if not isinstance(tabs[t], Mapping):
            raise _fail(where, t, "must be a table")
    for t in ("grid", "random"):
        both = [k for k in tabs[t] if k in tabs["set"]]
        if both:
            raise _fail(where, f"{t}.{both[0]}", f"is also set in [set] (a key is either "
                        f"fixed or swept): {', '.join(both)}")
    fixed = tuple((k, _value(where, f"set.{k}", check_key(where, k, n_dist), v))
                  for k, v in tabs["set"].items())
    grid = []
    for k, vs in tabs["grid"].items():
        kind = check_key(where, k, n_dist)
        if not isinstance(vs, list) or not vs:
            raise _fail(where, f"grid.{k}", "must be a non-empty array of values")
        grid.append(Axis(k, tuple(_value(where, f"grid.{k}", kind, v) for v in vs)))
    rand = []
    for k, t in tabs["random"].items():
        if k in tabs["grid"]:
            raise _fail(where, f"random.{k}", "is also a grid axis")
        if check_key(where, k, n_dist) != "number":
            raise _fail(where, f"random.{k}", "only numeric keys can be drawn")
        rand.append(Axis(k, dist=_dist(where, k, t)))
    keys = tuple(a.key for a in grid + rand)
    return SweepSpec(name=nm, description=desc, scenario=scenario, run=run, seed=seed,
                     samples=samples, design_model=model, fixed=fixed, grid=tuple(grid),
                     random=tuple(rand), summary=_summary(where, data.get("summary", {}),
                                                          keys), source=source)


def shipped_sweeps() -> list[str]:
    """Names of the sweep specs shipped with the package (sorted)."""
    folder = resources.files(__package__).joinpath("sweeps")
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def load_sweep(ref: str | Path) -> SweepSpec:
    """The sweep spec at path ``ref`` (an existing file or a name ending in .toml) or the
    shipped one of that name. Raises :class:`SweepError` naming the problem."""
    ref = str(ref)
    path = Path(ref)
    if path.is_file() or ref.endswith(".toml"):
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise SweepError(f"cannot read sweep file {path}: {exc}") from None
        stem, base_dir = path.stem, path.parent
    else:
        names = shipped_sweeps()
        if ref not in names:
            raise SweepError(f"unknown sweep {ref!r} (shipped: {', '.join(names)}; or give "
                             "a path to a .toml file)")
        text = resources.files(__package__).joinpath("sweeps", f"{ref}.toml").read_text(
            encoding="utf-8")
        stem, base_dir = ref, None
    return sweep_from_text(text, name=stem, base_dir=base_dir)


def sweep_from_text(text: str, *, name: str, base_dir: Path | None = None,
                    scenario_source: str | None = None) -> SweepSpec:
    """:func:`parse_sweep` of TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"sweep {name!r} is not valid TOML: {exc}") from None
    return parse_sweep(data, name=name, source=text, base_dir=base_dir,
                       scenario_source=scenario_source)
