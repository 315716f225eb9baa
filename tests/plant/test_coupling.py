"""The magnetic coupling's numpy model (src/pendhil/plant/coupling.py): holding, it is
the rigid model; slipping, Newton's law for the two bodies; its parameters sourced."""

from __future__ import annotations

import numpy as np
import pytest

from pendhil.plant import ParameterError, PendulumParams
from pendhil.plant import coupling as cp
from pendhil.plant import pneumatic as pn
from pendhil.plant.sets import COUPLING_SOURCES, COUPLINGS, PARAMETER_SETS

P = PendulumParams(actuator="pneumatic", friction="viscous")
C = cp.MagneticCoupling(F_hold=137.0, m_piston=0.05)


def test_holding_it_is_the_rigid_model():
    s = np.r_[pn.initial_state(P, x=0.05, theta=0.03), 0.0, 0.0]
    s[4] += 3e4
    s[1] = 0.2
    np.testing.assert_array_equal(cp.derivatives(s, 0.7, P, C, 0, F_dist=3.0)[:8],
                                  pn.derivatives(s[:8], 0.7, P, F_dist=3.0))
    assert cp.derivatives(s, 0.7, P, C, 0)[8:].tolist() == [0.0, 0.0]


def test_slipping_each_body_obeys_newton():
    """Rod hanging straight up at rest (no coupling to it at θ = 0, θ̇ = 0 apart from
    the slider's acceleration): the slider (m_s − m_piston + the rod's share) under
    F_hold − b ẋ, the piston under F_a − F_hold; the chambers see x + d, ẋ + w."""
    s = np.r_[pn.initial_state(P, x=0.0), 0.004, 0.3]
    s[4] += 2e5  # F_a = 36 N
    s[1] = 0.1
    d = cp.derivatives(s, 0.0, P, C, -1)
    m_sl = P.m_s - C.m_piston
    ddx = (-C.F_hold - P.b * 0.1) / (m_sl + P.m_p / 4.0)  # θ = 0: m_eff = m_sl + m_p/4
    assert d[1] == pytest.approx(ddx, rel=1e-12)
    fa = P.A_p * (s[4] - s[5])
    assert d[9] == pytest.approx((fa + C.F_hold) / C.m_piston - ddx, rel=1e-12)
    assert d[8] == 0.3
    dpa = pn.derivatives(np.r_[0.004, 0.4, s[2:8]], 0.0, P)[4]
    assert d[4] == pytest.approx(dpa, rel=1e-12)


def test_the_coupling_force_holding_is_f_a_minus_the_pistons_inertia():
    s = np.r_[pn.initial_state(P), 0.0, 0.0]
    s[4] += 1e5
    fa = P.A_p * 1e5
    ddx = pn.derivatives(s[:8], 0.0, P)[1]
    assert cp.coupling_force(s, 0.0, P, C) == pytest.approx(fa - C.m_piston * ddx, rel=1e-12)
    assert 0.0 < cp.coupling_force(s, 0.0, P, C) < fa


def test_the_zagreb_rig_has_its_sourced_coupling():
    c = COUPLINGS["zagreb-fsb"]
    assert c.F_hold == 137.0
    assert "137" in COUPLING_SOURCES["zagreb-fsb"]["F_hold"]
    assert "assumption" in COUPLING_SOURCES["zagreb-fsb"]["m_piston"]
    c.check(PARAMETER_SETS["zagreb-fsb"])
    # the supply cannot make the holding force: A_p (p_s − p_0) = 106 N < 137 N
    assert PARAMETER_SETS["zagreb-fsb"].force_limit < c.F_hold
    assert set(c.fmu_parameters()) == {"F_hold", "m_piston"}


@pytest.mark.parametrize("kw", [{"F_hold": 0.0}, {"F_hold": -3.0}, {"F_hold": float("nan")},
                                {"F_hold": 137.0, "m_piston": 0.0}, {"F_hold": True}])
def test_bad_coupling_parameters_are_named_errors(kw):
    with pytest.raises(ParameterError, match="magnetic coupling"):
        cp.MagneticCoupling(**kw)


def test_a_piston_heavier_than_the_moving_mass_is_an_error():
    with pytest.raises(ParameterError, match="m_piston"):
        cp.MagneticCoupling(F_hold=137.0, m_piston=1.0).check(P)
    with pytest.raises(ValueError, match="slip"):
        cp.derivatives(np.zeros(10) + 5e5, 0.0, P, C, 2)
