"""The plant FMU's pneumatic actuator against the numpy model written independently from
docs/pneumatic-model.md (plant/pneumatic.py, integrated with scipy's solve_ivp), and the
HIL path carrying the FMU's own chamber pressures to the controller."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from pendhil.can.contract import load_contract
from pendhil.cli import main
from pendhil.cosim import FmuPlant
from pendhil.cosim.rig import FmuRig, QuantisingSensors
from pendhil.log.mcap.reader import open_session
from pendhil.plant import PARAMETER_SETS, PendulumParams
from pendhil.plant import pneumatic as pn

DT = 1e-3


def _u(t: float) -> float:
    return 0.8 * math.sin(2 * math.pi * 3 * t)  # V: opens both ways, well inside ±5 V


@pytest.mark.parametrize("params", [
    PendulumParams(actuator="pneumatic", friction="viscous"),
    PendulumParams(actuator="pneumatic", friction="viscous", p_s=7e5, V_dead=2e-5,
                   C_valve=1.5e-8, leak=0.01, p_A_start=3e5, p_B_start=6e5),
], ids=["paper-set", "other-values"])
def test_fmu_open_loop_matches_the_numpy_model(params: PendulumParams) -> None:
    n = 300
    got = np.zeros((n, 6))
    with FmuPlant(params, start={"theta": 0.02}) as fmu:
        assert fmu.get("actuator") == 1
        for k in range(n):
            fmu.set_input(_u(k * DT))
            fmu.step(DT)
            o = fmu.outputs()
            got[k] = (o[0], o[1], o[2], o[6], o[7], fmu.get("F_a"))
    s = pn.initial_state(params, theta=0.02)
    want = np.zeros((n, 6))
    for k in range(n):  # the input held over each step, as the FMU's CS step holds it
        uk = _u(k * DT)
        sol = solve_ivp(lambda _t, y, uk=uk: pn.derivatives(y, uk, params), (k * DT, (k + 1) * DT),
                        s, method="DOP853", rtol=1e-11, atol=1e-12)
        s = sol.y[:, -1]
        want[k] = (s[0], s[1], s[2], s[4], s[5], pn.acting_force(s, params))
    assert np.max(np.abs(want[:, 0])) < params.stroke  # no end stop: the smooth branch
    assert np.ptp(want[:, 3]) > 1e5  # the pressures really moved (Pa)
    assert np.max(np.abs(got[:, 0] - want[:, 0])) < 1e-6      # x, m
    assert np.max(np.abs(got[:, 1] - want[:, 1])) < 1e-5      # ẋ, m/s
    assert np.max(np.abs(got[:, 2] - want[:, 2])) < 1e-6      # θ, rad
    assert np.max(np.abs(got[:, 3:5] - want[:, 3:5])) < 10.0  # p_A, p_B, Pa (of ~1e6)
    assert np.max(np.abs(got[:, 5] - want[:, 5])) < 5e-3      # F_a, N
    # the FMU's F_a is what its two pressures give (the loop measures it that way)
    assert np.allclose(got[:, 5], params.A_p * (got[:, 3] - got[:, 4]), rtol=0, atol=1e-9)


def test_paper_actuator_pressures_give_the_acting_force() -> None:
    p = PendulumParams()
    with FmuPlant(p, start={"theta": 0.01}) as fmu:
        for k in range(400):
            fmu.set_input(3.0 if k < 200 else -3.0)  # drives F into its limit
            fmu.step(DT)
            o = fmu.outputs()
            f_a = fmu.get("F_a")
            F, Fd = o[4], o[5]
            assert f_a == pytest.approx(max(-p.force_limit, min(p.force_limit, F + p.T_D * Fd)),
                                        abs=1e-9)
            assert p.A_p * (o[6] - o[7]) == pytest.approx(f_a, abs=1e-8)


def test_hil_lockstep_carries_the_chamber_pressures(tmp_path, capsys) -> None:
    rc = main(["hil", "--lockstep", "--scenario", "pneumatic", "--duration", "1",
               "--out", str(tmp_path), "--json"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    s = open_session(doc["log"])
    plant = s.topic("plant")
    frames = s.topic("can")
    c = load_contract()
    ia, ib = c.pressure.index["PressureA"], c.pressure.index["PressureB"]
    received = [(t, c.pressure.decode(bytes(d)))
                for t, i, rx, d in zip(frames["t"], frames["can_id"], frames["rx"],
                                       frames["data"], strict=True)
                if i == c.pressure.frame_id and rx]
    assert len(received) >= 900
    t_plant = np.asarray(plant["t"])
    q = 20.0  # Pa per count (the DBC's PressureA/B scale)
    for t, v in received:
        k = int(np.argmin(np.abs(t_plant - t)))
        assert abs(t_plant[k] - t) < 1e-9
        assert abs(v[ia] - plant["p_a"][k]) <= q / 2 + 1e-6
        assert abs(v[ib] - plant["p_b"][k]) <= q / 2 + 1e-6
    # the chamber states, not a reconstruction from a force state: they start at the
    # valve-at-null equilibrium (7.57 bar), not at the mean (p_s + p_0)/2 = 5.5 bar
    assert plant["p_a"][0] == pytest.approx(pn.null_pressure(PendulumParams()), rel=1e-9)
    assert np.ptp(plant["p_a"]) > 1e3


def test_generic_sensors_measure_the_acting_force() -> None:
    """The generic quantiser's F channel is F_a (the FMU's output), not the state F."""
    p = PendulumParams()
    with FmuPlant(p) as fmu:
        rig = FmuRig(fmu, sensors=QuantisingSensors((0.0, 0.0, 1e-3)))
        rig.write(1.0)
        worst_lead = 0.0
        for _ in range(50):
            fmu.step(DT)
            m = rig.read()
            assert m.F == pytest.approx(fmu.get("F_a"), abs=1e-3)
            worst_lead = max(worst_lead, abs(fmu.get("F_a") - fmu.outputs()[4]))
        assert worst_lead > 1.0  # N: the lead T_D·Ḟ is there to be missed


@pytest.mark.parametrize("name", list(PARAMETER_SETS))
def test_wire_pressure_range_covers_the_sets(name: str) -> None:
    """The DBC's PressureA/B carry p_0 … the virtual rig's over-pressure trip 1.05 p_s."""
    p = PARAMETER_SETS[name]
    c = load_contract()
    for sig in ("PressureA", "PressureB"):
        plan = c.pressure.signals[c.pressure.index[sig]]
        assert plan.minimum <= p.p_0 and plan.maximum >= 1.05 * p.p_s
