"""Before/after comparison of whole runs: the CLI's JSON must not change under a refactor,
on any CPU and BLAS kernel.

Each case runs one ``pendhil sim``/``pendhil hil --lockstep`` command in-process and compares
its JSON document with ``tests/golden/<case>.json`` — every key, every float exactly. The
few results that come out of LAPACK/BLAS (design gains, Ackermann's K, the estimators'
matrices) differ between CPU kernels in their last bits, and the wire quantiser turns one
flipped bit into a ~1 % change of a run's metrics. So they are **pinned**: during the run
each of them is replaced by the value recorded in ``tests/golden/pins/<case>.json``, which
makes the run itself reproducible (the rest is IEEE double arithmetic of our own, exact),
and the freshly computed value is compared with the recorded one within a stated relative
tolerance (:data:`RTOL`). What is exact and what is not, and why: tests/golden/README.md.

Regenerate deliberately (a change of behaviour, say which one in the commit)::

    python tests/test_golden_runs.py --regenerate [--dry-run] [--repin] [CASE ...]

It keeps every pinned value whose inputs are unchanged and whose fresh value is within
tolerance (so another machine moves nothing), re-records the others, reruns the cases and
prints which numbers moved (``--dry-run``: print only, write nothing). ``--repin`` takes
every pinned value fresh: for a deliberate change of a design's numerics smaller than
its tolerance (which the comparison cannot tell from another machine's rounding).
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
import math
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import pendhil.scenario.build as scenario_build
from pendhil.cli import main
from pendhil.control.estimator import Estimator

GOLDEN = Path(__file__).resolve().parent / "golden"
PINS = GOLDEN / "pins"

SIM_SCENARIOS = ["default", "friction", "measured-output", "paper-fig6", "paper-fig7",
                 "paper-fig8", "saturation", "pneumatic", "pneumatic-paper-gains"]
CASES: dict[str, list[str]] = {
    **{f"sim-{s}": ["sim", "--scenario", s, "--json", "--no-log", "--no-plot"]
       for s in SIM_SCENARIOS},
    **{f"hil-{s}": ["hil", "--lockstep", "--json", "--no-log", "--scenario", s]
       for s in ("default", "measured-output", "friction", "pneumatic")},
    "hil-default-faults": ["hil", "--lockstep", "--json", "--no-log", "--fault",
                           "drop:encoder@2-4,p=0.3", "delay:pressure@1,d=0.0025",
                           "--seed", "3"],
}

#: the pneumatic actuator's paper form (K_0, Omega_0, zeta, T_D), a least-squares fit of
#: its linearised frequency response (LAPACK inside scipy's least_squares and the
#: complex solves): measured 7.3e-8 relative over the Haswell, Sandybridge, SkylakeX and
#: Prescott kernels (the fit's optimum is flat), a margin of 140 like the others
PNEUMATIC_RTOL = 1e-5
#: the fields of the fitted plant that the design and the run's JSON read
PNEUMATIC_FIELDS = ("K_0", "Omega_0", "zeta", "T_D")

#: Relative tolerance of each pinned kind, norm-wise: ‖fresh − recorded‖∞ ≤ RTOL·‖recorded‖∞
#: per quantity (an eigenvalue set: each recorded value to its nearest fresh one, relative
#: to the largest |value|). The largest spread measured over OpenBLAS's Haswell,
#: Sandybridge and SkylakeX kernels and numpy without its AVX2/AVX-512 loops
#: (tests/golden/README.md): gains 2.0e-12, Ackermann's K 1.1e-12, the Kalman gain 7.1e-9
#: (the Riccati solution), the Luenberger gain 5.2e-9 (place_poles iterates); the
#: tolerances leave a margin of 50 to 140 over it for other LAPACKs (MKL, Apple, ARM).
RTOL: dict[str, float] = {"statepi": 1e-10, "ackermann": 1e-10, "kalman": 1e-6,
                          "luenberger": 1e-6, "pneumatic": PNEUMATIC_RTOL}
#: the achieved pole sets of a design: repeated poles split like √ε, so they move by
#: ~√(ε·κ) between kernels (measured 8.7e-6 relative to the largest |pole|), far more
#: than its gains
RTOL_POLES = 1e-4
#: estimator quantities with a tolerance of their own (the others: RTOL of the kind).
#: Q, R and C are our own element-wise arithmetic: exact. Ad, Bd (expm) measured
#: 1.1e-24, C⁺ (SVD of a selection matrix) 0, Γ = (I − MC)Bd 3.3e-11 (it inherits the
#: spread of the gain M: 4.0e-14 before the force row became [0 0 0 0 1 T_D], the acting
#: force), the error poles 4.4e-10 (eigenvalues of the non-normal Φ).
RTOL_QUANTITY: dict[str, float] = {
    "Q": 0.0, "R": 0.0, "C": 0.0, "Ad": 1e-13, "_adr": 1e-13, "Bd": 1e-13, "_bd": 1e-13,
    "_cpinv": 1e-13, "_gam": 1e-8, "error_poles": 1e-7}
#: the fields of a StatePIResult that the run and its JSON read (the others stay fresh)
STATEPI_FIELDS = ("Kp", "KI", "poles_achieved", "z_poles_achieved", "p_only_stable")


# ---- JSON encoding of the pinned values (exact: floats round-trip through repr) -------
def encode(v: Any) -> Any:
    """A JSON value that :func:`decode` turns back into ``v`` bit for bit."""
    if isinstance(v, np.ndarray):
        flat = v.ravel().tolist()
        if np.iscomplexobj(v):
            flat = [[z.real, z.imag] for z in flat]
        return {"ndarray": v.dtype.str, "shape": list(v.shape), "data": flat}
    if isinstance(v, tuple):
        return {"tuple": [encode(x) for x in v]}
    if isinstance(v, list):
        return [encode(x) for x in v]
    if isinstance(v, complex | np.complexfloating):
        return {"complex": [float(v.real), float(v.imag)]}
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.floating):
        return float(v)
    if isinstance(v, np.integer):
        return int(v)
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {"dataclass": type(v).__name__,
                "fields": {f.name: encode(getattr(v, f.name)) for f in dataclasses.fields(v)}}
    if v is None or isinstance(v, bool | int | float | str):
        return v
    raise TypeError(f"cannot pin a {type(v).__name__}")


def decode(v: Any) -> Any:
    if isinstance(v, list):
        return [decode(x) for x in v]
    if isinstance(v, dict):
        if "ndarray" in v:
            dt = np.dtype(v["ndarray"])
            data = [complex(*z) for z in v["data"]] if dt.kind == "c" else v["data"]
            return np.array(data, dtype=dt).reshape(v["shape"])
        if "tuple" in v:
            return tuple(decode(x) for x in v["tuple"])
        if "complex" in v:
            return complex(*v["complex"])
        raise ValueError(f"cannot decode {sorted(v)}")
    return v


def _floats(v: Any) -> np.ndarray | None:
    """The numbers of a pinned value as one array (None for bools, strings, None)."""
    if isinstance(v, bool) or v is None or isinstance(v, str):
        return None
    try:
        a = np.asarray(v)
    except ValueError:  # ragged tuples
        a = np.asarray([x for row in v for x in (row if isinstance(row, tuple) else (row,))])
    return a if a.dtype.kind in "fc" else None


def deviation(recorded: Any, fresh: Any) -> float:
    """Norm-wise relative deviation of ``fresh`` from ``recorded`` (inf: shape or kind
    differs; 0 for equal non-numbers). A 1-D complex array is an eigenvalue set: each
    recorded value is paired with its nearest fresh one."""
    a, b = _floats(recorded), _floats(fresh)
    if a is None or b is None:
        return 0.0 if (a is None and b is None and recorded == fresh) else math.inf
    if a.shape != b.shape:
        return math.inf
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    if a.size == 0:
        return 0.0
    if a.ndim == 1 and np.iscomplexobj(a):
        err = max(float(np.min(np.abs(b - z))) for z in a)
    else:
        err = float(np.max(np.abs(a - b)))
    if scale == 0.0:
        return 0.0 if err == 0.0 else math.inf
    return err / scale


def tolerance(kind: str, name: str, value: Any) -> float:
    """The relative tolerance of the pinned quantity ``name`` of a ``kind`` call."""
    if kind in ("kalman", "luenberger") and name in RTOL_QUANTITY:
        return RTOL_QUANTITY[name]
    a = _floats(value)
    if kind == "statepi" and a is not None and a.ndim == 1 and np.iscomplexobj(a):
        return RTOL_POLES
    return RTOL[kind]


# ---- the pins: the LAPACK-derived results of a run, replaced by recorded ones ---------
def _estimator_state(est: Estimator) -> dict[str, Any]:
    """Every array or tuple an estimator holds after construction: the matrices and the
    precomputed float rows its update multiplies with (lists are its running state)."""
    return {k: v for k, v in sorted(vars(est).items()) if isinstance(v, np.ndarray | tuple)}


class Pins:
    """Patch the five LAPACK/BLAS entry points of a run (``equivalent_params``,
    ``statepi_gains``, ``ackermann``, ``Estimator.kalman``, ``Estimator.luenberger``) for
    the time of a ``with`` block.

    Every call computes the fresh result, then (``recorded`` given) the k-th call of the
    case takes the k-th recorded outputs, provided its kind and inputs are identical.
    ``problems`` collects every input that changed and every fresh output beyond its
    tolerance; ``keep_within_tolerance`` (regeneration) uses a recorded output only when
    its fresh value is within tolerance, else the fresh one, and notes it in ``moved``.
    ``used`` is the list of pins the run actually used (what regeneration writes).
    """

    def __init__(self, recorded: list[dict[str, Any]] | None, *,
                 keep_within_tolerance: bool = False, repin: bool = False) -> None:
        self.recorded = recorded
        self.repin = repin
        self.refresh = keep_within_tolerance
        self.used: list[dict[str, Any]] = []
        self.problems: list[str] = []
        self.moved: list[str] = []

    def _pin(self, kind: str, inputs: dict[str, Any], fresh: dict[str, Any]
             ) -> dict[str, Any]:
        k = len(self.used)
        enc_in = {n: encode(v) for n, v in inputs.items()}
        where = f"pin[{k}] {kind}"
        rec = self.recorded[k] if self.recorded is not None and k < len(self.recorded) else None
        out = fresh
        if self.recorded is not None and rec is None:
            self._note(f"{where}: a call the recording does not have (regenerate)")
        elif rec is not None and (rec["kind"] != kind or rec["inputs"] != enc_in):
            changed = ([n for n in sorted(set(enc_in) | set(rec["inputs"]))
                        if enc_in.get(n) != rec["inputs"].get(n)]
                       if rec["kind"] == kind else [f"kind {rec['kind']} -> {kind}"])
            self._note(f"{where}: inputs changed ({', '.join(changed)}); fresh values used")
        elif rec is not None:
            old = {n: decode(v) for n, v in rec["outputs"].items()}
            if sorted(old) != sorted(fresh):
                self._note(f"{where}: pinned quantities {sorted(old)} != {sorted(fresh)}")
            else:
                beyond = []
                for n in sorted(fresh):
                    dev, tol = deviation(old[n], fresh[n]), tolerance(kind, n, old[n])
                    if dev > tol:
                        beyond.append(f"{n} moved by {dev:.3g} relative (tolerance {tol:g})")
                if self.repin and any(deviation(old[n], fresh[n]) > 0 for n in fresh):
                    self.moved += [f"{where}: {n} re-pinned, moved by "
                                   f"{deviation(old[n], fresh[n]):.3g} relative"
                                   for n in sorted(fresh) if deviation(old[n], fresh[n]) > 0]
                elif beyond and self.refresh:
                    self.moved += [f"{where}: {b}" for b in beyond]
                else:
                    self.problems += [f"{where}: {b}" for b in beyond]
                    out = old
        self.used.append({"kind": kind, "inputs": enc_in,
                          "outputs": {n: encode(v) for n, v in out.items()}})
        return out

    def _note(self, text: str) -> None:
        (self.moved if self.refresh else self.problems).append(text)

    @contextlib.contextmanager
    def active(self) -> Iterator[Pins]:
        real_statepi, real_ackermann = scenario_build.statepi_gains, scenario_build.ackermann
        real_equivalent = scenario_build.equivalent_params.__wrapped__  # past its cache
        real_kalman, real_luenberger = Estimator.kalman, Estimator.luenberger

        def statepi(A: Any, B: Any, poles: Any, **kw: Any) -> Any:
            res = real_statepi(A, B, poles, **kw)
            fresh = {f: getattr(res, f) for f in STATEPI_FIELDS}
            got = self._pin("statepi", {"A": A, "B": B, "poles": poles, **kw}, fresh)
            return dataclasses.replace(res, **got)

        def ackermann(A: Any, B: Any, poles: Any, **kw: Any) -> Any:
            K = real_ackermann(A, B, poles, **kw)
            return self._pin("ackermann", {"A": A, "B": B, "poles": poles, **kw}, {"K": K})["K"]

        def equivalent(p: Any, x: float = 0.0) -> Any:
            res = real_equivalent(p, x)
            if p.actuator != "pneumatic":
                return res
            fresh = {f: getattr(res, f) for f in PNEUMATIC_FIELDS}
            got = self._pin("pneumatic", {"plant": p, "x": x}, fresh)
            return res.replace(**got)

        def estimator(kind: str, real: Callable[..., Estimator]) -> Any:
            def make(cls: type[Estimator], *args: Any, **kw: Any) -> Estimator:
                est = real(*args, **kw)
                inputs = {f"arg{i}": a for i, a in enumerate(args)} | kw
                for name, value in self._pin(kind, inputs, _estimator_state(est)).items():
                    setattr(est, name, value)
                return est
            return classmethod(make)

        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(scenario_build, "statepi_gains", statepi)
            mp.setattr(scenario_build, "ackermann", ackermann)
            mp.setattr(scenario_build, "equivalent_params", equivalent)
            mp.setattr(Estimator, "kalman", estimator("kalman", real_kalman))
            mp.setattr(Estimator, "luenberger", estimator("luenberger", real_luenberger))
            yield self
        if self.recorded is not None and len(self.used) < len(self.recorded):
            self._note(f"{len(self.recorded) - len(self.used)} recorded pins never used "
                       "(a design call went away: regenerate)")


# ---- running and comparing ---------------------------------------------------------
def run_case(argv: list[str], pins: Pins | None = None) -> tuple[int, Any]:
    out = io.StringIO()
    with contextlib.ExitStack() as stack:
        if pins is not None:
            stack.enter_context(pins.active())
        stack.enter_context(contextlib.redirect_stdout(out))
        stack.enter_context(contextlib.redirect_stderr(io.StringIO()))
        rc = main(argv)
    return rc, json.loads(out.getvalue())


#: metrics that are numpy reductions over a whole run (sums of |e|, e², u²; mean and
#: standard deviation): numpy's summation order is its own and changed between versions
#: (numpy 1.26 vs 2.x: 1 ulp measured, benchmarks/dep_ranges.py), so these compare to
#: REDUCTION_ULPS units in the last place; everything else exactly
REDUCTIONS = frozenset({"iae_theta", "ise_theta", "iae_x", "ise_x", "control_effort",
                        "rms_u", "rms_du", "u_std"})
REDUCTION_ULPS = 4


def _close_in_ulps(a: Any, b: Any) -> bool:
    if type(a) is not float or type(b) is not float or not (math.isfinite(a)
                                                            and math.isfinite(b)):
        return False
    return abs(a - b) <= REDUCTION_ULPS * math.ulp(max(abs(a), abs(b)))


def diff(a: Any, b: Any, path: str = "") -> list[str]:
    """Every place where two JSON documents differ (exact, floats included; the metrics
    of :data:`REDUCTIONS` to :data:`REDUCTION_ULPS` ulps)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out: list[str] = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'golden' if k in a else 'new'}")
            else:
                out += diff(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: length {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in diff(x, y, f"{path}[{i}]")]
    if a == b and type(a) is type(b):
        return []
    if path.rsplit("/", 1)[-1] in REDUCTIONS and _close_in_ulps(a, b):
        return []
    return [f"{path}: {a!r} != {b!r}"]


def test_reductions_compare_to_a_few_ulps_and_nothing_else() -> None:
    x = 0.1872656016232248
    assert diff({"iae_x": x}, {"iae_x": math.nextafter(x, 1.0)}) == []
    assert diff({"iae_x": x}, {"iae_x": x * (1 + 1e-14)}) != []
    assert diff({"max_abs_x": x}, {"max_abs_x": math.nextafter(x, 1.0)}) != []


def load_pins(case: str) -> list[dict[str, Any]]:
    return json.loads((PINS / f"{case}.json").read_text())


def check_case(case: str, pins: list[dict[str, Any]], golden: Any) -> list[str]:
    """Every problem of one case: pinned inputs that changed, LAPACK results beyond
    tolerance, and every difference of the run's JSON from the golden document."""
    p = Pins(pins)
    _, new = run_case(CASES[case], p)
    return p.problems + diff(golden, new)


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(CASES))
def test_run_output_is_unchanged(case: str) -> None:
    golden = json.loads((GOLDEN / f"{case}.json").read_text())
    problems = check_case(case, load_pins(case), golden)
    assert not problems, f"{case}: {len(problems)} differences:\n" + "\n".join(problems[:40])


def test_a_change_of_arithmetic_is_caught() -> None:
    """The comparison is not blind: a gain moved by one unit in the last place (what a
    refactor reordering one sum does) changes the golden run, and a design input moved
    by one ulp (a refactor of the linear model) is reported as a changed input."""
    case = "sim-default"
    golden = json.loads((GOLDEN / f"{case}.json").read_text())
    pins = load_pins(case)
    statepi = next(p for p in pins if p["kind"] == "statepi")
    kp = statepi["outputs"]["Kp"]["data"]
    kp[0] = math.nextafter(kp[0], math.inf)
    problems = check_case(case, pins, golden)
    assert any(p.startswith("/runs[0]/metrics/") for p in problems), problems[:5]

    pins = load_pins(case)
    statepi = next(p for p in pins if p["kind"] == "statepi")
    a = statepi["inputs"]["A"]["data"]
    a[1] = math.nextafter(a[1], math.inf)
    problems = check_case(case, pins, golden)
    assert any("inputs changed (A)" in p for p in problems), problems[:5]


def test_a_design_beyond_tolerance_is_caught() -> None:
    """A recorded gain off by more than the tolerance fails even though the run uses it."""
    case = "sim-default"
    pins = load_pins(case)
    statepi = next(p for p in pins if p["kind"] == "statepi")
    statepi["outputs"]["Kp"]["data"][0] *= 1 + 10 * RTOL["statepi"]
    p = Pins(pins)
    with p.active():
        scenario_build.build_runs(scenario_build_scenario(case))
    assert any("Kp moved by" in q for q in p.problems), p.problems


def scenario_build_scenario(case: str) -> Any:
    from pendhil.scenario.load import load_scenario

    return load_scenario(CASES[case][CASES[case].index("--scenario") + 1])


# ---- deliberate regeneration ------------------------------------------------------
def regenerate(cases: list[str], *, write: bool, repin: bool = False) -> int:
    """Rerun ``cases`` keeping the pins that still hold (``repin``: none, every pinned
    result taken fresh), print what moved, write the files (unless not ``write``).
    Returns the number of cases whose files changed."""
    changed = 0
    for case in cases:
        doc_path, pin_path = GOLDEN / f"{case}.json", PINS / f"{case}.json"
        old_pins = load_pins(case) if pin_path.is_file() else None
        old_doc = json.loads(doc_path.read_text()) if doc_path.is_file() else None
        p = Pins(old_pins, keep_within_tolerance=True, repin=repin)
        _, doc = run_case(CASES[case], p)
        moved_doc = diff(old_doc, doc) if old_doc is not None else ["(new case)"]
        if not p.moved and not moved_doc and old_pins == p.used:
            print(f"{case}: unchanged")
            continue
        changed += 1
        print(f"{case}: {len(p.moved)} pinned quantities and {len(moved_doc)} numbers moved")
        for line in p.moved + moved_doc:
            print("   ", line)
        if write:
            PINS.mkdir(exist_ok=True)
            pin_path.write_text(json.dumps(p.used, indent=1) + "\n")
            doc_path.write_text(json.dumps(doc, indent=2) + "\n")
    print(("wrote" if write else "would write"), changed, "case(s)")
    return changed


if __name__ == "__main__":
    args = sys.argv[1:]
    if "--regenerate" not in args:
        sys.exit("usage: python tests/test_golden_runs.py --regenerate [--dry-run] [--repin] "
                 "[CASE ...]")
    names = [a for a in args if not a.startswith("--")] or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        sys.exit(f"unknown case(s) {unknown}; there are {sorted(CASES)}")
    regenerate(names, write="--dry-run" not in args, repin="--repin" in args)
