"""The force that acts on the slider, F_a = F + T_D·Ḟ, is limited to A_p (p_s − p_0).

F_a is recovered from the FMU's own acceleration der(x_dot) by inverting the slider
equation (friction off, no disturbance): N_x = m_eff·ẍ = F_a + m_p L θ̇² sinθ
− (3/(4L)) cosθ (m_p g L sinθ). Before the correction F_a reached 183 N at u = 2.6 V and
304 N at 5 V against 162 N.
"""

from __future__ import annotations

import math

import pytest

from pendhil.cosim.plant import FmuPlant
from pendhil.plant import PendulumParams


@pytest.mark.parametrize("coupling", ["cart", "consistent"])
@pytest.mark.parametrize("u", [2.6, 5.0, -5.0])
def test_acting_force_stays_within_the_supply_limit(u: float, coupling: str) -> None:
    p = PendulumParams(friction="off", td_coupling=coupling, stroke=100.0)  # no end stop
    f_max = p.A_p * (p.p_s - p.p_0)
    peak = 0.0
    prev = None
    jump = 0.0
    with FmuPlant(p) as plant:
        plant.set_input(u)
        for _ in range(150):  # 0.15 s: F_a, then F reach their limits
            plant.step(0.001)
            th, w = plant.last[2], plant.last[3]
            acc = plant.get("der(x_dot)")
            m_eff = p.m_s + p.m_p * (1.0 - 0.75 * math.cos(th) ** 2)
            n_x = m_eff * acc
            f_a = (n_x - p.m_p * p.L * w * w * math.sin(th)
                   + 0.75 * math.cos(th) * p.m_p * p.g * math.sin(th))
            peak = max(peak, abs(f_a))
            if prev is not None:
                jump = max(jump, abs(f_a - prev))
            prev = f_a
        if abs(u) * p.K_0 > f_max:  # F at its own limit too (2.6 V: F settles at 161.5 N)
            assert abs(plant.last[4]) == pytest.approx(f_max, rel=1e-9)
    assert peak <= f_max * (1.0 + 1e-9)
    assert peak >= f_max * (1.0 - 1e-6)  # the limit is reached, not avoided
    assert jump < 0.1 * f_max  # no step of F_a when F reaches its limit (old: 140 N)
