"""`pendhil design` through pendhil.cli.main, and the linear responses against solve_ivp."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendhil.cli import main
from pendhil.design.response import statep_response, statepi_response


def run_json(capsys, *args):
    assert main(["design", *args, "--json"]) == 0
    out = capsys.readouterr().out
    return json.loads(out)


def test_design_json_pendulum_default(capsys):
    doc = run_json(capsys)
    for key in ("Kp", "KI", "poles_requested", "poles_achieved", "member", "cond_wc",
                "eq21_residual", "polynomial_error", "p_only_poles", "p_only_stable",
                "sensitivity", "pole_errors", "kp_norm", "ki_norm"):
        assert key in doc, key
    assert len(doc["Kp"]) == 6 and len(doc["KI"]) == 6
    # default poles: the paper's six plus −20, as [re, im] pairs
    def key(z):
        return (z.real, z.imag)

    req = sorted((complex(*p) for p in doc["poles_requested"]), key=key)
    assert req == sorted([-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5, -20], key=key)
    # full precision: the printed 3.198 / 142.136 are near, not equal
    assert doc["Kp"][1] == pytest.approx(3.197, abs=2e-3) and doc["Kp"][1] != 3.197
    assert doc["KI"][1] == pytest.approx(142.1, abs=0.1)
    assert all(len(p) == 2 for p in doc["poles_achieved"])
    assert doc["member"] == "paper" and doc["p_only_stable"] is False


def test_design_json_example1(capsys):
    doc = run_json(capsys, "--plant", "example1")
    assert doc["Kp"] == pytest.approx([-26.2004, 0.0], abs=1e-9)
    assert doc["KI"] == pytest.approx([-195.631362, -632.46724], abs=1e-5)


def test_design_from_files(tmp_path, capsys):
    A = [[-2.0, 0.0], [1.0, 0.0]]
    (tmp_path / "p.json").write_text(json.dumps({"A": A, "B": [1, 0], "poles": ["-1", "-2",
                                                                                 "-3"]}))
    (tmp_path / "p.toml").write_text('A = [[-2.0, 0.0], [1.0, 0.0]]\nB = [[1.0], [0.0]]\n')
    np.savez(tmp_path / "p.npz", A=np.array(A), B=np.array([[1.0], [0.0]]))
    d1 = run_json(capsys, "--plant", str(tmp_path / "p.json"))
    d2 = run_json(capsys, "--plant", str(tmp_path / "p.toml"), "--poles=-1,-2,-3")
    d3 = run_json(capsys, "--plant", str(tmp_path / "p.npz"), "--poles", "-3, -2, -1")
    assert d1["Kp"] == pytest.approx(d2["Kp"]) and d1["Kp"] == pytest.approx(d3["Kp"])
    # (s+1)(s+2)(s+3) = s³ + 6s² + 11s + 6 on Example 1: Kp1 = 2 − 6, KI = −[11, 6]·T
    assert d1["Kp"][0] == pytest.approx(-4.0)


def test_design_ackermann_and_discrete(capsys):
    doc = run_json(capsys, "--method", "ackermann")
    assert doc["K"] == pytest.approx([-5.455e-4, 6.1068, 1.0601, 0.1538, -0.2510, -9.898e-4],
                                     abs=1e-4)
    doc = run_json(capsys, "--ts", "0.001")
    z = np.array([complex(*p) for p in doc["z_poles_achieved"]])
    assert np.min(np.abs(z - np.exp(-20 * 0.001))) < 1e-9


def test_design_table_output(capsys):
    assert main(["design", "--plant", "example2", "--member", "min-norm"]) == 0
    out = capsys.readouterr().out
    assert "Kp = [" in out and "KI = [" in out and "P-only loop" in out and "min-norm" in out


@pytest.mark.parametrize("args, text", [
    (["--plant", "nosuch"], "unknown plant"),
    (["--plant", "missing.json"], "does not exist"),
    (["--poles=-1,-2"], "2 closed-loop poles given, 7 needed"),
    (["--poles=-1+1j,-2,-3,-4,-5,-6,-7"], "no conjugate"),
    (["--poles", "1,-2,-3,-4,-5,-6,-7"], "--allow-unstable on `pendhil design`"),
    (["--ts", "10"], "try a shorter --ts"),
    (["--poles", "a,b"], "not a number"),
    (["--member", "best"], "unknown family member"),
])
def test_design_bad_input(capsys, args, text):
    assert main(["design", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pendhil: error:") and text in err


def test_allow_unstable_warns_in_one_line(capsys):
    assert main(["design", "--poles", "1,-2,-3,-4,-5,-6,-7", "--allow-unstable"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["pendhil: warning: requested pole(s) 1+0j not in the open left half "
                   "plane: the closed loop would be unstable"]


def test_design_bad_file(tmp_path, capsys):
    (tmp_path / "bad.json").write_text('{"A": [[1, 2, 3]], "B": [1]}')
    assert main(["design", "--plant", str(tmp_path / "bad.json"), "--poles=-1,-2"]) == 2
    assert "square" in capsys.readouterr().err


# ---- exact responses vs an ODE solver -----------------------------------------------------

def test_statepi_response_matches_ode_solver():
    A = np.array([[-2.0, 0.0], [1.0, 0.0]])
    b = np.array([1.0, 0.0])
    Kp, KI = np.array([-26.2004, 0.0]), np.array([-195.631362, -632.46724])

    def f(t, z):
        x, w = z[:2], z[2]
        u = Kp @ x + w
        return np.r_[A @ x + b * u, KI @ x]

    r = statepi_response(A, b.reshape(-1, 1), Kp, KI, [0.1, 0.0], t_end=2.0, dt=0.01,
                         jumps=((1.0, 1, 0.5),))
    # before the jump
    sol = solve_ivp(f, (0, 1.0), [0.1, 0.0, 0.0], rtol=1e-11, atol=1e-13, dense_output=True)
    i = np.searchsorted(r.t, 0.5)
    np.testing.assert_allclose(r.X[i], sol.sol(0.5)[:2], atol=1e-9)
    # after the jump at 1 s (x2 += 0.5): restart from the solver's state
    z1 = sol.sol(1.0) + np.array([0.0, 0.5, 0.0])
    sol2 = solve_ivp(f, (1.0, 2.0), z1, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(r.X[-1], sol2.y[:2, -1], atol=1e-9)
    np.testing.assert_allclose(r.u[-1], Kp @ sol2.y[:2, -1] + sol2.y[2, -1], atol=1e-8)
    assert np.count_nonzero(r.t == 1.0) == 2  # the jump is recorded before and after


def test_statep_response_with_input_disturbance():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    b = np.array([[0.0], [1.0]])
    K = np.array([2.0, 3.0])  # poles −1, −2
    r = statep_response(A, b, K, [0.0, 0.0], t_end=20.0, dt=0.01,
                        input_disturbance=(0.0, 1.0))
    # steady state of x'' + 3x' + 2x = 1: x = 0.5 (the residual a P loop keeps)
    assert r.X[-1, 0] == pytest.approx(0.5, abs=1e-6)


@pytest.mark.parametrize("args, want, not_want", [
    (["--poles=-1,-2,-3,-4,-5,-6,-7"], "poles -1, -2, -3, -4, -5, -6, -7;", "-20"),
    (["--method", "ackermann"], "poles -3±2j, -1±1.5j, -5, -5 (the plant's default)", "-20"),
    ([], "poles -3±2j, -1±1.5j, -5, -5, -20 (the plant's default)", None),
])
def test_header_names_the_poles_actually_used(capsys, args, want, not_want):
    assert main(["design", *args]) == 0
    head = capsys.readouterr().out.splitlines()[0]
    assert want in head, head
    assert "added pole" not in head
    if not_want:
        assert not_want not in head


def test_ackermann_json_carries_diagnostics_checked_against_an_oracle(capsys):
    control = pytest.importorskip("control")
    from pendhil.plant import linear_model

    doc = run_json(capsys, "--method", "ackermann")
    for key in ("poles_requested", "poles_achieved", "pole_errors", "polynomial_error",
                "cond_wc", "controllability_ratio", "k_norm", "sensitivity"):
        assert key in doc, key
    A, B, _ = linear_model()
    K = np.asarray(doc["K"])
    oracle = np.linalg.eigvals(A - B @ K[None, :])  # independent of our pairing code
    got = np.array([complex(*p) for p in doc["poles_achieved"]])
    assert np.sort_complex(got) == pytest.approx(np.sort_complex(oracle), abs=1e-9)
    req = [-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5]
    errs = [min(abs(z - p) for z in oracle) for p in req]
    assert max(doc["pole_errors"]) == pytest.approx(max(errs), rel=0.05)
    assert max(doc["pole_errors"]) < 1e-3  # the double pole at −5 splits like √ε
    assert doc["cond_wc"] == pytest.approx(np.linalg.cond(control.ctrb(A, B)), rel=1e-6)
    r3 = next(s for s in doc["sensitivity"] if s.get("decimals") == 3)
    rounded = np.round(K, 3)
    assert r3["max_real_part"] == pytest.approx(
        np.max(np.linalg.eigvals(A - B @ rounded[None, :]).real), abs=1e-9)
    doc = run_json(capsys, "--method", "ackermann", "--ts", "0.001")
    z = np.array([complex(*p) for p in doc["z_poles_achieved"]])
    assert np.min(np.abs(z - np.exp(-1 * 0.001 + 1.5j * 0.001))) < 1e-9


def test_paper_member_p_only_zero_cluster_is_named(capsys):
    assert main(["design"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "P-only" in ln)
    # the radius of a 5-fold root scattered by rounding is ~ε^(1/5) of the loop's scale:
    # 0.026 to 0.03 depending on the BLAS kernel (OPENBLAS_CORETYPE)
    radius = re.search(r"5 poles at 0 \(numerically within ([0-9.e-]+)", line)
    assert radius and 0.001 < float(radius[1]) < 0.1 and "NOT stable" in line, line
    assert main(["design", "--member", "integrate:0"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if "P-only" in ln)
    assert "at 0" not in line and "stable; poles" in line


# ---- plant files with values that are not numbers: a named error naming the key ----------

BAD_PLANT_FILES = [
    ("null.json", '{"A": [[0, 1], [null, 0]], "B": [0, 1], "poles": [-1, -2, -3]}',
     "A[1][0] must be a number, got null"),
    ("obj.json", '{"A": [[0, 1], [{"x": 1}, 0]], "B": [0, 1]}', "A[1][0] must be a number"),
    ("str.json", '{"A": [[0, 1], ["2", 0]], "B": [0, 1]}', "A[1][0] must be a number, got a "
     "string"),
    ("bool.json", '{"A": [[0, 1], [true, 0]], "B": [0, 1]}', "A[1][0] must be a number, got a "
     "boolean"),
    ("nan.json", '{"A": [[0, 1], [NaN, 0]], "B": [0, 1]}', "A[1][0] must be finite"),
    ("inf.json", '{"A": [[0, 1], [1, 0]], "B": [0, Infinity]}', "B[1] must be finite"),
    ("bnull.json", '{"A": [[0, 1], [1, 0]], "B": null}', "B must be a non-empty array"),
    ("aobj.json", '{"A": {"r": 1}, "B": [0, 1]}', "A must be a non-empty array"),
    ("pnull.json", '{"A": [[0, 1], [1, 0]], "B": [0, 1], "poles": [null, -2, -3]}',
     "poles[0] must be a number, got null"),
    ("pobj.json", '{"A": [[0, 1], [1, 0]], "B": [0, 1], "poles": {"a": 1}}',
     "poles must be an array"),
    ("pbool.json", '{"A": [[0, 1], [1, 0]], "B": [0, 1], "poles": [-1, true, -3]}',
     "poles[1] must be a number, got a boolean"),
    ("list.json", "[1, 2]", "must hold a table/object"),
    ("extra.json", '{"A": [[0, 1], [1, 0]], "B": [0, 1], "C": 1}', "unknown key(s) C"),
    ("ponly.json", '{"A": [[0, 1], [1, 0]]}', "both matrices"),
    ("pobj.toml", 'A = [[0, 1], [1, 0]]\nB = [0, 1]\npoles = [-1, -2, {x = 1}]\n',
     "poles[2] must be a number"),
    ("pnan.toml", 'A = [[0, 1], [1, 0]]\nB = [0, 1]\npoles = [-1, -2, nan]\n',
     "poles[2] must be finite"),
    ("ragged.toml", "A = [[0, 1], [1]]\nB = [0, 1]\n", "rectangular"),
    # pendulum parameter files
    ("negmass.toml", "m_s = -0.5\n", "m_s must be > 0"),
    ("strmass.toml", 'm_p = "0.06"\n', "m_p must be a number (SI units), got a string"),
    ("boolL.toml", "L = true\n", "L must be a number (SI units), got a boolean"),
    ("nanK.toml", "K_0 = nan\n", "K_0 must be finite"),
    ("infps.toml", "p_s = inf\n", "p_s must be finite"),
    ("objzeta.toml", "zeta = {a = 1}\n", "zeta must be a number (SI units), got a table"),
    ("nullms.json", '{"m_s": null}', "m_s must be a number (SI units), got null"),
    ("arrms.json", '{"m_s": [1]}', "m_s must be a number (SI units), got an array"),
    ("fric.json", '{"friction": 1}', "friction must be a string"),
    ("unknown.toml", "g = 9.81\nmass = 1\n", "unknown parameter 'mass'"),
    ("negb.toml", "b = -1.0\n", "b must be >= 0"),
]


@pytest.mark.parametrize("name, text, message", BAD_PLANT_FILES,
                         ids=[b[0] for b in BAD_PLANT_FILES])
def test_bad_plant_file_is_a_named_error_naming_the_key(tmp_path, capsys, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    assert main(["design", "--plant", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"pendhil: error: plant file {path}") and message in err, err


def test_pendulum_parameter_file_designs_the_linear_model_of_those_parameters(tmp_path,
                                                                             capsys):
    from pendhil.design import statepi_gains
    from pendhil.plant import PendulumParams, linear_model

    path = tmp_path / "heavy.toml"
    path.write_text('m_s = 1.2\nfriction = "viscous"\n')
    doc = run_json(capsys, "--plant", str(path))
    A, B, _ = linear_model(PendulumParams(m_s=1.2, friction="viscous"))
    r = statepi_gains(A, B, [-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5, -20])
    assert doc["Kp"] == pytest.approx(list(r.Kp), rel=1e-9, abs=1e-12)
    assert doc["KI"] == pytest.approx(list(r.KI), rel=1e-9, abs=1e-12)
