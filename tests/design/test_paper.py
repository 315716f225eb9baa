"""`pendhil paper --out DIR` through pendhil.cli.main: the errata the paper's own data
imply (DESIGN.md §3), the verdict rules, and the figure files."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

from pendhil.cli import main
from pendhil.paper.verdict import judge, judge_complex, resolution

VERDICTS = {"match", "rounding", "typo", "inconsistent"}


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    assert main(["paper", "--out", str(out)]) == 0
    doc = json.loads((out / "report.json").read_text())
    return out, doc


def row(doc, section_start, quantity, printed=None):
    hits = [r for r in doc["rows"] if r["section"].startswith(section_start)
            and r["quantity"] == quantity and (printed is None or r["printed"] == printed)]
    assert len(hits) == 1, (section_start, quantity, hits)
    return hits[0]


def test_report_files_and_rows(report):
    out, doc = report
    md = (out / "report.md").read_text()
    assert "| quantity | printed | recomputed | verdict | reason |" in md
    assert len(doc["rows"]) >= 80  # every printed number of Examples 1, 2 and Section V
    assert all(r["verdict"] in VERDICTS and r["reason"] for r in doc["rows"])
    assert sum(doc["counts"].values()) == len(doc["rows"])


def test_known_errata(report):
    _, doc = report
    assert row(doc, "Pendulum model", "A[6,6]")["verdict"] == "typo"
    assert row(doc, "Pendulum model", "A[6,6]")["recomputed"] == pytest.approx(-38.08)
    assert row(doc, "Example 1", "KI[2]")["verdict"] == "typo"
    assert row(doc, "Example 2", "added pole (text)")["recomputed"] == pytest.approx(-50.0)
    for i in (1, 2, 3):
        assert row(doc, "Example 2", f"Kp[{i}]")["verdict"] == "inconsistent"
    kp6 = row(doc, "Pendulum state-PI gains, added pole -50", "Kp[6]")
    assert kp6["verdict"] == "typo" and kp6["recomputed"] == pytest.approx(-3.7216e-5, rel=1e-3)
    for i in range(1, 7):
        assert row(doc, "Pendulum Ackermann", f"K[{i}]")["verdict"] in ("match", "rounding")
    for r in doc["rows"]:
        if r["quantity"] == "open-loop pole":
            assert r["verdict"] == "match", r
    # the printed 3-decimal gains do not stabilise the -20 design
    printed_loop = row(doc, "Pendulum state-PI gains, added pole -20",
                       "closed loop with the gains as printed: max Re(pole)")
    assert printed_loop["recomputed"] > 1.0 and "UNSTABLE" in printed_loop["reason"]
    # a contradicted claim must read as one to a reader scanning the verdicts (UX 12)
    assert printed_loop["verdict"] == "inconsistent" and "rounding" in printed_loop["reason"]


def test_comparison_numbers(report):
    control = pytest.importorskip("control")
    from pendhil.plant import linear_model

    _, doc = report
    c = doc["comparison"]
    A, B, _ = linear_model()
    K = np.asarray(control.acker(A, B, [-3 + 2j, -3 - 2j, -1 + 1.5j, -1 - 1.5j, -5, -5])).ravel()
    d = c["constant_input_disturbance"]["input_d_V"]
    # independent steady state of x' = (A − B K) x + B d
    xs = np.linalg.solve(A - B @ K[None, :], -B[:, 0] * d)
    assert c["constant_input_disturbance"]["ackermann_steady_x"][0] == pytest.approx(xs[0])
    assert abs(c["constant_input_disturbance"]["statepi-20_steady_x"][0]) < 1e-9
    assert "Ackermann" in c["statement"] and "state-PI" in c["statement"]
    for key in ("statepi-20", "ackermann", "statepi-50"):
        m = c["metrics"][key]
        assert m["residual_abs_x1_end_m"] < 0.01 * m["peak_abs_x1_after_jump_m"]


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_figures_written(report):
    out, doc = report
    names = set(doc["figures"].values())
    for f in ("fig1_example1.png", "fig2_example2.png", "fig6_statepi_-20.png",
              "fig7_ackermann.png", "fig8_statepi_-50.png"):
        assert f in names
        w, h = png_size(out / f)
        assert w > 400 and h > 300


def test_paper_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "x"
    f.write_text("")
    assert main(["paper", "--out", str(f)]) == 2
    assert "not a directory" in capsys.readouterr().err


# ---- the verdict rules --------------------------------------------------------------------

def test_resolution():
    assert resolution("3.198") == pytest.approx(1e-3)
    assert resolution("810.6814e3") == pytest.approx(0.1)
    assert resolution("9820") == 1.0


@pytest.mark.parametrize("printed, value, verdict", [
    ("0.001", 0.000579, "match"),
    ("-0.4772", -0.477243, "match"),
    ("3.198", 3.19704, "rounding"),
    ("-632.41", -632.46724, "typo"),
    ("-3.726", -3.7216e-5, "typo"),
    ("317.71", 315.0, "inconsistent"),
    ("-7.79", 3.5, "inconsistent"),
])
def test_judge(printed, value, verdict):
    assert judge(printed, value).verdict == verdict


def test_judge_with_alternative_and_complex():
    v = judge("142.136", 142.0643, 142.1360, "the printed A")
    assert v.verdict == "rounding" and "the printed A" in v.reason
    assert judge_complex("-19.0400+20.5299j", -19.04 + 20.52994j).verdict == "match"
    assert judge_complex("-19.0400-20.5299j", -19.04 - 20.6j).verdict != "match"
