"""The runs of a sweep: grid points × Monte Carlo samples, each a validated scenario.

Run ``index = g · samples + s`` is grid point g (the grid axes' values in row-major order,
the first axis slowest) with sample s. Sample s draws its random values from
``numpy.random.SeedSequence(seed, spawn_key=(s,))`` and its sensor-noise seed from the
same sequence, so every grid point — every design — meets the same draws (common random
numbers), and the row set depends on nothing but the spec: not on the worker count, the
executor or the order runs finish in.

A run's values become a scenario table and go through :func:`pendhil.scenario.parse_scenario`,
so a swept value gets exactly the checks a value in a scenario file gets (errors naming
the key). With ``design_model = "nominal"`` two scenarios come out per run: the
*designer's* (the base scenario with the ``[set]`` changes and the design-side values:
what gains and estimator are computed on) and the *world* (every value: what the FMU,
the sensors and the disturbances are).
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import json
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ..scenario import RunSpec, Scenario, ScenarioError, parse_scenario
from .spec import CHANNELS, STATE_NAMES, Distribution, SweepError, SweepSpec, is_design_side


@dataclass(frozen=True)
class Row:
    """One run of the sweep: its index, sample number, noise seed and swept values
    (``values``: (key, value) in the order of :attr:`SweepSpec.keys`)."""

    index: int
    sample: int
    seed: int
    values: tuple[tuple[str, Any], ...]

    def describe(self) -> str:
        """``key=value, …`` for messages."""
        return ", ".join(f"{k}={v!r}" for k, v in self.values)

    def values_json(self) -> str:
        """The values as JSON (floats round-trip exactly)."""
        return json.dumps(dict(self.values))


@dataclass(frozen=True)
class Resolved:
    """A run ready to build: the world's scenario, the designer's, the added delay."""

    row: Row
    world: Scenario
    designer: Scenario
    delay: int

    @property
    def design(self) -> str:
        """The design's label: ``ackermann`` for state-P, else the state-PI member."""
        return design_label(self.designer.runs[0])


def design_label(run: RunSpec) -> str:
    """``ackermann`` for a state-P controller, else the state-PI member (``explicit``
    for given gains)."""
    c = run.controller
    if c.type == "state-p":
        return "ackermann" if c.K is None else "explicit"
    return c.member if c.Kp is None else "explicit"


def _pole(p: complex) -> Any:
    return float(p.real) if p.imag == 0 else [float(p.real), float(p.imag)]


def _table(obj: Any) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in fields(obj):
        v = getattr(obj, f.name)
        if v is None or f.name == "wire":
            continue
        out[f.name] = [_pole(p) for p in v] if f.name == "poles" else (
            list(v) if isinstance(v, tuple) else v)
    return out


def base_table(spec: SweepSpec) -> dict[str, Any]:
    """The sweep's run as a one-run scenario table (every value explicit), before the
    ``[set]`` changes: parsing it gives the base run back."""
    sc, run = spec.scenario, spec.run
    sensors = _table(run.sensors)
    if run.sensors.wire:
        sensors = {"resolution": "wire", "seed": run.sensors.seed}
    return {"name": spec.name, "description": sc.description, "duration": sc.duration,
            "ts": sc.ts, "plant": run.plant.as_dict(), "initial": {"x0": list(run.x0)},
            "controller": _table(run.controller), "estimator": _table(run.estimator),
            "sensors": sensors,
            "disturbances": [_table(d) for d in run.disturbances],
            "runs": [{"label": run.label}]}


def _vector(d: dict[str, Any], table: str, key: str) -> list[Any]:
    v = d[table].get(key, [0.0, 0.0, 0.0])
    return list(v) if not isinstance(v, str) else [0.0, 0.0, 0.0]


def get_value(d: dict[str, Any], key: str) -> Any:
    """The value of a swept ``key`` in a scenario table (for relative distributions)."""
    parts = key.split(".")
    if key in ("ts", "duration"):
        return d[key]
    if len(parts) == 2 and parts[0] in ("plant", "controller", "estimator"):
        return d[parts[0]].get(parts[1])
    if parts[0] == "sensors" and len(parts) == 3:
        return _vector(d, "sensors", parts[1])[CHANNELS.index(parts[2])]
    if parts[:2] == ["initial", "x0"] and len(parts) == 3:
        return d["initial"]["x0"][STATE_NAMES.index(parts[2])]
    if parts[0] == "disturbances":
        return d["disturbances"][int(parts[1])].get(parts[2], 0.05)
    return None


def apply_value(d: dict[str, Any], key: str, v: Any) -> None:
    """Write swept value ``v`` of ``key`` into the scenario table ``d`` (in place);
    ``delay`` is not a scenario key and is skipped."""
    parts = key.split(".")
    if key == "delay":
        return
    if key == "design":
        c = {k: x for k, x in d["controller"].items() if k not in ("Kp", "KI", "K")}
        if v == "ackermann":
            if c.get("type", "state-pi") == "state-pi" and len(c.get("poles", ())) == 7:
                c["poles"] = c["poles"][:6]  # the plant's six; the 7th is the integrator's
            c["type"] = "state-p"
        else:
            c["type"], c["member"] = "state-pi", v
        d["controller"] = c
    elif key in ("ts", "duration"):
        d[key] = v
    elif len(parts) == 2 and parts[0] in ("plant", "controller", "estimator", "sensors",
                                          "initial"):
        d[parts[0]][parts[1]] = v
    elif parts[0] == "sensors":
        vec = _vector(d, "sensors", parts[1])
        vec[CHANNELS.index(parts[2])] = v
        d["sensors"][parts[1]] = vec
    elif parts[:2] == ["initial", "x0"]:
        x0 = list(d["initial"]["x0"])
        x0[STATE_NAMES.index(parts[2])] = v
        d["initial"]["x0"] = x0
    elif parts[0] == "disturbances":
        d["disturbances"][int(parts[1])][parts[2]] = v


def _with_fixed(spec: SweepSpec) -> dict[str, Any]:
    d = base_table(spec)
    for k, v in spec.fixed:
        apply_value(d, k, v)
    return d


def draw(dist: Distribution, rng: np.random.Generator, base: float) -> float:
    """One value of ``dist`` (relative ones scale ``base``)."""
    if dist.kind == "uniform":
        v = float(rng.uniform(dist.a, dist.b))
    elif dist.kind == "normal":
        v = float(rng.normal(dist.a, dist.b))
    else:
        v = float(math.exp(rng.uniform(math.log(dist.a), math.log(dist.b))))
    return v * base if dist.relative else v


def _bases(spec: SweepSpec) -> dict[str, Any]:
    """The base values of the random axes (what a relative distribution scales)."""
    d = _with_fixed(spec)
    bases = {a.key: get_value(d, a.key) for a in spec.random}
    for a in spec.random:
        if a.dist is not None and a.dist.relative and not isinstance(bases[a.key],
                                                                     (int, float)):
            raise SweepError(f"sweep {spec.name!r}: random.{a.key}: rel needs a numeric "
                             f"base value, the scenario has {bases[a.key]!r}")
    return bases


def _sample(spec: SweepSpec, bases: dict[str, Any],
            s: int) -> tuple[int, tuple[tuple[str, Any], ...]]:
    """Sample ``s``: its noise seed and its random values (see the module doc)."""
    ss = np.random.SeedSequence(spec.seed, spawn_key=(s,))
    seed = int(ss.generate_state(1)[0])
    rng = np.random.default_rng(ss)
    return seed, tuple((a.key, draw(a.dist, rng, float(bases[a.key])))
                       for a in spec.random if a.dist is not None)


def rows(spec: SweepSpec) -> list[Row]:
    """Every run of the sweep in index order (see the module doc)."""
    bases = _bases(spec)
    draws = [_sample(spec, bases, s) for s in range(spec.samples)]
    out = []
    points = list(itertools.product(*(a.values for a in spec.grid)))
    for g, point in enumerate(points):
        gv = tuple(zip((a.key for a in spec.grid), point, strict=True))
        for s, (seed, rv) in enumerate(draws):
            out.append(Row(g * spec.samples + s, s, seed, gv + rv))
    return out


def row_at(spec: SweepSpec, index: int) -> Row:
    """Run ``index`` alone, equal to ``rows(spec)[index]`` without building the others
    (for a dry run's probe and a replay, whatever the sweep's size)."""
    if not 0 <= index < spec.n_runs:
        raise SweepError(f"sweep {spec.name!r}: no run {index} (runs 0..{spec.n_runs - 1})")
    g, s = divmod(index, spec.samples)
    point = []
    for a in reversed(spec.grid):  # row-major: the last axis fastest
        g, i = divmod(g, len(a.values))
        point.append((a.key, a.values[i]))
    seed, rv = _sample(spec, _bases(spec), s)
    return Row(index, s, seed, tuple(reversed(point)) + rv)


#: per sweep spec (by identity; the entry holds the spec, so its id is not reused): the
#: table with the fixed values, the designer's parsed scenarios by design input, and the
#: rows :func:`check_rows` resolved, by run index
_PER_SPEC: dict[int, tuple[SweepSpec, dict[str, Any], dict[Any, Scenario],
                           dict[int, Resolved]]] = {}
_PER_SPEC_MAX = 8
_DESIGNERS_MAX = 256
#: :func:`check_rows` keeps the rows it resolved for sweeps of up to this many runs
#: (≈ 2.5 kB a row), of the last sweep it checked only: a process pool forked afterwards
#: inherits them, so its workers do not parse a row's scenario a second time
RESOLVED_MAX = 20_000


def _spec_cache(spec: SweepSpec) -> tuple[dict[str, Any], dict[Any, Scenario],
                                          dict[int, Resolved]]:
    hit = _PER_SPEC.get(id(spec))
    if hit is None or hit[0] is not spec:
        if len(_PER_SPEC) >= _PER_SPEC_MAX:
            _PER_SPEC.clear()
        hit = _PER_SPEC[id(spec)] = (spec, _with_fixed(spec), {}, {})
    return hit[1], hit[2], hit[3]


def _copy_table(v: Any) -> Any:
    """A copy of a scenario table (dicts and lists of scalars, as TOML gives them) whose
    every dict and list is its own; ``copy.deepcopy`` for anything else (a sixth of its
    cost on a scenario table)."""
    if isinstance(v, dict):
        return {k: _copy_table(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_copy_table(x) for x in v]
    if isinstance(v, (str, int, float, bool)) or v is None:
        return v
    return copy.deepcopy(v)


def _seeded(d: dict[str, Any]) -> bool:
    return "seed" in d["sensors"] or d["sensors"].get("resolution") != "wire"


def _parse_row(spec: SweepSpec, row: Row, table: dict[str, Any]) -> Scenario:
    """``table`` (a copy of the base with the row's values) named for the run and, where
    its sensors take one, given the row's noise seed, parsed; raises :class:`SweepError`
    naming the run."""
    if _seeded(table):
        table["sensors"]["seed"] = row.seed
    name = f"{spec.name}-run{row.index}"
    table["name"] = name
    try:
        return parse_scenario(table, name=name)
    except ScenarioError as exc:
        raise SweepError(f"sweep {spec.name!r} run {row.index} ({row.describe()}): "
                         f"{exc}") from None


def resolve(spec: SweepSpec, row: Row) -> Resolved:
    """The world's and the designer's scenario of ``row``, validated like scenario files;
    raises :class:`SweepError` naming the run and the key.

    The designer's scenario depends only on the row's design-side values (and the noise
    seed where its sensors take one): it is parsed once per distinct design input and
    given the row's name (a sweep of many samples of few designs parses it a few times,
    not once per run). A row :func:`check_rows` resolved in this process (or in the
    parent a pool worker was forked from) is not resolved again."""
    base, _, done = _spec_cache(spec)
    hit = done.get(row.index)
    if hit is not None and hit.row == row:
        return hit
    world = _copy_table(base)
    delay = 0
    for k, v in row.values:
        apply_value(world, k, v)
        if k == "delay":
            delay = int(v)
    w = _parse_row(spec, row, world)
    return Resolved(row, w, w if spec.design_model == "actual" else designer(spec, row),
                    delay)


def designer(spec: SweepSpec, row: Row) -> Scenario:
    """The designer's scenario of ``row`` when the sweep designs on the nominal model
    (``design_model = "nominal"``): the base with the row's design-side values, parsed
    once per distinct design input (see :func:`resolve`), with the row's name and noise
    seed (which only labels the designer's sensors: nothing is designed from it);
    raises :class:`SweepError`."""
    base, designers, _ = _spec_cache(spec)
    values = tuple((k, v) for k, v in row.values if is_design_side(k))
    name = f"{spec.name}-run{row.index}"
    cached = designers.get(values)
    if cached is None:
        d = _copy_table(base)
        for k, v in values:
            apply_value(d, k, v)
        cached = _parse_row(spec, row, d)
        if len(designers) >= _DESIGNERS_MAX:
            designers.clear()
        designers[values] = cached
    if cached.name == name:
        return cached
    runs = cached.runs
    if _seeded(base):
        runs = tuple(dataclasses.replace(r, sensors=dataclasses.replace(r.sensors,
                                                                        seed=row.seed))
                     for r in runs)
    return dataclasses.replace(cached, name=name, runs=runs)


def check_rows(spec: SweepSpec, all_rows: list[Row]) -> None:
    """Resolve every run before any runs: the first bad value raises :class:`SweepError`.
    The resolved rows are kept (up to :data:`RESOLVED_MAX` runs): see :func:`resolve`."""
    keep = len(all_rows) <= RESOLVED_MAX
    done = _spec_cache(spec)[2]
    for other in _PER_SPEC.values():  # one sweep's rows are kept at a time
        if other[0] is not spec:
            other[3].clear()
    for r in all_rows:
        res = resolve(spec, r)
        if keep:
            done[r.index] = res
