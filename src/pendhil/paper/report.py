"""``pendhil paper``: recompute every printed number and figure of the paper.

:func:`build_rows` gives one :class:`Row` per printed quantity (printed value, our value,
verdict, reason); :func:`pendulum_comparison` the Ackermann-vs-state-PI numbers behind
Figs 6–8; :func:`write_report` writes ``report.md``, ``report.json`` and the PNGs.
Everything is recomputed from the appendix parameters (``pendhil.plant``) and the
paper's example matrices; where the paper evidently computed from its own rounded
4-decimal A matrix, that alternative is named in the reason.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import plots
from ..design import ackermann, augmented_matrix, frobenius, statepi_gains
from ..design.examples import PENDULUM_POLES, example1, example2, pendulum
from ..design.response import Response, statep_response, statepi_response
from ..jsonout import to_jsonable
from . import printed as P
from .verdict import Verdict, judge, judge_complex


@dataclass
class Row:
    """One printed quantity."""

    section: str
    quantity: str
    printed: str
    recomputed: Any
    verdict: str
    reason: str


@dataclass
class Report:
    rows: list[Row] = field(default_factory=list)
    comparison: dict[str, Any] = field(default_factory=dict)
    figures: dict[str, str] = field(default_factory=dict)

    def add(self, section: str, quantity: str, printed: str, value: Any, v: Verdict) -> None:
        self.rows.append(Row(section, quantity, printed, value, v.verdict, v.reason))


def _sorted_poles(p: NDArray[np.complex128]) -> NDArray[np.complex128]:
    return p[np.lexsort((-p.imag, -p.real))]


def _match_printed_poles(printed: tuple[str, ...], values: NDArray[np.complex128]
                         ) -> list[complex]:
    """Pair each printed pole with the nearest recomputed one (each used once)."""
    left = list(values)
    out = []
    for s in printed:
        z = complex(s)
        k = int(np.argmin([abs(v - z) for v in left]))
        out.append(complex(left.pop(k)))
    return out


def _pendulum_printed_model() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Section V's printed A (4 decimals) with A[6,6] = −38.08 (the typo corrected)."""
    A, b = P.printed_pendulum_matrix()
    A_ = np.array(A)
    A_[5, 5] = -38.08
    return A_, np.array(b).reshape(-1, 1)


def _add_open_loop_and_canonical(rep: Report, sec: str, A: np.ndarray, B: np.ndarray,
                                 printed_poles: tuple[str, ...],
                                 printed_last_row: Sequence[str]) -> None:
    """Rows for an example's printed open-loop poles and canonical last row (eq. 13)."""
    eig = np.linalg.eigvals(A).astype(complex)
    for s, z in zip(printed_poles, _match_printed_poles(printed_poles, eig), strict=True):
        rep.add(sec, "open-loop pole", s, z.real, judge(s, z.real))
    fr = frobenius(A, B)
    for i, s in enumerate(printed_last_row):
        rep.add(sec, f"canonical Ac last row [{i + 1}]", s, fr.last_row[i],
                judge(s, fr.last_row[i]))


def build_rows(rep: Report) -> None:
    """Fill ``rep.rows`` with every printed number of the paper."""
    # ---- Example 1
    ex1 = example1()
    sec = "Example 1"
    _add_open_loop_and_canonical(rep, sec, ex1.A, ex1.B, P.EX1_OPEN_LOOP,
                                 P.EX1_CANONICAL_LAST_ROW)
    r1 = statepi_gains(ex1.A, ex1.B, ex1.poles)
    for i, s in enumerate(P.EX1_DELTA_D):
        v = r1.desired_polynomial[i]
        rep.add(sec, f"Δd(s) coefficient α{i}", s, v, judge(s, v))
    for name, gains, printed in (("Kp", r1.Kp, P.EX1_KP), ("KI", r1.KI, P.EX1_KI)):
        for i, s in enumerate(printed):
            rep.add(sec, f"{name}[{i + 1}]", s, gains[i], judge(s, gains[i]))

    # ---- Example 2
    ex2 = example2()
    sec = "Example 2"
    _add_open_loop_and_canonical(rep, sec, ex2.A, ex2.B, P.EX2_OPEN_LOOP,
                                 P.EX2_CANONICAL_LAST_ROW)
    dd = np.array([float(x) for x in P.EX2_DELTA_D] + [1.0])
    roots = np.roots(dd[::-1])
    extra = float(np.real(roots[np.argmin(np.abs(roots + 50))]))
    rep.add(sec, "added pole (text)", P.EX2_TEXT_ADDED_POLE, extra,
            Verdict("typo", "the printed Δd(s) = (s² + 20s + 200)(s + 20)(s + 50): its fourth "
                    f"root is {extra:.6g}, not −100; the gains use −50"))
    r2 = statepi_gains(ex2.A, ex2.B, ex2.poles)
    for i, s in enumerate(P.EX2_DELTA_D):
        v = r2.desired_polynomial[i]
        rep.add(sec, f"Δd(s) coefficient α{i}", s, v, judge(s, v))
    for i, s in enumerate(P.EX2_KI):
        v = judge(s, r2.KI[i])
        if v.verdict != "match":
            v = Verdict(v.verdict, v.reason + "; close to Theorem 1's KI, but Example 2's "
                        "printed gains as a set do not give the stated poles (see Kp)")
        rep.add(sec, f"KI[{i + 1}]", s, r2.KI[i], v)
    kp_p = np.array([float(s) for s in P.EX2_KP])
    ki_p = np.array([float(s) for s in P.EX2_KI])
    poles_p = _sorted_poles(np.linalg.eigvals(augmented_matrix(ex2.A, ex2.B, kp_p, ki_p))
                            .astype(complex))
    for i, s in enumerate(P.EX2_KP):
        v = judge(s, r2.Kp[i])
        if v.verdict == "inconsistent":
            v = Verdict("inconsistent", v.reason + "; the printed Kp and KI together place "
                        "the poles at " + ", ".join(f"{z:.4g}" for z in poles_p)
                        + " instead of −10 ± 10j, −20, −50")
        rep.add(sec, f"Kp[{i + 1}]", s, r2.Kp[i], v)

    # ---- Pendulum: model
    pl = pendulum()
    A, B = pl.A, pl.B
    Ap, Bp = _pendulum_printed_model()
    sec = "Pendulum model (eq. 24, Section V)"
    for (i, j), s in P.PENDULUM_A.items():
        val = A[i - 1, j - 1]
        v = judge(s, val)
        if (i, j) == (6, 6) and v.verdict != "match":
            v = Verdict("typo", "−2ζΩ0 = −2·0.68·28 = −38.08; the paper's own open-loop poles "
                        "−19.04 ± 20.53j and its canonical form need 38.08")
        rep.add(sec, f"A[{i},{j}]", s, val, v)
    rep.add(sec, "B[6] = K0 Ω0²", P.PENDULUM_B6, B[5, 0], judge(P.PENDULUM_B6, B[5, 0]))
    eig = np.linalg.eigvals(A).astype(complex)
    for s, z in zip(P.PENDULUM_OPEN_LOOP, _match_printed_poles(P.PENDULUM_OPEN_LOOP, eig),
                    strict=True):
        v = judge_complex(s, z) if "j" in s else judge(s, z.real)
        rep.add(sec, "open-loop pole", s, z if "j" in s else z.real, v)
    fr = frobenius(A, B)
    fr_p = frobenius(Ap, Bp)
    alt_name = "the same computation from the paper's printed 4-decimal A"
    for i, s in enumerate(P.PENDULUM_CANONICAL_LAST_ROW):
        rep.add(sec, f"canonical Ac last row [{i + 1}] (−a{i})", s, fr.last_row[i],
                judge(s, fr.last_row[i], fr_p.last_row[i], alt_name))

    # ---- Pendulum: gains
    for extra_pole in (-20, -50):
        sec = f"Pendulum state-PI gains, added pole {extra_pole}"
        poles = (*PENDULUM_POLES, complex(extra_pole))
        r = statepi_gains(A, B, poles)
        rp = statepi_gains(Ap, Bp, poles)
        for name, g, gp, pvals in (("Kp", r.Kp, rp.Kp, P.PENDULUM_KP[extra_pole]),
                                   ("KI", r.KI, rp.KI, P.PENDULUM_KI[extra_pole])):
            for i, s in enumerate(pvals):
                rep.add(sec, f"{name}[{i + 1}]", s, g[i], judge(s, g[i], gp[i], alt_name))
        kp_p = np.array([float(s) for s in P.PENDULUM_KP[extra_pole]])
        ki_p = np.array([float(s) for s in P.PENDULUM_KI[extra_pole]])
        if extra_pole == -50:
            kp_p[5] = -3.726e-5  # the exponent restored, as the design gives
        worst = float(np.max(np.linalg.eigvals(augmented_matrix(A, B, kp_p, ki_p)).real))
        worst_p = float(np.max(np.linalg.eigvals(augmented_matrix(Ap, Bp, kp_p, ki_p)).real))
        note = " (Kp[6] taken as −3.726e−5)" if extra_pole == -50 else ""
        rep.add(sec, "closed loop with the gains as printed: max Re(pole)",
                "stable (poles " + ", ".join(f"{z:g}" for z in poles) + ")", worst,
                Verdict("match" if worst < 0 else "inconsistent",
                        ("the 3-decimal gains still give a stable loop" if worst < 0 else
                         "the printed claim (stable) is contradicted, through rounding: "
                         "the gains as printed (3 decimals) make the loop UNSTABLE: max "
                         f"Re = {worst:+.3g} rad/s on our model, {worst_p:+.3g} on the "
                         "paper's printed A; the design is too sensitive for the printed "
                         "precision, use full-precision gains") + note))
    sec = "Pendulum Ackermann (u = −K x)"
    K = ackermann(A, B, PENDULUM_POLES)
    Kp_ = ackermann(Ap, Bp, PENDULUM_POLES)
    for i, s in enumerate(P.ACKERMANN_K):
        rep.add(sec, f"K[{i + 1}]", s, K[i], judge(s, K[i], Kp_[i], alt_name))


# ---- figures and the comparison -------------------------------------------------------

T_JUMP = 8.0
T_END = 16.0
DT = 0.005


def _metrics(r: Response, t_jump: float = T_JUMP) -> dict[str, Any]:
    after = r.t >= t_jump
    last = r.t >= r.t[-1] - 1.0
    x3 = np.abs(r.X[:, 2])
    above = np.nonzero(after & (x3 > 0.02))[0]
    settle = float(r.t[above[-1]] - t_jump) if above.size else 0.0
    return {
        "peak_abs_x1_after_jump_m": float(np.max(np.abs(r.X[after, 0]))),
        "peak_abs_u_after_jump_V": float(np.max(np.abs(r.u[after]))),
        "x3_settling_time_2pct_s": settle,
        "residual_max_abs_x_last_1s": [float(v) for v in np.max(np.abs(r.X[last]), axis=0)],
        "residual_abs_x1_end_m": float(abs(r.X[-1, 0])),
    }


def pendulum_comparison(out: Path | None, rep: Report) -> None:
    """Figs 6, 7, 8 on the linear model and the Ackermann/state-PI numbers."""
    pl = pendulum()
    A, B = pl.A, pl.B
    x0 = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])
    jumps = ((T_JUMP, 2, 1.0),)
    runs: dict[str, Response] = {}
    gains: dict[str, Any] = {}
    for extra_pole in (-20, -50):
        r = statepi_gains(A, B, (*PENDULUM_POLES, complex(extra_pole)))
        gains[f"statepi{extra_pole}"] = {"Kp": r.Kp, "KI": r.KI}
        runs[f"statepi{extra_pole}"] = statepi_response(A, B, r.Kp, r.KI, x0, t_end=T_END,
                                                        dt=DT, jumps=jumps)
    K = ackermann(A, B, PENDULUM_POLES)
    gains["ackermann"] = {"K": K}
    runs["ackermann"] = statep_response(A, B, K, x0, t_end=T_END, dt=DT, jumps=jumps)
    metrics = {k: _metrics(v) for k, v in runs.items()}
    # persistent disturbances: steady states in closed form
    d = 0.1
    b = B[:, 0]
    r20 = gains["statepi-20"]
    M_ack = A - np.outer(b, K)
    M_pi = augmented_matrix(A, B, r20["Kp"], r20["KI"])
    e3 = np.eye(6)[2]
    xs_ack = np.linalg.solve(M_ack, -b * d)
    zs = np.linalg.solve(M_pi, -np.r_[b, 0.0] * d)
    xs3_ack = np.linalg.solve(M_ack, -e3)
    zs3 = np.linalg.solve(M_pi, -np.r_[e3, 0.0])
    dist = {"input_d_V": d, "ackermann_steady_x": xs_ack, "statepi-20_steady_x": zs[:6],
            "statepi-20_steady_w": zs[6],
            "x3_rate_unit_step": {"ackermann_steady_x": xs3_ack,
                                  "statepi-20_steady_x": zs3[:6]}}
    m20, ma, m50 = metrics["statepi-20"], metrics["ackermann"], metrics["statepi-50"]
    ratio = {k: m["residual_abs_x1_end_m"] / m["peak_abs_x1_after_jump_m"]
             for k, m in metrics.items()}
    statement = (
        f"Paper's scenario (x0 = [0 0 0.01 0 0 0], x3 += 1 at {T_JUMP:g} s), linear model: "
        "both designs are asymptotically stable and share the slowest poles −1 ± 1.5j, so "
        "after the jump every state decays to zero in both; no steady-state error remains "
        f"with Ackermann. At {T_END:g} s the cart is at {ma['residual_abs_x1_end_m']:.3g} m "
        f"(Ackermann, {ratio['ackermann']:.2%} of its peak) vs "
        f"{m20['residual_abs_x1_end_m']:.3g} m (state-PI −20, {ratio['statepi-20']:.2%}) and "
        f"{m50['residual_abs_x1_end_m']:.3g} m (state-PI −50, {ratio['statepi-50']:.2%}): the "
        "paper's 'steady-state errors remain with Ackermann' and 'faster with state-PI' are "
        "not reproduced. Peak cart excursion after the jump "
        f"{m20['peak_abs_x1_after_jump_m']:.3g} / {ma['peak_abs_x1_after_jump_m']:.3g} / "
        f"{m50['peak_abs_x1_after_jump_m']:.3g} m, θ settling (2 % of 1 rad) "
        f"{m20['x3_settling_time_2pct_s']:.2f} / {ma['x3_settling_time_2pct_s']:.2f} / "
        f"{m50['x3_settling_time_2pct_s']:.2f} s, peak |u| {m20['peak_abs_u_after_jump_V']:.3g}"
        f" / {ma['peak_abs_u_after_jump_V']:.3g} / {m50['peak_abs_u_after_jump_V']:.3g} V "
        "(state-PI −20 / Ackermann / state-PI −50; the linear model has no limits: a 1 rad "
        "jump is far outside the ±2.6 V force limit of the real actuator, so these numbers "
        "only scale the linear shape). Integral action pays off under a persistent "
        f"disturbance: a constant {d:g} V added to u leaves Ackermann with a steady cart "
        f"offset of {xs_ack[0]:.4g} m, the state-PI loop with {zs[0]:.1e} m (w → {zs[6]:.4g} V "
        "cancels it); a persistent unit disturbance on ẋ3 leaves the cart at "
        f"{xs3_ack[0]:.4g} m with Ackermann and {zs3[0]:.3g} m with state-PI: the scalar "
        "integrator w' = KI·x only forces KI·x → 0, which rejects disturbances entering "
        "through u but not every disturbance.")
    rep.comparison = {"x0": x0, "jump": {"t": T_JUMP, "state": 3, "delta": 1.0},
                      "t_end": T_END, "dt": DT, "gains": gains, "metrics": metrics,
                      "constant_input_disturbance": dist, "statement": statement}
    if out is None:
        return
    ev = ((T_JUMP, "x3 += 1"),)
    zoom = (0.0, T_JUMP)  # the answer to θ0 = 0.01, invisible next to the 1 rad jump
    specs = (("fig6_statepi_-20.png", "statepi-20",
              "Fig. 6 (linear model): state-PI, added pole −20"),
             ("fig7_ackermann.png", "ackermann", "Fig. 7 (linear model): Ackermann state-P"),
             ("fig8_statepi_-50.png", "statepi-50",
              "Fig. 8 (linear model): state-PI, added pole −50"))
    for fname, key, title in specs:
        rr = runs[key]
        rep.figures[key] = str(plots.plot_response(rr.t, rr.X, rr.u, out / fname, title=title,
                                                   events=ev, zoom=zoom))
    rr, ra = runs["statepi-20"], runs["ackermann"]
    rep.figures["compare"] = str(plots.plot_response(
        rr.t, rr.X, rr.u, out / "fig6_vs_fig7.png", events=ev, label="state-PI −20",
        overlays=[("Ackermann", ra.t, ra.X, ra.u)], zoom=zoom,
        title="State-PI (−20) vs Ackermann, linear model"))


def example_figures(out: Path, rep: Report) -> None:
    """Figs 1 and 2: the examples with their recomputed Theorem-1 gains."""
    for fname, plant, x0, t_end, title in (
        ("fig1_example1.png", example1(), [0.1, 0.0], 3.0,
         "Fig. 1: Example 1, state-PI (Theorem 1)"),
        ("fig2_example2.png", example2(), [0.005, 0.0, 0.0], 1.0,
         "Fig. 2: Example 2, state-PI (Theorem 1, added pole −50)"),
    ):
        r = statepi_gains(plant.A, plant.B, plant.poles)
        resp = statepi_response(plant.A, plant.B, r.Kp, r.KI, x0, t_end=t_end, dt=t_end / 1500)
        rep.figures[plant.name] = str(plots.plot_response(resp.t, resp.X, resp.u, out / fname,
                                                          title=title))


def build_report(out: Path | None = None) -> Report:
    """All rows, the comparison and (when ``out`` is given) the figures."""
    rep = Report()
    build_rows(rep)
    pendulum_comparison(out, rep)
    if out is not None:
        example_figures(out, rep)
    return rep


def _cell(v: Any) -> str:
    if isinstance(v, complex):
        return f"{v.real:.6g}{v.imag:+.6g}j"
    if isinstance(v, (float, np.floating)):
        return f"{float(v):.6g}"
    return str(v)


def write_report(out: Path) -> Report:
    """Write ``out/report.md``, ``out/report.json`` and the figures; return the report."""
    out.mkdir(parents=True, exist_ok=True)
    rep = build_report(out)
    counts: dict[str, int] = {}
    for r in rep.rows:
        counts[r.verdict] = counts.get(r.verdict, 0) + 1
    doc = {"rows": [asdict(r) for r in rep.rows], "counts": counts,
           "comparison": rep.comparison,
           "figures": {k: Path(v).name for k, v in rep.figures.items()}}
    (out / "report.json").write_text(json.dumps(to_jsonable(doc), indent=2, allow_nan=False)
                                     + "\n", encoding="utf-8")
    lines = ["# The paper's numbers, recomputed", "",
             "Wiboonjaroen & Sujitjorn, *Stabilization of an Inverted Pendulum System via "
             "State-PI Feedback*. Generated by `pendhil paper`; every value recomputed from "
             "the appendix parameters (`pendhil.plant`) and the examples' matrices.", "",
             "Verdicts: **match** (to the printed precision), **rounding** (a few units in "
             "the last digit, or what the paper's own rounded 4-decimal A gives), **typo** "
             "(digit or exponent slip), **inconsistent** (does not follow from the paper's "
             "data).", "",
             "Totals: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), ""]
    section = None
    for r in rep.rows:
        if r.section != section:
            section = r.section
            lines += ["", f"## {section}", "",
                      "| quantity | printed | recomputed | verdict | reason |",
                      "|---|---|---|---|---|"]
        lines.append(f"| {r.quantity} | {r.printed} | {_cell(r.recomputed)} | {r.verdict} | "
                     f"{r.reason} |")
    c = rep.comparison
    lines += ["", "## Figures 6–8 on the linear model: Ackermann vs state-PI", "",
              c["statement"], "",
              "| run | peak abs x1 after jump (m) | θ settling 2 % (s) | peak abs u (V) | "
              "abs x1 at end (m) |", "|---|---|---|---|---|"]
    for k, m in c["metrics"].items():
        lines.append(f"| {k} | {m['peak_abs_x1_after_jump_m']:.4g} | "
                     f"{m['x3_settling_time_2pct_s']:.3g} | {m['peak_abs_u_after_jump_V']:.4g} | "
                     f"{m['residual_abs_x1_end_m']:.2e} |")
    lines += ["", "Full-precision gains used for the figures:", ""]
    for k, g in c["gains"].items():
        for name, vec in g.items():
            lines.append(f"- {k} {name} = [" + ", ".join(repr(float(x)) for x in vec) + "]")
    lines += ["", "## Figures", ""]
    for k, v in rep.figures.items():
        lines.append(f"- {k}: ![{k}]({Path(v).name})")
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return rep
