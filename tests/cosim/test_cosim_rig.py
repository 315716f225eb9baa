"""FmuRig and its sensor model: quantisation, noise level, the applied (force-limited)
command, the safe state."""

from __future__ import annotations

import statistics

import pytest

from pendhil.cosim.plant import FmuPlant
from pendhil.cosim.rig import FmuRig, QuantisingSensors
from pendhil.plant import PendulumParams


def test_quantisation_is_exact_multiples_of_the_step():
    s = QuantisingSensors(resolution=(1e-5, 0.001, 0.5))
    x, th, F = s.measure(0.1234567, -0.0123456, 12.26)
    assert x == pytest.approx(0.12346, abs=1e-15)
    assert th == pytest.approx(-0.012, abs=1e-15)
    assert F == pytest.approx(12.5, abs=1e-15)


def test_noise_has_the_stated_standard_deviation_and_is_seeded():
    a = QuantisingSensors(noise=(0.0, 0.0, 0.3), seed=7)
    b = QuantisingSensors(noise=(0.0, 0.0, 0.3), seed=7)
    ys = [a.measure(0.0, 0.0, 5.0) for _ in range(20000)]
    assert ys[:50] == [b.measure(0.0, 0.0, 5.0) for _ in range(50)]
    F = [y[2] for y in ys]
    assert statistics.fmean(F) == pytest.approx(5.0, abs=0.01)
    assert statistics.pstdev(F) == pytest.approx(0.3, rel=0.03)
    assert all(y[0] == 0.0 and y[1] == 0.0 for y in ys)


def test_rig_reads_true_state_and_applies_the_command():
    p = PendulumParams(friction="viscous")
    with FmuPlant(p, start={"theta": 0.01}) as plant:
        rig = FmuRig(plant)
        m = rig.read()
        assert (m.t, m.x, m.theta, m.F, m.valid) == (0.0, 0.0, 0.01, 0.0, True)
        assert m.state == (0.0, 0.0, 0.01, 0.0, 0.0, 0.0)
        rig.write(1.0)
        for _ in range(500):
            plant.step(1e-3)
        m = rig.read()
        assert m.t == pytest.approx(0.5)
        assert m.F > 40.0  # u = 1 V drives the force towards K0·u = 62.1 N
        rig.safe()
        rig.write(2.0)  # ignored in the safe state
        assert rig.u == 0.0
        assert FmuRig(plant, full_state=False).read().state is None
        # no allocation per step: read() updates the rig's one Measurement in place
        assert rig.read() is m and m.t == pytest.approx(0.5)


def test_applied_reports_the_force_limited_command():
    p = PendulumParams(friction="viscous", stroke=10.0)
    with FmuPlant(p) as plant:
        rig = FmuRig(plant, track_force=True)
        rig.write(4.0)  # steady force would be 248 N > the 162 N limit
        assert rig.applied() == 4.0  # the force has not reached the limit yet
        for _ in range(300):
            plant.step(1e-3)
        assert plant.outputs()[4] == pytest.approx(p.force_limit)
        assert rig.applied() == pytest.approx(p.u_force_limit)
        rig.write(1.0)  # within the limit: applied as commanded
        assert rig.applied() == 1.0
    assert not hasattr(FmuRig.__new__(FmuRig), "applied")


def test_wire_sensors_decode_like_the_dbc():
    """The co-simulation's wire sensor model gives what a controller decodes from the DBC
    frames (cantools encode → decode as the oracle), F = A_p (p_A − p_B) from the two
    decoded pressures."""
    import random

    import cantools

    from pendhil.can.contract import dbc_path
    from pendhil.cosim.rig import WireSensors

    db = cantools.database.load_file(str(dbc_path()))
    enc, pres = db.get_message_by_name("Encoder"), db.get_message_by_name("Pressure")
    p = PendulumParams()
    w = WireSensors(p)
    rng = random.Random(3)
    for _ in range(200):
        x, th = rng.uniform(-0.25, 0.25), rng.uniform(-0.6, 0.6)
        pa, pb = rng.uniform(p.p_0, p.p_s), rng.uniform(p.p_0, p.p_s)
        o = (x, 0.0, th, 0.0, p.A_p * (pa - pb), 0.0, pa, pb, 0.0)
        de = enc.decode(enc.encode({"Encoder_CRC": 0, "Encoder_Counter": 0,
                                    "PositionValid": 1, "AngleValid": 1, "Position": x,
                                    "Angle": th, "Encoder_SampleTime": 0}, strict=False))
        dp = pres.decode(pres.encode({"Pressure_CRC": 0, "Pressure_Counter": 0,
                                      "PressureAValid": 1, "PressureBValid": 1,
                                      "SupplyValid": 1, "PressureA": pa, "PressureB": pb,
                                      "Supply": p.p_s, "Pressure_SampleTime": 0},
                                     strict=False))
        mx, mth, mF = w.measure_outputs(o, float("nan"))  # F from the pressures
        assert mx == pytest.approx(de["Position"], abs=1e-12)
        assert mth == pytest.approx(de["Angle"], abs=1e-12)
        assert mF == pytest.approx(p.A_p * (dp["PressureA"] - dp["PressureB"]), abs=1e-9)
