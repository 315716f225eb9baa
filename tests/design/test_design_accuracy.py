"""Every design checks the loop it returns: unstable -> UnstableDesignError (never waived),
poles missed beyond the tolerance -> InaccurateDesignError (a warning when allowed).

The achieved poles are recomputed here independently (python-control's closed loop /
numpy on matrices built here), never taken from the design's own diagnostics.
"""

from __future__ import annotations

import numpy as np
import pytest

from pendhil.cli import main
from pendhil.design import (
    InaccurateDesignError,
    InaccurateDesignWarning,
    UnstableDesignError,
    ackermann,
    ackermann_design,
    statepi_gains,
)
from pendhil.design.accuracy import FLOOR_FACTOR, MAX_RTOL
from pendhil.design.examples import PENDULUM_POLES, example1, example2
from pendhil.plant import linear_model

A, B, _ = linear_model()


def cluster(scale: float, n: int) -> list[float]:
    return [scale * (1.0 + 0.1 * k) for k in range(n)]


def loop_poles_here(Kp, KI):
    """eig([[A + B Kp, B], [KI, 0]]) built here, not by pendhil."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A + B @ np.asarray(Kp)[None, :]
    M[:n, n] = B[:, 0]
    M[n, :n] = KI
    return np.linalg.eigvals(M)


UNSTABLE = [
    ("paper -1e12", dict(poles=cluster(-1e12, 7))),
    ("paper -1e-12", dict(poles=cluster(-1e-12, 7))),
    ("integrate:0 -1000..-1600", dict(poles=[-1000.0 - 100 * k for k in range(7)],
                                      member="integrate:0")),
    ("min-norm -1e12", dict(poles=cluster(-1e12, 7), member="min-norm")),
    ("integrate:0 -2000..-2600", dict(poles=[-2000.0 - 100 * k for k in range(7)],
                                      member="integrate:0")),
    ("discrete integrate:0 -1000..-1600", dict(poles=[-1000.0 - 100 * k for k in range(7)],
                                               member="integrate:0", ts=1e-3)),
]


@pytest.mark.parametrize("label, kw", UNSTABLE, ids=[u[0] for u in UNSTABLE])
def test_a_design_whose_loop_is_unstable_is_an_error_even_when_inaccuracy_is_allowed(label, kw):
    kw = dict(kw)
    poles = kw.pop("poles")
    with pytest.raises(UnstableDesignError, match="UNSTABLE loop") as exc:
        statepi_gains(A, B, poles, allow_inaccurate=True, **kw)
    assert "requested → achieved" in str(exc.value)
    # independent confirmation for the continuous cases: the gains the old code returned
    # (the same algorithm without the check) do give an unstable loop
    if "ts" not in kw:
        from pendhil.design.statepi import _member_gains

        Kp, KI, _ = _member_gains(A, B[:, 0], np.asarray(poles, dtype=complex),
                                  kw.get("member", "paper"))
        assert np.max(loop_poles_here(Kp, KI).real) > 0.0


@pytest.mark.parametrize("poles, ts", [
    (cluster(-1e12, 6), None), (cluster(-1e-12, 6), None), (cluster(-1e12, 6), 1e-3)])
def test_ackermann_unstable_loops_are_errors(poles, ts):
    with pytest.raises(UnstableDesignError, match="Ackermann"):
        ackermann(A, B, poles, ts=ts, allow_inaccurate=True)


INACCURATE = [
    ("paper -300..-360", dict(poles=[-300.0 - 10 * k for k in range(7)])),
    ("paper -300..-360 ts=1ms", dict(poles=[-300.0 - 10 * k for k in range(7)], ts=1e-3)),
    ("min-norm -300..-360", dict(poles=[-300.0 - 10 * k for k in range(7)],
                                 member="min-norm")),
    ("paper -45.7..-47.6 cluster", dict(poles=[-45.7, -46.0, -46.3, -46.6, -47.0, -47.3,
                                               -47.6])),
]


@pytest.mark.parametrize("label, kw", INACCURATE, ids=[u[0] for u in INACCURATE])
def test_a_design_that_misses_its_poles_is_an_error_or_with_allow_inaccurate_a_warning(
        label, kw):
    kw = dict(kw)
    poles = np.asarray(kw.pop("poles"), dtype=complex)
    with pytest.raises(InaccurateDesignError, match="misses its requested poles"):
        statepi_gains(A, B, poles, **kw)
    with pytest.warns(InaccurateDesignWarning, match="misses its requested poles"):
        r = statepi_gains(A, B, poles, allow_inaccurate=True, **kw)
    acc = r.accuracy
    assert acc is not None and not acc.accurate and acc.stable
    # an independent look at the achieved poles: some requested pole has no achieved
    # pole within the 0.1 % cap
    if "ts" not in kw:
        got = loop_poles_here(r.Kp, r.KI)
        worst = max(min(abs(got - p)) / abs(p) for p in poles)
        assert worst > MAX_RTOL


def test_ackermann_that_misses_its_poles_is_an_error():
    poles = [-300.0 - 10 * k for k in range(6)]
    with pytest.raises(InaccurateDesignError, match="Ackermann"):
        ackermann(A, B, poles)
    with pytest.warns(InaccurateDesignWarning):
        res = ackermann_design(A, B, poles, allow_inaccurate=True)
    got = np.linalg.eigvals(A - B @ res.K[None, :])
    assert max(min(abs(got - p)) / abs(p) for p in poles) > MAX_RTOL


@pytest.mark.parametrize("member", ["paper", "integrate:0", "min-norm"])
@pytest.mark.parametrize("ts", [None, 1e-3, 5e-3])
@pytest.mark.parametrize("extra", [-20.0, -50.0, -2.0])
def test_the_paper_pendulum_designs_pass_and_meet_their_tolerance(member, ts, extra):
    r = statepi_gains(A, B, (*PENDULUM_POLES, extra), member=member, ts=ts)
    acc = r.accuracy
    assert acc is not None and acc.accurate and acc.stable
    assert np.all(acc.rel_errors <= np.minimum(FLOOR_FACTOR * acc.floor, MAX_RTOL))
    assert r.sensitivity is None  # the report only runs when asked for
    if ts is None:  # the tolerance is met by the loop as built here
        got = loop_poles_here(r.Kp, r.KI)
        req = np.asarray((*PENDULUM_POLES, extra))
        assert max(min(abs(got - p)) / abs(p) for p in req) <= MAX_RTOL


def test_ackermann_against_python_control():
    control = pytest.importorskip("control")
    res = ackermann_design(A, B, PENDULUM_POLES)
    K_ref = np.asarray(control.acker(A, B, PENDULUM_POLES)).ravel()
    assert res.K == pytest.approx(K_ref, rel=1e-6, abs=1e-8)
    assert res.accuracy.accurate and res.sensitivity is None
    closed = control.ss(A - B @ res.K[None, :], B, np.eye(6), 0)
    got = np.asarray(closed.poles())
    assert np.max(got.real) < 0
    assert all(min(abs(got - p)) / abs(p) <= MAX_RTOL for p in PENDULUM_POLES)


def test_the_papers_examples_are_accurate_at_the_rounding_level():
    """Example 1 / 2 are well conditioned: the cheap check (no extra eigen-solve) passes,
    the printed closed-loop polynomials are met."""
    for ex in (example1(), example2()):
        r = statepi_gains(ex.A, ex.B, ex.poles)
        assert r.accuracy is not None and r.accuracy.accurate
        assert not r.accuracy.floor_measured
        assert np.max(r.accuracy.rel_errors) < 1e-12
    # Example 2's printed Δd(s) = 200000 + 34000 s + 2600 s² + 90 s³ + s⁴
    r2 = statepi_gains(example2().A, example2().B, example2().poles)
    assert r2.achieved_polynomial == pytest.approx([200000, 34000, 2600, 90, 1], rel=1e-9)


def test_statepi_gains_without_the_report_needs_far_fewer_eigen_solves(monkeypatch):
    calls = {"n": 0}
    real = np.linalg.eigvals

    def counting(M):
        calls["n"] += 1
        return real(M)

    monkeypatch.setattr(np.linalg, "eigvals", counting)
    statepi_gains(A, B, (*PENDULUM_POLES, -20.0))
    plain = calls["n"]
    calls["n"] = 0
    statepi_gains(A, B, (*PENDULUM_POLES, -20.0), sensitivity=True)
    assert calls["n"] - plain >= 35  # 3 roundings + 2 × 16 perturbations (+ base)
    assert plain <= 30


@pytest.mark.parametrize("args, cls_text, names", [
    (["--poles=-1e12,-1.1e12,-1.2e12,-1.3e12,-1.4e12,-1.5e12,-1.6e12"], "UNSTABLE loop",
     "-1.2e+12 →"),
    (["--poles=-1e-12,-1.1e-12,-1.2e-12,-1.3e-12,-1.4e-12,-1.5e-12,-1.6e-12"],
     "UNSTABLE loop", "-1.1e-12 →"),
    (["--member", "integrate:0", "--poles=-1000,-1100,-1200,-1300,-1400,-1500,-1600",
      "--allow-inaccurate"], "UNSTABLE loop", " → "),  # which pole goes depends on rounding
    (["--poles=-300,-310,-320,-330,-340,-350,-360"], "misses its requested poles", "-330 →"),
    (["--poles=-300,-310,-320,-330,-340,-350,-360", "--ts", "0.001"],
     "misses its requested poles", " → "),
    (["--method", "ackermann", "--poles=-300,-310,-320,-330,-340,-350"],
     "misses its requested poles", " → "),
    (["--method", "ackermann", "--poles=-1e12,-1.1e12,-1.2e12,-1.3e12,-1.4e12,-1.5e12"],
     "UNSTABLE loop", " → "),
])
def test_cli_bad_designs_exit_2_naming_the_poles(capsys, args, cls_text, names):
    assert main(["design", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pendhil: error:") and cls_text in err and names in err
    assert "Traceback" not in err


def test_cli_allow_inaccurate_downgrades_to_one_warning_line(capsys):
    assert main(["design", "--poles=-300,-310,-320,-330,-340,-350,-360",
                 "--allow-inaccurate"]) == 0
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("pendhil: warning: the state-PI")
    assert captured.out.startswith("State-PI")


@pytest.mark.parametrize("controller, text", [
    ('poles = [-300, -310, -320, -330, -340, -350, -360]\n', "misses its requested poles"),
    ('member = "integrate:0"\ndesign = "continuous"\n'
     'poles = [-1000, -1100, -1200, -1300, -1400, -1500, -1600]\n', "UNSTABLE loop"),
])
def test_sim_refuses_a_scenario_whose_design_misses_its_poles(tmp_path, capsys, controller,
                                                              text):
    """The old code ran these (x0 = 0, so nothing moved) and reported them balanced."""
    path = tmp_path / "bad.toml"
    path.write_text('name = "bad"\nduration = 0.2\nts = 0.001\n[controller]\n'
                    'type = "state-pi"\n' + controller)
    assert main(["sim", "--scenario", str(path), "--no-log"]) == 2
    err = capsys.readouterr().err
    assert "pendhil: error: run 'bad': controller:" in err and text in err
