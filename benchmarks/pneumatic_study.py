"""The pneumatic study (README "The pneumatic actuator"): its figures and numbers.

1. The paper's design and our integrate:0 design, each on the paper actuator (eq. 22, the
   paper's cart coupling and the consistent one) and on the pneumatic actuator
   (docs/pneumatic-model.md): balanced or not, travel, chamber pressures, valve effort,
   and the linearised closed loop (plant linearisation + Kalman filter + state-PI block,
   discrete at Ts) — its largest |z| and the dominant pole ln(z)/Ts.
   The paper design is the same gains everywhere (the `pneumatic-paper-gains` scenario's,
   designed on the appendix's eq. 24, cart coupling); ours is designed from the plant in
   use (the `pneumatic` scenario's settings; on the paper actuator eq. 24 of that plant).
   The pneumatic rows: the paper parameter set, and the published Zagreb-FSB rig's set.
   Both from θ0 = 0.01 rad with the `pneumatic` scenario's 3 mN·m torque pulse at 4 s,
   8 s. Figure: docs/pneumatic-study.png.
2. The sweeps sweeps/pneumatic.toml (design on the nominal plant) and
   sweeps/pneumatic-actual.toml (design on each run's plant), run with ``pendhil sweep``.
   Figure: docs/pneumatic-sweep.png.

    PYTHONPATH=src .venv/bin/python benchmarks/pneumatic_study.py [--out docs] [--no-sweep]

Prints markdown tables of what it measured.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pendhil.control.estimator import discretize, measurement_matrix
from pendhil.cosim.master import run_scenario
from pendhil.plant import closed_form, fitted_form, linear_model
from pendhil.plant import pneumatic as pn
from pendhil.scenario import build_run, parse_scenario

ROOT = Path(__file__).resolve().parents[1]


def _scenario_table(name: str) -> dict[str, Any]:
    text = resources.files("pendhil.scenario").joinpath(f"scenarios/{name}.toml").read_text()
    data = tomllib.loads(text)
    data.pop("runs", None)
    return data


def cases() -> list[tuple[str, str, dict[str, Any]]]:
    """(design, plant label, scenario table) of the six study runs."""
    paper = _scenario_table("pneumatic-paper-gains")
    ours = _scenario_table("pneumatic")
    # the paper design: its gains, fixed (as designed on the appendix's eq. 24, cart)
    sc = parse_scenario(paper, name="paper-gains")
    b = build_run(sc, sc.runs[0])
    fixed = {**paper["controller"], "Kp": b.gains["Kp"], "KI": b.gains["KI"]}
    for k in ("poles", "member", "design"):
        fixed.pop(k, None)
    out = []
    for design, table, ctl in (("paper", paper, fixed), ("integrate:0", ours,
                                                         ours["controller"])):
        for label, plant in (("paper actuator, cart coupling",
                              {"actuator": "paper", "td_coupling": "cart"}),
                             ("paper actuator, consistent coupling",
                              {"actuator": "paper", "td_coupling": "consistent"}),
                             ("pneumatic actuator", {"actuator": "pneumatic"}),
                             ("pneumatic actuator, zagreb-fsb set",
                              {"set": "zagreb-fsb", "actuator": "pneumatic"})):
            t = {**table, "plant": {**table["plant"], **plant}, "controller": ctl,
                 "duration": ours["duration"], "disturbances": ours["disturbances"]}
            out.append((design, label, t))
    return out


def loop_spectrum(built: Any) -> tuple[float, complex]:
    """Largest |z| of the linearised discrete closed loop and ln(z)/Ts of that pole.

    State (z_k, x̂_{k−1}, u_{k−1}, w_k): plant z (the pneumatic linearisation, 8 states,
    or eq. 24), the estimator x̂_k = Φ x̂_{k−1} + Γ u_{k−1} + M C z_k, the block
    u_k = Kp x̂_k + w_k, w_{k+1} = w_k + Ts KI x̂_k, z_{k+1} = Ad z_k + Bd u_k (no limits)."""
    p, ts = built.run.plant, built.ts
    if p.actuator == "pneumatic":
        A, B, C = pn.linearize(p)
    else:
        A, B, _ = linear_model(p)
        C = measurement_matrix(p)
    Ad, Bd = discretize(A, B, ts)
    n = A.shape[0]
    est = built.estimator
    phi, gam, m = np.array(est.phi_rows), np.array(est.gamma), np.array(est.m_rows)
    Kp, KI = np.asarray(built.block.Kp), np.asarray(built.block.KI)
    N = n + 8
    X = np.zeros((6, N))
    X[:, :n], X[:, n:n + 6], X[:, n + 6] = m @ C, phi, gam
    U = Kp @ X
    U[n + 7] += 1.0
    W = ts * KI @ X
    W[n + 7] += 1.0
    T = np.zeros((N, N))
    T[:n] = Ad @ np.eye(n, N) + np.outer(Bd[:, 0], U)
    T[n:n + 6], T[n + 6], T[n + 7] = X, U, W
    ev = np.linalg.eigvals(T)
    i = int(np.argmax(np.abs(ev)))
    return float(abs(ev[i])), complex(np.log(ev[i]) / ts)


def study(out: Path) -> list[dict[str, Any]]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows: list[dict[str, Any]] = []
    traces = {}
    for design, label, table in cases():
        sc = parse_scenario(table, name=f"{design} / {label}")
        built = build_run(sc, sc.runs[0])
        radius, pole = loop_spectrum(built)
        res = run_scenario(sc, record=False)[0]
        mt = res.metrics
        pa, pb = res.outputs[:, 6], res.outputs[:, 7]
        rows.append({"design": design, "plant": label, "status": res.status,
                     "balanced": bool(mt.get("balanced")), "fell_at": mt.get("fell_at"),
                     "max_abs_theta": mt["max_abs_theta"], "max_abs_x": mt["max_abs_x"],
                     "p_A": (float(pa.min()), float(pa.max())),
                     "p_B": (float(pb.min()), float(pb.max())),
                     "max_abs_u": mt["max_abs_u"], "rms_du": mt["rms_du"],
                     "loop_radius": radius, "loop_pole": pole})
        traces[(design, label)] = res
    fig, axes = plt.subplots(4, 2, figsize=(11, 10), sharex=True)
    shown = ("paper actuator, consistent coupling", "pneumatic actuator")
    colors = {"paper actuator, consistent coupling": "tab:blue",
              "pneumatic actuator": "tab:red"}
    for j, design in enumerate(("paper", "integrate:0")):
        for label in shown:
            r = traces[(design, label)]
            t, c = r.t, colors[label]
            keep = t <= 3.0
            axes[0, j].plot(t[keep], r.X[keep, 2], c, label=label)
            axes[1, j].plot(t[keep], 1e3 * r.X[keep, 0], c)
            axes[2, j].plot(t[keep], r.outputs[keep, 6] / 1e5, c, ls="-")
            axes[2, j].plot(t[keep], r.outputs[keep, 7] / 1e5, c, ls="--")
            axes[3, j].plot(t[keep], r.u[keep], c, lw=0.8)
        axes[0, j].set_title("the paper design" if design == "paper"
                             else "our integrate:0 design")
        axes[0, j].set_ylim(-0.55, 0.55)
    axes[0, 0].legend(fontsize=8, loc="lower left")
    for ax, lab in zip(axes[:, 0], ("θ, rad", "x, mm", "p_A (—), p_B (--), bar abs",
                                    "u, V"), strict=True):
        ax.set_ylabel(lab)
    for ax in axes[-1]:
        ax.set_xlabel("t, s")
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    fig.suptitle("paper actuator (eq. 22, consistent coupling) vs pneumatic actuator; "
                 "θ0 = 0.01 rad, first 3 s")
    fig.tight_layout()
    fig.savefig(out / "pneumatic-study.png", dpi=90)
    plt.close(fig)
    return rows


def sweeps(out: Path) -> dict[str, list[dict[str, Any]]]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyarrow.parquet as pq

    tables: dict[str, list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("pneumatic", "pneumatic-actual"):
            cmd = [sys.executable, "-m", "pendhil", "sweep", str(ROOT / "sweeps" / f"{name}.toml"),
                   "--out", tmp, "--workers", "2", "--quiet", "--no-plot", "--json"]
            doc = json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                            text=True).stdout)
            tables[name] = pq.read_table(doc["results"]).to_pylist()
    p_s = sorted({r["plant.p_s"] for r in tables["pneumatic"]})
    v_d = sorted({r["plant.V_dead"] for r in tables["pneumatic"]})
    c_v = sorted({r["plant.C_valve"] for r in tables["pneumatic"]})
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5), sharex=True, sharey=True)
    for i, name in enumerate(("pneumatic", "pneumatic-actual")):
        for j, fr in enumerate(("viscous", "stribeck")):
            ax = axes[i, j]
            grid = np.full((len(v_d) * len(c_v), len(p_s)), np.nan)
            text = {}
            for r in tables[name]:
                if r["plant.friction"] != fr:
                    continue
                y = v_d.index(r["plant.V_dead"]) * len(c_v) + c_v.index(r["plant.C_valve"])
                x = p_s.index(r["plant.p_s"])
                grid[y, x] = 1.0 if r["balanced"] else 0.0
                text[(y, x)] = (f"{r['max_abs_theta']:.3f}" if r["balanced"]
                                else f"fell {r['fell_at']:.2f} s")
            ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto", origin="lower")
            for (y, x), s in text.items():
                ax.text(x, y, s, ha="center", va="center", fontsize=7)
            n_ok = int(np.nansum(grid))
            design = ("the nominal plant" if name == "pneumatic" else "each run's own plant")
            ax.set_title(f"designed on {design}, {fr} friction: {n_ok}/{grid.size} "
                         "balanced", fontsize=9)
            ax.set_xticks(range(len(p_s)), [f"{v / 1e5:g}" for v in p_s])
            ax.set_yticks(range(len(v_d) * len(c_v)),
                          [f"{v * 1e6:g} cm³, {c / 2.75e-8:g}×C" for v in v_d for c in c_v],
                          fontsize=7)
            for k in range(1, len(v_d)):
                ax.axhline(k * len(c_v) - 0.5, color="k", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("supply pressure p_s, bar abs")
    for ax in axes[:, 0]:
        ax.set_ylabel("dead volume per chamber, valve conductance")
    fig.suptitle("the `pneumatic` loop over supply, dead volume, valve conductance and "
                 "friction (cell: max |θ| in rad when balanced, else when it fell)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "pneumatic-sweep.png", dpi=90)
    plt.close(fig)
    return tables


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs")
    ap.add_argument("--no-sweep", action="store_true")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    p = parse_scenario(_scenario_table("pneumatic"), name="pneumatic").runs[0].plant
    c, f = closed_form(p), fitted_form(p)
    print("| form | K0 N/V | Ω0 rad/s | ζ | T_D s | max rel. error of F_a/u, 0.1–100 rad/s |")
    print("|---|---|---|---|---|---|")
    print(f"| paper (appendix) | {p.K_0:g} | {p.Omega_0:g} | {p.zeta:g} | {p.T_D:g} | |")
    for name, x in (("closed form", c), ("fit", f)):
        print(f"| {name} | {x.K_0:.4g} | {x.Omega_0:.4g} | {x.zeta:.4g} | {x.T_D:.4g} | "
              f"{x.max_rel_error:.3g} |")
    print()
    rows = study(args.out)
    print("| design | plant | outcome | max abs θ, rad | max abs x, mm | p_A, bar | p_B, bar "
          "| max abs u, V | rms Δu, mV | linear loop: max abs z (dominant pole, 1/s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        outcome = "balanced" if r["balanced"] else f"fell at {r['fell_at']:.3f} s"
        pole = r["loop_pole"]
        ptxt = (f"{pole.real:+.3g}" if abs(pole.imag) < 1e-9
                else f"{pole.real:+.3g}±{abs(pole.imag):.3g}j")
        print(f"| {r['design']} | {r['plant']} | {outcome} | {r['max_abs_theta']:.4f} | "
              f"{1e3 * r['max_abs_x']:.1f} | {r['p_A'][0] / 1e5:.2f}–{r['p_A'][1] / 1e5:.2f} | "
              f"{r['p_B'][0] / 1e5:.2f}–{r['p_B'][1] / 1e5:.2f} | {r['max_abs_u']:.3f} | "
              f"{1e3 * r['rms_du']:.1f} | {r['loop_radius']:.5f} ({ptxt}) |")
    if args.no_sweep:
        return 0
    tables = sweeps(args.out)
    print()
    for name, rows_ in tables.items():
        for fr in ("viscous", "stribeck"):
            sel = [r for r in rows_ if r["plant.friction"] == fr]
            print(f"{name}, {fr}: {sum(r['balanced'] for r in sel)}/{len(sel)} balanced")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
