"""Plant parameters and the linear model against the paper's printed eq. (24)."""

import re

import numpy as np
import pytest

from pendhil.plant import ParameterError, PendulumParams, linear_model

# Section V of the paper, printed to 4 decimals.
PRINTED_A = np.array([
    [0, 1, 0, 0, 0, 0],
    [0, -28.1081, -0.4772, 0, 1.0811, 0.0400],
    [0, 0, 0, 1, 0, 0],
    [0, 105.4054, 38.5772, 0, -4.0541, 0],
    [0, 0, 0, 0, 0, 1],
    [0, 0, 0, 0, -784, -38.8000],
])
PRINTED_B = np.array([0, 0, 0, 0, 0, 48686.4000])


def test_linear_model_matches_printed_matrix_except_known_typo():
    A, B, C = linear_model(PendulumParams())
    for i in range(6):
        for j in range(6):
            if (i, j) == (5, 5):
                continue
            assert A[i, j] == pytest.approx(PRINTED_A[i, j], abs=5e-5), (i, j)
    # The printed −38.8 is a typo: −2ζΩ0 = −38.08, and the paper's own open-loop poles
    # −19.04 ± 20.53j require it.
    assert A[5, 5] == pytest.approx(-2 * 0.68 * 28.0)
    assert A[5, 5] != pytest.approx(PRINTED_A[5, 5], abs=0.1)
    poles = np.linalg.eigvals(A)
    assert np.min(np.abs(poles - complex(-19.04, 20.5299))) < 1e-3
    assert B[:, 0] == pytest.approx(PRINTED_B, abs=5e-5)
    assert C.shape == (3, 6) and C[0, 0] == C[1, 2] == C[2, 4] == 1


def test_printed_open_loop_poles():
    A, _, _ = linear_model()
    got = np.sort_complex(np.linalg.eigvals(A))
    want = np.sort_complex(np.array([0, -6.0249, 6.0915, -19.04 + 20.5299j, -19.04 - 20.5299j,
                                     -28.1747]))
    assert np.allclose(got, want, atol=1e-3)


def test_derived_values():
    p = PendulumParams()
    assert p.force_limit == pytest.approx(162.0)
    assert p.u_force_limit == pytest.approx(162.0 / 62.1)


@pytest.mark.parametrize("change, word", [
    ({"m_s": -1.0}, "m_s"), ({"m_p": 0.0}, "m_p"), ({"L": 0.0}, "L"),
    ({"p_s": 1e5}, "p_s"), ({"F_c": 40.0}, "F_s"), ({"b": -1.0}, "b"),
    ({"g": float("nan")}, "g"), ({"friction": "sticky"}, "friction"),
    ({"p_s": float("nan")}, "p_s must be finite"), ({"p_s": float("inf")}, "p_s must be finite"),
    ({"p_s": "10e5"}, "p_s must be a number"),
])
def test_invalid_parameters_are_named(change, word):
    with pytest.raises(ParameterError, match=word):
        PendulumParams(**change)


def test_consistent_coupling_adds_pendulum_term():
    A, _, _ = linear_model(PendulumParams(td_coupling="consistent"))
    assert A[3, 5] == pytest.approx(-3 * 0.037 / (0.2 * 3.7))


@pytest.mark.parametrize("data, text", [
    ({"m_s": None}, "m_s must be a number (SI units), got null"),
    ({"m_s": True}, "m_s must be a number (SI units), got a boolean"),
    ({"m_s": "0.9"}, "m_s must be a number (SI units), got a string"),
    ({"m_s": {"v": 1}}, "m_s must be a number (SI units), got a table/object"),
    ({"m_s": float("inf")}, "m_s must be finite"),
    ({"m_p": -0.06}, "m_p must be > 0"),
    ({"td_coupling": None}, "td_coupling must be a string, got null"),
    ({"mass": 1.0}, "unknown parameter 'mass'"),
])
def test_params_from_mapping_names_the_key(data, text):
    from pendhil.plant import params_from_mapping

    with pytest.raises(ParameterError, match=re.escape(f"cfg.toml: {text}")):
        params_from_mapping(data, "cfg.toml")


def test_params_from_mapping_keeps_the_appendix_defaults():
    from pendhil.plant import params_from_mapping

    p = params_from_mapping({"m_s": 1.2, "friction": "off"}, "x")
    assert p == PendulumParams(m_s=1.2, friction="off")
