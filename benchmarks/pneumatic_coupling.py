"""What the rodless cylinder's magnetic coupling changes (README "The pneumatic actuator",
docs/pneumatic-model.md "The magnetic coupling"): measured on the plant FMU.

1. A held slider (pushed against the −x stop by 150 N, static friction) and the valve
   opened towards +x at 1 V/s, with the Zagreb rig's coupling (F_hold 137 N, m_piston
   50 g) on the paper set (10 bar: the cylinder can make 162 N) and on the Zagreb set
   (7 bar: 106 N): the force at which it lets go, and where the piston is 50 ms later.
2. The study's balancing runs on the pneumatic actuator (benchmarks/pneumatic_study.py's
   cases, rigid coupling): the largest force a holding coupling would have carried,
   max |F_a − m_piston ẍ| (ẍ by central differences of the 1 ms samples of ẋ), against
   the 137 N.

    PYTHONPATH=src .venv/bin/python benchmarks/pneumatic_coupling.py

Prints markdown tables of what it measured (a few seconds).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import fmpy
import numpy as np
from fmpy.fmi2 import FMU2Slave

from pendhil.cosim.master import run_scenario
from pendhil.fmu import fmu_path
from pendhil.plant import PARAMETER_SETS
from pendhil.plant.sets import COUPLINGS
from pendhil.scenario import parse_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from pneumatic_study import cases  # noqa: E402  (the study's runs, one definition)

COUPLING = COUPLINGS["zagreb-fsb"]
FMU_ENUMS = {"friction": ("off", "viscous", "stribeck"), "td_coupling": ("cart", "consistent"),
             "actuator": ("paper", "pneumatic")}


def push(set_name: str) -> dict[str, Any]:
    """The held-slider ramp of item 1 on one parameter set."""
    path = str(fmu_path())
    md = fmpy.read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                  modelIdentifier="PneumaticPendulum", instanceName="push")
    f.instantiate()
    f.setupExperiment(startTime=0.0)
    p = PARAMETER_SETS[set_name].replace(friction="stribeck")
    for name, value in {**p.as_dict(), **COUPLING.fmu_parameters()}.items():
        if name in FMU_ENUMS:
            f.setInteger([vr[name]], [FMU_ENUMS[name].index(value)])
        else:
            f.setReal([vr[name]], [float(value)])
    f.setReal([vr["x"]], [-p.stroke])
    f.enterInitializationMode()
    f.exitInitializationMode()
    h, t, fa_max, let_go = 1e-4, 0.0, 0.0, None
    out: dict[str, Any] = {"set": set_name, "F_max": p.force_limit}
    for k in range(int(8.0 / h)):
        f.setReal([vr["u"], vr["F_dist"]], [min(p.u_max, 1.0 * t), -150.0])
        f.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t += h
        fa = f.getReal([vr["F_a"]])[0]
        fa_max = max(fa_max, fa)
        if let_go is None and f.getInteger([vr["decoupled"]])[0]:
            let_go = (t, fa)
        if let_go is not None and t >= let_go[0] + 0.05:
            break
        del k
    out["fa_max"] = fa_max
    if let_go is not None:
        x, d = f.getReal([vr["x"], vr["coupling_offset"]])
        out.update(t_let_go=let_go[0], F_a_let_go=let_go[1], x=x, offset=d)
    f.terminate()
    f.freeInstance()
    return out


def balancing() -> list[dict[str, Any]]:
    rows = []
    for design, label, table in cases():
        if not label.startswith("pneumatic"):
            continue
        res = run_scenario(parse_scenario(table, name=f"{design} / {label}"), record=False)[0]
        p = PARAMETER_SETS["zagreb-fsb" if "zagreb" in label else "paper"]
        fa = p.A_p * (res.outputs[:, 6] - res.outputs[:, 7])
        acc = np.gradient(res.X[:, 1], res.t)
        fk = fa - COUPLING.m_piston * acc
        rows.append({"design": design, "plant": label, "status": res.status,
                     "fa": float(np.max(np.abs(fa))), "fk": float(np.max(np.abs(fk)))})
    return rows


def main() -> int:
    print(f"coupling: F_hold {COUPLING.F_hold:g} N, m_piston {COUPLING.m_piston:g} kg\n")
    print("| set | A_p (p_s − p_0), N | lets go at F_a, N | at t, s | 50 ms later: slider x, m"
          " | piston offset, mm |")
    print("|---|---|---|---|---|---|")
    for name in ("paper", "zagreb-fsb"):
        r = push(name)
        if "t_let_go" in r:
            print(f"| {name} | {r['F_max']:.1f} | {r['F_a_let_go']:.2f} | {r['t_let_go']:.4f} "
                  f"| {r['x']:.4f} | {1e3 * r['offset']:.2f} |")
        else:
            print(f"| {name} | {r['F_max']:.1f} | holds (max F_a {r['fa_max']:.2f}) | – | – "
                  "| – |")
    print("\n| design | plant | outcome | max abs F_a, N | max abs F_a − m_piston ẍ, N |")
    print("|---|---|---|---|---|")
    for r in balancing():
        print(f"| {r['design']} | {r['plant']} | {r['status']} | {r['fa']:.1f} | "
              f"{r['fk']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
