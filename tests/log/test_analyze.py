"""pendhil analyze and pendhil log on sessions with hand-built, known signals."""

from __future__ import annotations

import json

import numpy as np
import pytest

from pendhil import cli
from pendhil.log import Recorder
from pendhil.loop import FLAG_SATURATED

DT = 1e-3
KICK = 2.0


def _session(tmp_path, scenario="known", *, plant=True, slope=1.0):
    """θ: 0.05 rad falling linearly to 0 over 1/slope s from t = 0; a kick at t = 2 s
    raises θ to 0.02, falling to 0 over 0.5 s. u = 10 θ, flagged saturated above 0.3 V."""
    t = np.arange(0, 6, DT)
    theta = 0.05 * np.clip(1 - slope * t, 0, 1) + np.where(
        t >= KICK, 0.02 * np.clip(1 - (t - KICK) / 0.5, 0, 1), 0.0)
    u = 10 * theta
    lateness = (np.arange(len(t)) % 100) * 1e-6  # 0..99 µs
    rec = Recorder.create(tmp_path, scenario=scenario, writer="thread",
                          metadata={"plant": {"u_max": 5.0, "stroke": 0.25}})
    for k, tk in enumerate(t):
        tk = float(tk)
        if plant:
            rec.plant(tk, 0.0, 0.0, float(theta[k]), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        rec.controller(tk, float(u[k]), float(u[k]), 0.0,
                       FLAG_SATURATED if u[k] > 0.3 else 0)
        rec.timing(tk, float(lateness[k]), DT, 2e-4, k % 1000 == 0)
        rec.can(tk, 0x100, b"\x00" * 8, True, k % 3)
        if k % 2 == 0:
            rec.can(tk, 0x200, b"\x00" * 4, False, 0)
    rec.disturbance(0.0, 0.0, 0.0)
    rec.disturbance(KICK, 3.0, 0.0)
    rec.disturbance(KICK + 0.1, 0.0, 0.0)
    rec.event(1.5, "error", "safety", "valve held")
    rec.event(1.6, "info", "note", "fine")
    return rec.close("ok"), t, theta, lateness


def _json(capsys, *argv):
    assert cli.main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_analyze_json_known_values(tmp_path, capsys):
    path, t, theta, lateness = _session(tmp_path)
    doc = _json(capsys, "analyze", str(path), "--json")
    assert list(doc) == [str(path)]
    d = doc[str(path)]
    r = d["response"]
    assert r["state_source"] == "plant" and r["balanced"] is True
    assert r["disturbance_times"] == [KICK]
    seg = r["segments"]
    # first ramp reaches 2 % of 0.05 at t = 0.98; the kick's at 0.49 s after the kick
    assert seg[0]["theta"]["settling_time"] == pytest.approx(0.98, abs=1.01 * DT)
    assert seg[1]["theta"]["settling_time"] == pytest.approx(0.49, abs=1.01 * DT)
    assert r["overshoot"] == 0.0
    assert r["max_abs_theta"] == pytest.approx(0.05)
    # IAE of the two triangles, 0.05·1/2 + 0.02·0.5/2, plus the trapezoid across the step
    # of the kick (one sample from 0 to 0.02: 0.02·DT/2)
    assert r["iae_theta"] == pytest.approx(0.025 + 0.005 + 0.01 * DT, rel=1e-6)
    # u = 10 θ > 0.3 V while θ > 0.03: the first ramp for 0.4 s
    assert r["time_saturated_flag"] == pytest.approx(0.4, abs=2 * DT)
    assert r["time_saturated"] == 0.0  # |u| never reaches u_max = 5 V
    tm = d["timing"]
    assert tm["lateness"]["p99"] == pytest.approx(np.percentile(lateness, 99))
    assert tm["lateness"]["max"] == pytest.approx(99e-6)
    assert tm["overruns"] == 6
    can = d["can"]
    assert can["rx"] == len(t) and can["tx"] == len(t) // 2
    # classes under the names pendhil hil uses (FrameClass: 0 ok, 1 repeated)
    assert can["per_class"]["repeated"] == {"rx": len(t) // 3, "tx": 0}
    assert can["per_class"]["ok"]["tx"] == len(t) // 2
    ev = d["events"]
    assert ev["count"] == 2 and ev["per_level"] == {"error": 1, "info": 1}
    assert [e["message"] for e in ev["safety"]] == ["valve held"]


def test_analyze_compare_table_and_plot(tmp_path, capsys):
    a, *_ = _session(tmp_path, "fast", slope=2.0)
    b, *_ = _session(tmp_path, "slow", slope=1.0)
    png = tmp_path / "cmp.png"
    assert cli.main(["analyze", str(a), "--compare", str(b), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    head, *rows = out.splitlines()
    assert a.name in head and b.name in head
    row = next(r for r in rows if r.startswith("settling theta"))
    # the first segment settles at 0.49 s (fast) and 0.98 s (slow); the kick's at 0.49 s
    got = [float(v) for v in row.split()[-2:]]
    assert got == pytest.approx([0.49, 0.98], abs=1.01 * DT)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    doc = _json(capsys, "analyze", str(a), "--compare", str(b), "--json")
    assert list(doc) == [str(a), str(b)]


def test_analyze_without_state_still_reports_the_rest(tmp_path, capsys):
    path, *_ = _session(tmp_path, plant=False)
    d = _json(capsys, "analyze", str(path), "--json")[str(path)]
    assert d["response"] is None
    assert any("/plant/state" in p for p in d["session"]["problems"])
    assert d["timing"]["overruns"] == 6 and d["can"]["rx"] > 0


def test_analyze_bad_input_is_a_named_error(tmp_path, capsys):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"PK\x03\x04 not a log")
    assert cli.main(["analyze", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pendhil: error:") and "not an MCAP file" in err
    assert cli.main(["analyze", str(tmp_path / "missing.mcap")]) == 2
    assert "no such session file" in capsys.readouterr().err


def test_analyze_a_part_file(tmp_path, capsys):
    path, t, *_ = _session(tmp_path)
    data = path.read_bytes()
    part = tmp_path / "cut.mcap.part"
    part.write_bytes(data[: len(data) - 200])  # summary gone, data intact
    d = _json(capsys, "analyze", str(part), "--json")[str(part)]
    assert d["session"]["status"] in ("ok", "incomplete") and not d["session"]["complete"]
    assert d["response"]["samples"] == len(t)


def test_log_list_info_recover(tmp_path, capsys):
    path, t, *_ = _session(tmp_path, "listed")
    data = path.read_bytes()
    part = tmp_path / "20000101-000000-crashed.mcap.part"
    part.write_bytes(data[: len(data) // 2])
    doc = _json(capsys, "log", "list", "--dir", str(tmp_path), "--json")
    rows = {r["path"]: r for r in doc["sessions"]}
    assert rows[str(path)]["status"] == "ok" and rows[str(path)]["scenario"] == "listed"
    assert rows[str(path)]["duration"] == pytest.approx(t[-1])
    assert rows[str(part)]["complete"] is False
    info = _json(capsys, "log", "info", str(path), "--json")
    assert info["topics"]["/plant/state"]["count"] == len(t)
    assert info["metadata"]["plant"]["stroke"] == "0.25"
    rec = _json(capsys, "log", "recover", str(part), "--json")
    assert rec["output"].endswith("20000101-000000-crashed.mcap") and rec["messages"] > 0
    assert part.exists()  # kept unless --delete
    assert cli.main(["log", "recover", str(part), "--delete"]) == 0
    assert not part.exists()
    assert (tmp_path / "20000101-000000-crashed-1.mcap").exists()  # never overwrites
    capsys.readouterr()
    assert cli.main(["log", "list", "--dir", str(tmp_path / "nowhere")]) == 2


def test_log_list_counts_what_it_lists_as_incomplete(tmp_path, capsys):
    # a .part left by a crash and a cut .mcap: both listed as incomplete, both counted
    path, *_ = _session(tmp_path, "whole")
    data = path.read_bytes()
    (tmp_path / "20000101-000000-crashed.mcap.part").write_bytes(data[: len(data) // 2])
    (tmp_path / "20000101-000001-cut.mcap").write_bytes(data[: len(data) - 200])
    assert cli.main(["log", "list", "--dir", str(tmp_path)]) == 0
    cap = capsys.readouterr()
    head, *rows = cap.out.splitlines()
    col = head.index("status")
    listed = [r for r in rows if r[col:].startswith("incomplete")]
    assert len(listed) == 2 and not any(path.name in r for r in listed)
    assert "2 incomplete session(s)" in cap.err
    doc = _json(capsys, "log", "list", "--dir", str(tmp_path), "--json")
    assert doc["incomplete"] == 2


def test_plot_failure_still_prints_the_report(tmp_path, capsys):
    path, *_ = _session(tmp_path, plant=False)
    assert cli.main(["analyze", str(path), "--plot", str(tmp_path / "p.png")]) == 2
    cap = capsys.readouterr()
    assert "overruns" in cap.out and "cannot plot" in cap.err


def test_compare_with_an_unreadable_file_reports_the_good_ones(tmp_path, capsys):
    # an unreadable file is bad input: exit 2 with a `pendhil: error:` line naming it, after
    # the readable sessions' report (text or JSON, the problem recorded in the document)
    good, *_ = _session(tmp_path, "good")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap at all")
    assert cli.main(["analyze", str(good), "--compare", str(bad)]) == 2
    cap = capsys.readouterr()
    head, *rows = cap.out.splitlines()
    assert good.name in head and bad.name in head
    status = next(r for r in rows if r.startswith("status")).split()
    assert status[-2:] == ["ok", "unreadable"]
    settle = next(r for r in rows if r.startswith("settling theta")).split()
    assert float(settle[-2]) == pytest.approx(0.98, abs=1.01 * DT) and settle[-1] == "-"
    errs = [ln for ln in cap.err.splitlines() if ln.startswith("pendhil: error:")]
    assert len(errs) == 1
    assert errs[0].startswith(f"pendhil: error: cannot read {bad}: ")
    assert "not an MCAP file" in errs[0]
    assert cli.main(["analyze", str(good), "--compare", str(bad), "--json"]) == 2
    cap = capsys.readouterr()
    doc = json.loads(cap.out)
    assert doc[str(good)]["response"]["balanced"] is True
    assert doc[str(bad)]["session"]["status"] == "unreadable"
    assert "not an MCAP file" in doc[str(bad)]["session"]["problems"][0]
    assert f"pendhil: error: cannot read {bad}: " in cap.err


def test_compare_with_a_missing_file_is_an_error_line_per_file(tmp_path, capsys):
    good, *_ = _session(tmp_path, "good")
    gone = [tmp_path / "nosuch.mcap", tmp_path / "other.mcap"]
    png = tmp_path / "still.png"
    argv = ["analyze", str(good), "--compare", *map(str, gone), "--plot", str(png)]
    assert cli.main(argv) == 2
    cap = capsys.readouterr()
    assert next(r for r in cap.out.splitlines() if r.startswith("status")).split()[-3:] == \
        ["ok", "unreadable", "unreadable"]
    errs = [ln for ln in cap.err.splitlines() if ln.startswith("pendhil: error:")]
    assert errs == [f"pendhil: error: cannot read {g}: no such session file: {g}"
                    for g in gone]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"  # the readable one is still drawn
    assert cli.main(["analyze", str(gone[0])]) == 2  # alone: the same error, no report
    cap = capsys.readouterr()
    assert cap.out == ""
    assert cap.err.startswith(f"pendhil: error: cannot read {gone[0]}: no such session file")


@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf", "4"])
def test_theta_fall_must_be_a_positive_finite_angle(tmp_path, capsys, value):
    path, *_ = _session(tmp_path)
    assert cli.main(["analyze", str(path), "--theta-fall", value, "--json"]) == 2
    cap = capsys.readouterr()
    assert cap.out == ""  # rejected before any work
    assert cap.err.startswith("pendhil: error: --theta-fall") and "(0, pi]" in cap.err


def test_theta_fall_is_used(tmp_path, capsys):
    # θ starts at 0.05 rad and falls linearly: fallen at t = 0 for a 0.04 rad threshold,
    # balanced for the default 0.5 rad
    path, *_ = _session(tmp_path)
    r = _json(capsys, "analyze", str(path), "--theta-fall", "0.04", "--json")[str(path)]
    assert r["response"]["balanced"] is False and r["response"]["fell_at"] == 0.0
    r = _json(capsys, "analyze", str(path), "--json")[str(path)]
    assert r["response"]["balanced"] is True


@pytest.mark.parametrize("suffix,magic", [(".pdf", b"%PDF"), (".svg", b"<svg"),
                                          (".PNG", b"\x89PNG")])
def test_plot_is_written_in_the_format_its_suffix_names(tmp_path, capsys, suffix, magic):
    path, *_ = _session(tmp_path)
    out = tmp_path / "new" / f"fig{suffix}"  # a missing parent is created, as --out DIR is
    assert cli.main(["analyze", str(path), "--plot", str(out)]) == 0
    data = out.read_bytes()
    assert magic in data[:400]
    if suffix == ".svg":
        assert b"\x89PNG" not in data[:8]


@pytest.mark.parametrize("name", ["fig.jpg", "fig"])
def test_plot_with_an_unsupported_suffix_is_rejected_before_any_work(tmp_path, capsys,
                                                                     name):
    path, *_ = _session(tmp_path)
    out = tmp_path / name
    assert cli.main(["analyze", str(path), "--plot", str(out)]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and not out.exists()
    assert cap.err.startswith(f"pendhil: error: --plot {out}:")
    assert ".png, .pdf, .svg" in cap.err


def test_overshoot_rows_name_the_signal_and_unit(tmp_path, capsys):
    # θ = 0.05 e^{−σt} cos ωt: the overshoot is the first trough over the peak (0.05 at
    # t = 0), in % of the peak |θ|
    sigma, w = 1.5, 9.0
    rec = Recorder.create(tmp_path, scenario="osc", writer="thread")
    t = np.arange(0, 6, DT)
    for tk in t:
        rec.plant(float(tk), 0.0, 0.0, float(0.05 * np.exp(-sigma * tk) * np.cos(w * tk)),
                  0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    path = rec.close("ok")
    assert cli.main(["analyze", str(path)]) == 0
    out = capsys.readouterr().out
    row = next(r for r in out.splitlines() if r.startswith("overshoot theta"))
    assert row.startswith("overshoot theta [% of peak theta]")
    tt = (np.pi - np.arctan(sigma / w)) / w
    expected = -np.exp(-sigma * tt) * np.cos(w * tt)  # the first trough, sampled at 1 ms
    assert float(row.split()[-1]) == pytest.approx(100 * expected, rel=1e-3)
    assert any(r.startswith("overshoot x [% of peak x]") for r in out.splitlines())


def test_plot_legend_names_scenarios_and_unwritable_plot_is_named(tmp_path, capsys,
                                                                  monkeypatch):
    from pendhil import plots

    a, *_ = _session(tmp_path, "fast", slope=2.0)
    b, *_ = _session(tmp_path, "slow", slope=1.0)
    seen = {}
    real = plots.plot_response

    def spy(*args, **kw):
        seen.update(kw)
        return real(*args, **kw)

    monkeypatch.setattr(plots, "plot_response", spy)
    assert cli.main(["analyze", str(a), "--compare", str(b), "--plot",
                     str(tmp_path / "c.png")]) == 0
    assert seen["label"] == "fast" and [o[0] for o in seen["overlays"]] == ["slow"]
    capsys.readouterr()
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["analyze", str(a), "--plot", str(blocker / "p.png")]) == 2
    cap = capsys.readouterr()
    assert "overruns" in cap.out  # the report came first
    assert "cannot write figure" in cap.err and str(blocker / "p.png") in cap.err


def _tiny(tmp_path, scenario, counts, metadata=None):
    rec = Recorder.create(tmp_path, scenario=scenario, writer="thread", metadata=metadata or {})
    for k in range(10):
        rec.plant(k * DT, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    return rec.close("ok", counts=counts)


def test_log_list_shows_the_outcome_in_aligned_columns(tmp_path, capsys):
    fell = _tiny(tmp_path, "paper-fig6-nonlinear FMU with a long name", {"status": "fell"})
    ok = _tiny(tmp_path, "short", {"status": "ok"})
    hil = _tiny(tmp_path, "hil", {"balanced": False})
    doc = _json(capsys, "log", "list", "--dir", str(tmp_path), "--json")
    got = {r["path"]: r["outcome"] for r in doc["sessions"]}
    assert got == {str(fell): "fell", str(ok): "balanced", str(hil): "not balanced"}
    assert cli.main(["log", "list", "--dir", str(tmp_path)]) == 0
    head, *rows = capsys.readouterr().out.splitlines()
    col = head.index("outcome")
    # every column starts where its header does, even past the long scenario name
    assert {r[col:].split()[0] for r in rows} == {"fell", "balanced", "not"}
    for name in ("status", "outcome", "messages"):
        c = head.index(name)
        assert all(r[c - 2:c] == "  " and r[c] != " " for r in rows), name


def test_log_info_shows_full_precision_values_wrapped(tmp_path, capsys):
    kp = [-6.157727184539e-13, 3.1970403958134, -0.12547023847111, -0.17930519374657,
          -0.10686034017456, 0.00057901234567891]
    path = _tiny(tmp_path, "gains", {"status": "ok"},
                 metadata={"controller": {"Kp": json.dumps(kp)}})
    assert cli.main(["log", "info", str(path)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("Kp = "))
    text = lines[start].split("= ", 1)[1]
    for ln in lines[start + 1:]:
        if "=" in ln or ln.strip().startswith("["):
            break
        text += " " + ln.strip()
    assert json.loads(text) == kp  # every digit there
    assert "..." not in out and max(len(ln) for ln in lines) <= 100
