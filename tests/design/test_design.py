"""Design library against independent answers: the paper's printed numbers, exact rational
arithmetic, numpy/scipy/python-control as oracles (never our own code echoed)."""

from __future__ import annotations

import warnings
from fractions import Fraction

import numpy as np
import pytest
import scipy.signal

from pendhil.design import (
    DesignError,
    NotSingleInputError,
    PoleConjugateError,
    PoleCountError,
    ShapeError,
    UncontrollableError,
    UnstablePoleError,
    UnstablePoleWarning,
    ackermann,
    frobenius,
    statepi_gains,
)
from pendhil.errors import PendhilError
from pendhil.plant import PendulumParams, linear_model

PAPER_SIX = [-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5]
EX1_A = np.array([[-2.0, 0.0], [1.0, 0.0]])
EX1_B = np.array([[1.0], [0.0]])
EX1_POLES = [-4.1002 + 3.8486j, -4.1002 - 3.8486j, -20]
EX2_A = np.array([[0.0, 1.0, 0.0], [980.0, 0.0, -2.8], [0.0, 0.0, -100.0]])
EX2_B = np.array([[0.0], [0.0], [100.0]])
EX2_POLES = [-10 + 10j, -10 - 10j, -20, -50]


def exact_charpoly(M: np.ndarray) -> np.ndarray:
    """Ascending coefficients of det(sI − M) for the float matrix M, computed exactly
    (Faddeev–LeVerrier in rational arithmetic), rounded to float at the end."""
    n = M.shape[0]
    F = [[Fraction(float(v)) for v in row] for row in M]
    c = [Fraction(0)] * (n + 1)
    c[n] = Fraction(1)
    Mk = [[Fraction(0)] * n for _ in range(n)]
    for k in range(1, n + 1):
        AM = [[sum(F[i][m] * Mk[m][j] for m in range(n)) for j in range(n)] for i in range(n)]
        Mk = [[AM[i][j] + (c[n - k + 1] if i == j else 0) for j in range(n)] for i in range(n)]
        AM = [[sum(F[i][m] * Mk[m][j] for m in range(n)) for j in range(n)] for i in range(n)]
        c[n - k] = -sum(AM[i][i] for i in range(n)) / k
    return np.array([float(v) for v in c])


def loop(A, B, Kp, KI):
    """[[A + B Kp, B], [KI, 0]] written out here, independently of the library."""
    b = np.asarray(B, dtype=float).reshape(-1)
    n = b.size
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A + np.outer(b, Kp)
    M[:n, n] = b
    M[n, :n] = KI
    return M


def desired(poles):
    return np.real(np.poly(poles))[::-1]


def max_rel(a, b):
    return float(np.max(np.abs(a - b) / np.abs(b)))


def printed_pendulum():
    """Section V's printed A (4 decimals) with 38.08 for the −38.8 typo, and B."""
    A = np.zeros((6, 6))
    A[0, 1] = A[2, 3] = A[4, 5] = 1.0
    A[1, [1, 2, 4, 5]] = [-28.1081, -0.4772, 1.0811, 0.0400]
    A[3, [1, 2, 4]] = [105.4054, 38.5772, -4.0541]
    A[5, [4, 5]] = [-784.0, -38.08]
    B = np.zeros((6, 1))
    B[5, 0] = 48686.4
    return A, B


# ---- Example 1, Example 2 ---------------------------------------------------------------

def test_example1_printed_gains_and_polynomial():
    r = statepi_gains(EX1_A, EX1_B, EX1_POLES)
    # printed Kp = [−26.2 0], KI = [−195.63 −632.41]; the last is a typo for −632.47
    assert r.Kp == pytest.approx([-26.2, 0.0], abs=0.05)
    assert r.KI[0] == pytest.approx(-195.63, abs=0.005)
    assert r.KI[1] == pytest.approx(-632.47, abs=0.005)
    assert abs(r.KI[1] - (-632.41)) > 0.05  # the printed value is not what eq. (19) gives
    # printed Δd(s) = 632.46 + 195.63 s + 28.20 s² + s³
    assert desired(EX1_POLES)[:3] == pytest.approx([632.46, 195.63, 28.20], abs=0.01)
    cp = exact_charpoly(loop(EX1_A, EX1_B, r.Kp, r.KI))
    assert max_rel(cp, desired(EX1_POLES)) <= 1e-9


def test_example1_canonical_form():
    fr = frobenius(EX1_A, EX1_B)
    # the paper prints Ac = [[0 1], [0 −2]], Bc = [0 1]ᵀ
    np.testing.assert_allclose(fr.Ac, [[0, 1], [0, -2]], atol=1e-12)
    np.testing.assert_allclose(fr.Bc.ravel(), [0, 1], atol=1e-12)
    np.testing.assert_allclose(fr.T @ EX1_A @ np.linalg.inv(fr.T), fr.Ac, atol=1e-12)


def test_example2_printed_gains_are_inconsistent():
    # the printed Δd(s) is for an added pole at −50, not the −100 of the text
    assert desired(EX2_POLES)[:4] == pytest.approx([200000, 34000, 2600, 90])
    kp_printed = np.array([317.71, -7.79, -0.30])
    ki_printed = np.array([9820.0, 122.4, -26.0])
    # the printed gains do not place the stated poles: the loop is even unstable
    assert np.max(np.linalg.eigvals(loop(EX2_A, EX2_B, kp_printed, ki_printed)).real) > 1.0
    r = statepi_gains(EX2_A, EX2_B, EX2_POLES)
    cp = exact_charpoly(loop(EX2_A, EX2_B, r.Kp, r.KI))
    assert max_rel(cp, desired(EX2_POLES)) <= 1e-9
    assert r.KI == pytest.approx([9814.2857, 121.4286, -26.0], abs=1e-3)  # ≈ printed KI
    assert r.Kp == pytest.approx([315.0, 3.5, 0.1], abs=1e-9)  # ≠ printed Kp
    assert np.max(np.abs(r.Kp - kp_printed)) > 2.0


def test_example2_canonical_last_row():
    fr = frobenius(EX2_A, EX2_B)
    np.testing.assert_allclose(fr.Ac[-1], [98000, 980, -100], rtol=1e-12)


# ---- pendulum -----------------------------------------------------------------------------

PRINTED = {
    -20: ([0, 3.198, -0.125, -0.179, -0.107, 0.001],
          [0.011, 142.136, -15.765, -4.011, -5.466, -0.011]),
    -50: ([0, 14.461, 0.067, -0.326, -0.541, -3.726e-5],  # exponent restored (−3.726)
          [0.027, 290.897, -36.526, -8.814, -11.187, -0.021]),
}


@pytest.mark.parametrize("extra", [-20, -50])
def test_pendulum_printed_gains_from_printed_matrix(extra):
    """Designing on the paper's own 4-decimal A reproduces its 3-decimal gains."""
    A, B = printed_pendulum()
    r = statepi_gains(A, B, PAPER_SIX + [extra])
    kp, ki = PRINTED[extra]
    # within 3 units of the last printed digit (the paper truncates, and its A is rounded)
    assert np.max(np.abs(r.Kp - kp)) <= 3e-3
    assert np.max(np.abs(r.KI - ki)) <= 3e-3


@pytest.mark.parametrize("extra", [-20, -50])
def test_pendulum_gains_from_parameters(extra):
    A, B, _ = linear_model(PendulumParams())
    r = statepi_gains(A, B, PAPER_SIX + [extra])
    kp, ki = PRINTED[extra]
    # the appendix parameters (unrounded A) move the gains by < 0.1 % of their size
    assert np.max(np.abs(r.Kp - kp)) <= 1e-3 * np.linalg.norm(kp) + 1e-3
    assert np.max(np.abs(r.KI - ki)) <= 1e-3 * np.linalg.norm(ki)
    # the requested polynomial, exactly evaluated; repeated −5: compare polynomials
    cp = exact_charpoly(loop(A, B, r.Kp, r.KI))
    assert max_rel(cp, desired(PAPER_SIX + [extra])) <= 1e-9
    # the paper's member leaves the P-only loop with n − 1 = 5 poles at 0
    p_only = np.real(np.poly(A + np.outer(B[:, 0], r.Kp)))[::-1]
    assert np.max(np.abs(p_only[:5])) <= 1e-6 * np.max(np.abs(p_only))
    assert not r.p_only_stable


def test_pendulum_diagnostics():
    A, B, _ = linear_model()
    r = statepi_gains(A, B, PAPER_SIX + [-20], sensitivity=True)
    assert 1e11 < r.cond_wc < 1e12  # cond(Wc) ≈ 5e11 (DESIGN.md)
    assert r.polynomial_error <= 1e-9
    assert r.pole_errors.shape == (7,) and np.max(r.pole_errors) < 1e-4  # √ε for the −5 pair
    rounded3 = next(s for s in r.sensitivity if s["kind"] == "round" and s["decimals"] == 3)
    # rounding to the paper's 3 decimals destabilises: check it independently
    ev = np.linalg.eigvals(loop(A, B, np.round(r.Kp, 3), np.round(r.KI, 3)))
    assert np.max(ev.real) > 1.0
    assert rounded3["max_real_part"] == pytest.approx(np.max(ev.real), rel=1e-9)
    assert not rounded3["stable"]


def test_pendulum_integrate_cart_member_is_p_stable():
    A, B, _ = linear_model()
    r = statepi_gains(A, B, PAPER_SIX + [-20], member="integrate:0")
    assert np.count_nonzero(r.KI) == 1 and r.KI[0] != 0.0
    cp = exact_charpoly(loop(A, B, r.Kp, r.KI))
    assert max_rel(cp, desired(PAPER_SIX + [-20])) <= 1e-9
    assert np.max(np.linalg.eigvals(A + np.outer(B[:, 0], r.Kp)).real) < 0
    assert r.p_only_stable


def test_ackermann_pendulum_matches_python_control_and_paper():
    control = pytest.importorskip("control")
    A, B, _ = linear_model()
    K = ackermann(A, B, PAPER_SIX)
    Kc = np.asarray(control.acker(A, B, PAPER_SIX)).ravel()
    np.testing.assert_allclose(K, Kc, rtol=1e-7)
    Ap, Bp = printed_pendulum()
    # printed K = [−0.001 6.109 1.059 0.154 −0.251 −0.001]
    np.testing.assert_allclose(ackermann(Ap, Bp, PAPER_SIX),
                               [-0.001, 6.109, 1.059, 0.154, -0.251, -0.001], atol=1e-3)
    cp = exact_charpoly(A - np.outer(B[:, 0], K))
    assert max_rel(cp, desired(PAPER_SIX)) <= 1e-9


def test_ackermann_augmented_pendulum():
    """The 7-state system with the cart-position integrator: placed, not refused."""
    A, B, _ = linear_model()
    Aa = np.zeros((7, 7))
    Aa[:6, :6] = A
    Aa[6, 0] = 1.0
    Ba = np.r_[B, [[0.0]]]
    poles = PAPER_SIX + [-20]
    K = ackermann(Aa, Ba, poles)
    cp = exact_charpoly(Aa - np.outer(Ba[:, 0], K))
    assert max_rel(cp, desired(poles)) <= 1e-9


# ---- random systems -----------------------------------------------------------------------

def random_poles(m, rng):
    out: list[complex] = []
    while len(out) < m:
        if m - len(out) >= 2 and rng.random() < 0.5:
            re, im = -rng.uniform(0.5, 3.0), rng.uniform(0.2, 3.0)
            out += [complex(re, im), complex(re, -im)]
        else:
            out.append(complex(-rng.uniform(0.5, 3.0)))
    return np.array(out)


@pytest.mark.parametrize("n", range(2, 13))
def test_random_systems_achieve_requested_poles(n):
    rng = np.random.default_rng(1000 + n)
    A = rng.standard_normal((n, n))
    b = rng.standard_normal((n, 1))
    poles = random_poles(n + 1, rng)
    want = desired(poles)
    for member in ("paper", "integrate:0", "min-norm"):
        r = statepi_gains(A, b, poles, member=member)
        got = np.real(np.poly(loop(A, b, r.Kp, r.KI)))[::-1]
        assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want)), member
        ev = np.sort_complex(np.linalg.eigvals(loop(A, b, r.Kp, r.KI)))
        assert np.max(np.abs(ev - np.sort_complex(poles))) <= 1e-5, member


# n = 2…12 as the issue asks; python-control's acker works on all of these seeded systems
@pytest.mark.parametrize("n", range(2, 13))
def test_random_ackermann_matches_python_control(n):
    control = pytest.importorskip("control")
    rng = np.random.default_rng(2000 + n)
    A = rng.standard_normal((n, n))
    b = rng.standard_normal((n, 1))
    poles = random_poles(n, rng)
    np.testing.assert_allclose(ackermann(A, b, poles),
                               np.asarray(control.acker(A, b, poles)).ravel(),
                               rtol=1e-7, atol=1e-9)


# ---- the family and eq. (21) --------------------------------------------------------------

def eq21_residual(A, b, poles, Kp, KI):
    """Eq. (21) checked with T from an explicit inverse of Wc (fine for an oracle)."""
    n = A.shape[0]
    b = b.reshape(-1)
    Wc = np.column_stack([np.linalg.matrix_power(A, k) @ b for k in range(n)])
    q1 = np.linalg.inv(Wc)[-1]
    T = np.vstack([q1 @ np.linalg.matrix_power(A, k) for k in range(n)])
    Tinv = np.linalg.inv(T)
    kt, kb = Kp @ Tinv, KI @ Tinv
    a = np.real(np.poly(A))[::-1]
    al = desired(poles)
    res = [-kb[0] - al[0]]
    res += [a[j - 1] - kt[j - 1] - kb[j] - al[j] for j in range(1, n)]
    res += [a[n - 1] - kt[n - 1] - al[n]]
    # each equation relative to the size of its terms
    size = [abs(kb[0]) + abs(al[0])]
    size += [abs(a[j - 1]) + abs(kt[j - 1]) + abs(kb[j]) + abs(al[j]) for j in range(1, n)]
    size += [abs(a[n - 1]) + abs(kt[n - 1]) + abs(al[n])]
    return np.abs(res) / np.array(size)


@pytest.mark.parametrize("member", ["paper", "integrate:0", "integrate:2", "min-norm"])
def test_family_members_satisfy_eq21(member):
    rng = np.random.default_rng(7)
    A = rng.standard_normal((4, 4))
    b = rng.standard_normal((4, 1))
    poles = [-1 + 1j, -1 - 1j, -2, -3, -4]
    r = statepi_gains(A, b, poles, member=member)
    assert np.max(eq21_residual(A, b, poles, r.Kp, r.KI)) <= 1e-10
    assert r.member == member
    if member.startswith("integrate:"):
        idx = int(member.split(":")[1])
        assert np.count_nonzero(np.abs(r.KI) > 1e-12 * np.max(np.abs(r.KI))) == 1
        assert r.KI[idx] != 0.0


def test_min_norm_is_the_smallest_member():
    """Independent min-norm solution of eq. (21) (pinv of the constraint matrix)."""
    A, b = EX2_A, EX2_B
    n = 3
    Wc = np.column_stack([np.linalg.matrix_power(A, k) @ b[:, 0] for k in range(n)])
    q1 = np.linalg.inv(Wc)[-1]
    T = np.vstack([q1 @ np.linalg.matrix_power(A, k) for k in range(n)])
    G = np.linalg.inv(T)
    a = np.real(np.poly(A))[::-1]
    al = desired(EX2_POLES)
    # unknowns y = [Kp, KI]; k̃ = Kp G, k̄ = KI G
    M = np.zeros((n + 1, 2 * n))
    r = np.zeros(n + 1)
    M[0, n:] = -G[:, 0]
    r[0] = al[0]
    for j in range(1, n):
        M[j, :n], M[j, n:] = -G[:, j - 1], -G[:, j]
        r[j] = al[j] - a[j - 1]
    M[n, :n] = -G[:, n - 1]
    r[n] = al[n] - a[n - 1]
    y = np.linalg.pinv(M) @ r
    res = statepi_gains(A, b, EX2_POLES, member="min-norm")
    np.testing.assert_allclose(np.r_[res.Kp, res.KI], y, rtol=1e-8, atol=1e-8)
    paper = statepi_gains(A, b, EX2_POLES)
    assert np.linalg.norm(y) < np.linalg.norm(np.r_[paper.Kp, paper.KI])


# ---- discrete design ----------------------------------------------------------------------

@pytest.mark.parametrize("member", ["paper", "integrate:0"])
def test_discrete_design_gives_z_poles(member):
    A, B, _ = linear_model()
    ts = 1e-3
    poles = np.array(PAPER_SIX + [-20])
    r = statepi_gains(A, B, poles, ts=ts, member=member)
    # the discrete loop built by hand: scipy's ZOH, then w[k+1] = w[k] + ts KI x[k]
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(6), np.zeros((6, 1))), ts, "zoh")
    M = np.zeros((7, 7))
    M[:6, :6] = Ad + Bd @ r.Kp[None, :]
    M[:6, 6] = Bd[:, 0]
    M[6, :6] = ts * r.KI
    M[6, 6] = 1.0
    got = np.real(np.poly(M))
    want = np.real(np.poly(np.exp(poles * ts)))
    assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))
    # and the continuous gains would not do: they move the poles noticeably
    rc = statepi_gains(A, B, poles, member=member)
    M[:6, :6] = Ad + Bd @ rc.Kp[None, :]
    M[6, :6] = ts * rc.KI
    assert np.max(np.abs(np.real(np.poly(M)) - want)) > 1e3 * np.max(np.abs(got - want))


def test_discrete_ackermann_gives_z_poles():
    A, B, _ = linear_model()
    ts = 1e-3
    K = ackermann(A, B, PAPER_SIX, ts=ts)
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(6), np.zeros((6, 1))), ts, "zoh")
    got = np.real(np.poly(Ad - Bd @ K[None, :]))
    want = np.real(np.poly(np.exp(np.array(PAPER_SIX) * ts)))
    assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))


# ---- bad input ----------------------------------------------------------------------------

@pytest.mark.parametrize("fn", [statepi_gains, ackermann])
def test_bad_inputs_raise_named_errors(fn):
    A, B = EX1_A, EX1_B
    extra = 1 if fn is statepi_gains else 0
    good = [-1.0, -2.0, -3.0][: 2 + extra]
    with pytest.raises(ShapeError, match="square"):
        fn(np.ones((2, 3)), B, good)
    with pytest.raises(ShapeError, match="rows"):
        fn(A, np.ones((3, 1)), good)
    with pytest.raises(NotSingleInputError, match="single-input"):
        fn(A, np.ones((2, 2)), good)
    with pytest.raises(UncontrollableError, match="not controllable.*margin"):
        fn(np.diag([-1.0, -2.0]), np.array([[1.0], [0.0]]), good)
    with pytest.raises(PoleCountError, match=f"{len(good) + 1} closed-loop poles given, "
                       f"{len(good)} needed"):
        fn(A, B, good + [-4.0])
    with pytest.raises(PoleConjugateError, match="no conjugate"):
        fn(A, B, [-1 + 1j] + good[1:])
    with pytest.raises(UnstablePoleError, match="left half plane"):
        fn(A, B, [0.5] + good[1:])
    with pytest.raises(DesignError, match="finite"):
        fn(A, B, [np.nan] + good[1:])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(UnstablePoleWarning):
            fn(A, B, [0.5] + good[1:], allow_unstable=True)
    with pytest.warns(UnstablePoleWarning):
        fn(A, B, [0.5] + good[1:], allow_unstable=True)
    for cls in (ShapeError, NotSingleInputError, UncontrollableError, PoleCountError,
                PoleConjugateError, UnstablePoleError):
        assert issubclass(cls, DesignError) and issubclass(cls, PendhilError)


def test_bad_member_and_ts():
    with pytest.raises(DesignError, match="unknown family member"):
        statepi_gains(EX1_A, EX1_B, EX1_POLES, member="best")
    with pytest.raises(DesignError, match="0…1"):
        statepi_gains(EX1_A, EX1_B, EX1_POLES, member="integrate:5")
    with pytest.raises(DesignError, match="x1 cannot carry the integral"):
        statepi_gains(EX1_A, EX1_B, EX1_POLES, member="integrate:0")
    with pytest.raises(DesignError, match="sample period"):
        statepi_gains(EX1_A, EX1_B, EX1_POLES, ts=-1.0)


def test_nearly_uncontrollable_reports_margin():
    A = np.diag([-1.0, -1.0 - 1e-13])
    with pytest.raises(UncontrollableError, match=r"margin 1e-11"):
        ackermann(A, np.array([1.0, 1.0]), [-2.0, -3.0])


@pytest.mark.parametrize("n", [2, 3, 4, 6, 8])
def test_paper_member_p_only_loop_has_n_minus_1_poles_at_zero(n):
    """Eq. (19) cancels the n − 1 lowest coefficients of det(sI − A − B Kp): the P-only loop
    has an (n − 1)-fold root at 0, found however far rounding scatters it."""
    from pendhil.design import statepi_gains

    rng = np.random.default_rng(3000 + n)
    A = rng.standard_normal((n, n))
    b = rng.standard_normal((n, 1))
    r = statepi_gains(A, b, random_poles(n + 1, rng))
    assert r.p_only_zero_poles == n - 1
    # independent: the n − 1 smallest eigenvalues of A + b Kp are the scattered root
    ev = np.sort(np.abs(np.linalg.eigvals(A + b @ r.Kp[None, :])))
    assert r.p_only_zero_radius == pytest.approx(ev[n - 2], rel=1e-3, abs=1e-12)
    m = statepi_gains(A, b, random_poles(n + 1, np.random.default_rng(n)), member="min-norm")
    assert m.p_only_zero_poles < n - 1 or n == 2


def test_zero_cluster_separates_rounding_from_small_poles():
    from pendhil.design import zero_cluster

    # a 4-fold root at 0 perturbed by 1e-13 relative: roots on a circle of radius ~6e-4·ω
    c = np.poly([0, 0, 0, 0, -20.0, -5.0])
    c[-1] += 1e-13 * 20.0 ** 6
    roots = np.roots(c)
    assert np.max(np.sort(np.abs(roots))[:4]) > 1e-3  # not small in absolute terms
    k, radius = zero_cluster(roots)
    assert k == 4 and radius == pytest.approx(np.sort(np.abs(roots))[3])
    # a genuine slow pole is not a rounding artefact
    assert zero_cluster([-1e-3, -10.0, -10.0]) == (0, 0.0)
    assert zero_cluster([-2.0, -3.0]) == (0, 0.0)
    assert zero_cluster([0.0, 0.0]) == (2, 0.0)
