"""StatePIController.fmu against pendhil.control.StatePI: bit-identical outputs over random
steps in every mode (saturation, rate limit, hold, safe value, reset, bumpless start, each
anti-windup mode), the value references against config.h, fmpy's validation, and the
communication-step rule. The oracle is the Python block itself (the FMU must be it)."""

from __future__ import annotations

import math
import random
import re
import struct
from pathlib import Path

import fmpy
import pytest
from fmpy.validation import validate_fmu

from pendhil.control import StatePI
from pendhil.export.fmu_block import ControllerFmu, ControllerFmuError
from pendhil.fmu import controller_template

CONFIG = Path(__file__).resolve().parents[2] / "fmu" / "StatePIController" / "config.h"
ANTIWINDUP = ("none", "clamping", "back-calculation", "tracking")
N_STEPS = 10_000
#: a discrete design of the default scenario (gains with all 17 digits)
KP = (26.09364071915519, 13.434105468611316, 58.02003813853113, 9.270254389221014,
      -0.016050938536598, -0.000397516047406)
KI = (3.7514289436791727, 9.868097734893562, 60.88616040011478, 18.98937935097315,
      -0.007041506014113, -0.000254960591542)
SCALE = (0.1, 0.4, 0.05, 0.5, 60.0, 2000.0)


@pytest.fixture(scope="module")
def template() -> str:
    return str(controller_template())


def _bits(v: float) -> bytes:
    return struct.pack("<d", v)


MODES = {
    # name: (StatePI keyword arguments, probabilities of fault / reset per step)
    "none-saturating": (dict(antiwindup="none", u_min=-2.6, u_max=2.6), 0.0, 0.0),
    "clamping": (dict(antiwindup="clamping", u_min=-2.6, u_max=2.6), 0.0, 0.0),
    "back-calculation": (dict(antiwindup="back-calculation", Kb=80.0, u_min=-2.6,
                              u_max=2.6), 0.0, 0.0),
    "tracking": (dict(antiwindup="tracking", Kb=120.0, u_min=-3.0, u_max=2.5), 0.0, 0.0),
    "rate-limit": (dict(antiwindup="clamping", rate_limit=400.0), 0.0, 0.0),
    "hold-and-reset": (dict(antiwindup="back-calculation", rate_limit=900.0, u_min=-2.6,
                            u_max=2.6, w0=0.3), 0.05, 0.02),
    "safe-value": (dict(antiwindup="clamping", on_fault="safe", u_safe=0.5, u_min=-2.0,
                        u_max=4.0, rate_limit=1500.0), 0.08, 0.01),
    "tracking-fault-reset": (dict(antiwindup="tracking", rate_limit=700.0, u_min=-2.6,
                                  u_max=2.6), 0.04, 0.02),
}


def _fmu_params(kw: dict, ts: float) -> dict:
    p: dict = {f"Kp[{i + 1}]": v for i, v in enumerate(KP)}
    p.update({f"KI[{i + 1}]": v for i, v in enumerate(KI)})
    p["Ts"] = ts
    p["antiwindup"] = ANTIWINDUP.index(kw.get("antiwindup", "clamping"))
    p["on_fault"] = 1 if kw.get("on_fault") == "safe" else 0
    for k in ("u_min", "u_max", "Kb", "u_safe", "w0", "rate_limit"):
        if k in kw:
            p[k] = kw[k]
    return p


def _random_state(rng: random.Random) -> list[float]:
    gain = 10.0 ** rng.uniform(-2.0, 0.7)  # from well inside the limits to far beyond
    x = [rng.gauss(0.0, s) * gain for s in SCALE]
    r = rng.random()
    if r < 0.003:
        x[rng.randrange(6)] = 1e308  # Kp.x overflows: the block holds
    elif r < 0.006:
        x[rng.randrange(6)] = -0.0
    return x


@pytest.mark.parametrize("mode", sorted(MODES))
def test_fmu_is_bit_identical_to_the_python_block(template, mode):
    kw, p_fault, p_reset = MODES[mode]
    ts = 1e-3
    rng = random.Random(f"controller-fmu-{mode}")
    block = StatePI(KP, KI, ts, **kw)
    tracking = kw["antiwindup"] == "tracking"
    counts = dict(saturated=0, rate=0, held=0, aw=0)
    with ControllerFmu(template, _fmu_params(kw, ts)) as fmu:
        for k in range(N_STEPS):
            x = _random_state(rng)
            fault = rng.random() < p_fault
            reset = rng.random() < p_reset
            w_reset = rng.uniform(-1.0, 1.0) if reset else 0.0
            # the actuator value applied for the previous output: often clipped (force limit)
            ua = max(-2.2, min(2.2, block.u)) if rng.random() < 0.7 else rng.uniform(-3, 3)
            if reset:
                fmu.set("w_reset", w_reset)
            # Python, in the FMU's order: track (previous output), reset, step or hold
            if tracking and k > 0:
                block.track(ua)
            if reset:
                block.reset(w_reset)
            u_py = block.hold() if fault else block.step(x)
            u_fmu = fmu.period(x, u_applied=ua, fault=fault, reset=reset,
                               track=tracking and k > 0)
            got = (_bits(u_fmu), _bits(fmu.u_req), _bits(fmu.w), fmu.flags, fmu.steps)
            want = (_bits(u_py), _bits(block.u_req), _bits(block.w), block.flags, block.k)
            assert got == want, (f"step {k}: FMU u={u_fmu!r} u_req={fmu.u_req!r} w={fmu.w!r} "
                                 f"flags={fmu.flags}; Python u={u_py!r} u_req={block.u_req!r} "
                                 f"w={block.w!r} flags={block.flags}")
            f = block.flags
            counts["saturated"] += bool(f & 1)
            counts["aw"] += bool(f & 2)
            counts["held"] += bool(f & 4)
            counts["rate"] += bool(f & 8)
    # the random drive really exercised the mode
    assert counts["saturated"] > 500
    if kw["antiwindup"] != "none":
        assert counts["aw"] > 200
    if "rate_limit" in kw:
        assert counts["rate"] > 200
    assert counts["held"] > (200 if p_fault else 10)


def test_bumpless_start_equals_initialize(template):
    rng = random.Random(7)
    for trial in range(200):
        x = [rng.gauss(0.0, s) for s in SCALE]
        u_now = rng.uniform(-2.0, 2.0)
        block = StatePI(KP, KI, 1e-3, rate_limit=500.0)
        block.initialize(x, u_now)
        u_py = block.step(x)
        with ControllerFmu(template, {**_fmu_params({"rate_limit": 500.0}, 1e-3),
                                      "bumpless": True}) as fmu:
            u_fmu = fmu.period(x, u_applied=u_now)
            assert (_bits(u_fmu), _bits(fmu.w)) == (_bits(u_py), _bits(block.w)), trial
            assert u_fmu == pytest.approx(u_now, abs=1e-12)


def test_a_step_other_than_ts_is_an_error_with_a_message(template):
    with ControllerFmu(template, {"Ts": 1e-3}) as fmu:
        fmu.ts = 2e-3
        with pytest.raises(ControllerFmuError, match="differs from the controller period"):
            fmu.period([0.0] * 6)


def test_tuned_gain_acts_from_the_next_step(template):
    with ControllerFmu(template, _fmu_params({}, 1e-3)) as fmu:
        block = StatePI(KP, KI, 1e-3)
        x = [0.01, 0.0, 0.02, 0.0, 0.0, 0.0]
        assert fmu.period(x) == block.step(x)
        fmu.set("Kp[3]", 70.0)
        block2 = StatePI((*KP[:2], 70.0, *KP[3:]), KI, 1e-3, w0=block.w)
        assert fmu.period(x) == block2.step(x)


def test_bad_configuration_is_rejected_at_initialisation(template):
    with pytest.raises(Exception, match="exitInitializationMode|ExitInitialization"):
        ControllerFmu(template, {"u_min": 3.0, "u_max": 1.0})


def test_value_references_match_the_c_enum(template):
    md = fmpy.read_model_description(template)
    text = CONFIG.read_text()
    body = text[text.index("typedef enum {"):text.index("} ValueReference;")]
    body = re.sub(r"/\*.*?\*/", "", body, flags=re.S)
    enum: dict[str, int] = {}
    nxt = 0
    for item in (s.strip() for s in body.replace("typedef enum {", "").split(",")):
        if not item:
            continue
        name, _, value = item.partition("=")
        nxt = int(value) if value.strip() else nxt
        enum[name.strip()] = nxt
        nxt += 1
    cols = {"Phi": 6, "Ad": 6, "M": 3, "Cpinv": 3}
    for v in md.modelVariables:
        m = re.fullmatch(r"(\w+)\[(\d)(?:,(\d))?\]", v.name)
        if m is None:
            key, offset = f"vr_{v.name}", 0
        elif m.group(3):  # a matrix: row-major
            key = f"vr_{m.group(1)}11"
            offset = (int(m.group(2)) - 1) * cols[m.group(1)] + int(m.group(3)) - 1
        else:
            base = m.group(1)
            key = f"vr_{base}_1" if base[-1].isdigit() else f"vr_{base}1"
            offset = int(m.group(2)) - 1
        assert enum[key] + offset == v.valueReference, v.name


def test_template_validates_and_documents_every_variable(template):
    assert validate_fmu(template) == []
    md = fmpy.read_model_description(template)
    assert md.coSimulation is not None and md.modelExchange is None
    for v in md.modelVariables:
        assert v.description, v.name
        observer = v.name.split("[")[0] in ("Phi", "Gam", "M", "Ad", "Bd", "Cpinv", "x_hat0")
        if v.type == "Real" and not observer:  # the observer's entries mix units
            assert v.unit, v.name
    names = {v.name for v in md.modelVariables if v.causality == "output"}
    assert {"u", "u_req", "w", "flags"} <= names
    assert math.isfinite(float(next(v.start for v in md.modelVariables if v.name == "Ts")))


@pytest.mark.parametrize("kind", ["kalman", "luenberger"])
def test_estimator_inside_is_bit_identical_to_the_python_loop(tmp_path, kind):
    """The FMU with the observer inside against ControlLoop's order: x_hat = est.update(y,
    u_prev) with the block's previous output, then step (or hold without a valid y)."""
    import dataclasses

    from pendhil.export.controller import design_of, scenario_run, write_controller_fmu
    from pendhil.loop import Measurement
    from pendhil.scenario import build_controller, build_estimator

    sc, run = scenario_run("saturation", "back-calculation")
    path = write_controller_fmu(design_of(sc.name, run.label, kind), tmp_path)
    run_e = dataclasses.replace(run, estimator=dataclasses.replace(run.estimator, type=kind))
    est = build_estimator(run_e, sc.ts).estimator
    block, _ = build_controller(run, sc.ts)
    rng = random.Random(kind)
    names = [f"x_hat[{i}]" for i in range(1, 7)]
    u_prev = 0.0
    held = 0
    with ControllerFmu(path) as fmu:
        for k in range(N_STEPS):
            y = (rng.gauss(0.0, 0.05), rng.gauss(0.0, 0.02), rng.gauss(0.0, 40.0))
            valid = rng.random() > 0.05
            xh = list(est.update(Measurement(k * sc.ts, *y, valid=valid), u_prev))
            u = block.step(xh) if valid else block.hold()
            u_prev = u
            got = fmu.period([y[0], 0.0, y[1], 0.0, y[2], 0.0], fault=not valid)
            assert (_bits(got), _bits(fmu.w), fmu.flags) == (_bits(u), _bits(block.w),
                                                             block.flags), k
            assert [_bits(v) for v in fmu.get(names)] == [_bits(v) for v in xh], k
            held += not valid
    assert held > 100


def test_fmu_state_restores_the_block_exactly(template):
    rng = random.Random(3)
    xs = [[rng.gauss(0.0, s) for s in SCALE] for _ in range(300)]
    with ControllerFmu(template, _fmu_params({"rate_limit": 300.0}, 1e-3)) as fmu:
        for x in xs[:100]:
            fmu.period(x)
        f = fmu._f
        state, t = f.getFMUstate(), fmu.t
        first = [(fmu.period(x), fmu.w, fmu.flags) for x in xs[100:]]
        f.setFMUstate(state)
        fmu.t = t
        again = [(fmu.period(x), fmu.w, fmu.flags) for x in xs[100:]]
        f.freeFMUstate(state)
    assert again == first


@pytest.mark.parametrize("estimator", [False, True])
def test_an_absurd_input_is_held_with_a_warning_not_silently(template, estimator):
    """x = 1e308 overflows Kp.x: the FMU holds its output like StatePI.step does and the
    step returns fmi2Warning with a logged message naming the state (was: status OK,
    nothing logged); the next sane input steps normally again, without a warning."""
    params = _fmu_params({}, 1e-3)
    if estimator:  # the observer passes the absurd y into its estimate
        params.update({"estimator": 1, "init_from_first": True, "Cpinv[1,1]": 1.0})
    block = StatePI(KP, KI, 1e-3)
    with ControllerFmu(template, params) as fmu:
        x = [0.01, 0.0, 0.02, 0.0, 0.0, 0.0]
        if not estimator:
            assert fmu.period(x) == block.step(x) and fmu.warnings == 0
        u = fmu.period([1e308, 0.0, 0.0, 0.0, 0.0, 0.0])
        assert fmu.warnings == 1 and fmu.flags & 4  # FLAG_HELD
        assert "overflows" in fmu.messages[-1] and "held" in fmu.messages[-1]
        assert ("estimate" if estimator else "input state") in fmu.messages[-1]
        if not estimator:
            assert u == block.step([1e308, 0.0, 0.0, 0.0, 0.0, 0.0])  # the block's hold
            assert fmu.period(x) == block.step(x) and fmu.warnings == 1


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_input_is_an_error_with_a_message(template, bad):
    with ControllerFmu(template, _fmu_params({}, 1e-3)) as fmu:
        with pytest.raises(ControllerFmuError, match="must be finite"):
            fmu.period([0.0, 0.0, bad, 0.0, 0.0, 0.0])


def test_an_fmu_with_an_unsafe_entry_is_refused_before_extraction(tmp_path, template):
    """``sim --controller fmu`` checks the archive's entry names as the plant's loader does
    (pendhil.cosim.archive): nothing of it is unpacked."""
    import zipfile

    bad = tmp_path / "evil.fmu"
    with zipfile.ZipFile(template) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.namelist():
            dst.writestr(item, src.read(item))
        dst.writestr("../escaped.txt", "x")
    with pytest.raises(ControllerFmuError, match="escaped.txt"):
        ControllerFmu(bad)
    assert not (tmp_path.parent / "escaped.txt").exists()
