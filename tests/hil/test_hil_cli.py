"""`pendhil hil` at the command line: fault specs, JSON keys, the session log and its
metadata, run labels, refusals that name the problem (lock-step: exact, no timing)."""

from __future__ import annotations

import io
import json
import math
import re
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from helpers.hil_session import run_lockstep as _run
from pendhil import cli
from pendhil.can.contract import STATE_SAFE, load_contract
from pendhil.can.secoc import load_key, published_key_file
from pendhil.hil.spec import parse_fault
from pendhil.plant import PendulumParams

KEY = load_key(published_key_file())

C = load_contract()


# ---- CLI and log ---------------------------------------------------------------------
def _cli(argv):
    buf = io.StringIO()
    with redirect_stdout(buf):
        rc = cli.main(argv)
    return rc, buf.getvalue()


def test_cli_fault_takes_several_specs_and_repeats(scenario):
    """`--fault SPEC ...` (the issue's form) and a repeated --fault both add faults."""
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.4", "--scenario", str(scenario),
                    "--no-log", "--json", "--fault", "duplicate:encoder@0.1-0.2",
                    "reorder:pressure@0.2-0.3", "--fault", "duplicate:status@0.1"])
    faults = [f["fault"] for f in json.loads(out)["faults"]]
    assert faults == ["duplicate:encoder@0.1-0.2", "reorder:pressure@0.2-0.3",
                      "duplicate:status@0.1-"]


def test_cli_json_keys_and_log(scenario, tmp_path):
    DecoderFactory = pytest.importorskip("mcap_ros2.decoder").DecoderFactory  # the oracle
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.7", "--scenario", str(scenario),
                    "--fault", "corrupt:pressure@0.5-0.6", "--out", str(tmp_path), "--json"])
    d = json.loads(out)
    assert rc == 1  # not balanced: the loop went to its safe state
    for key in ("balanced", "lateness_us", "latency_us", "overruns", "frames",
                "safety_events", "safe_state_reached_s"):
        assert key in d
    assert set(d["lateness_us"]) == {"p50", "p99", "max"}
    assert set(d["latency_us"]) == {"p50", "p99"}
    assert set(d["frames"]) == {"ok", "repeated", "wrong_sequence", "crc_error",
                                "wrong_length", "unknown_id", "out_of_order", "auth_error"}
    assert d["safety_events"][0]["reason"] == "stale"
    # the first corrupted pressure frame is the one polled at 0.5 s; the sample before it
    # is 1.0 ms old then (valid, max_age 1.5 ms), stale from 0.501 s; three stale cycles
    # → SAFE in the cycle at 0.503 s
    assert d["invalid_since_s"] == pytest.approx(0.501)
    assert d["safe_state_reached_s"] == pytest.approx(0.503)
    # the log, read with the mcap library: every frame with its class, the safety event
    path = Path(d["log"])
    assert path.suffix == ".mcap" and path.is_file()
    classes: dict[int, int] = {}
    tx_after = []
    events = []
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, _channel, _message, msg in reader.iter_decoded_messages(
                topics=["/can/frames"]):
            if msg.rx:
                classes[msg.cls] = classes.get(msg.cls, 0) + 1
            elif msg.t > d["safe_state_reached_s"] - 1e-9:
                tx_after.append(bytes(msg.data[:msg.dlc]))
        f.seek(0)
        for _s, _c, message in make_reader(f).iter_messages(topics=["/events"]):
            events.append(json.loads(message.data))
    assert classes.get(3) == d["frames"]["crc_error"] > 0  # FrameClass.CRC_ERROR
    assert classes.get(0) == d["frames"]["ok"]
    # after the trip every valve frame is SAFE (Enable bit 4 of byte 1 clear, 5 V)
    assert tx_after and all(not (b[1] & 0x10) and b[2:4] == (25000).to_bytes(2, "little")
                            for b in tx_after)
    assert any(e["name"] == "safety.stale" for e in events)


def _metadata_and_attachments(path):
    """Every metadata record (values JSON-decoded where they are JSON) and attachment of
    an MCAP file, read with the mcap library."""
    meta, att = {}, {}
    with Path(path).open("rb") as f:
        reader = make_reader(f)
        for rec in reader.iter_metadata():
            d = {}
            for k, v in rec.metadata.items():
                try:
                    d[k] = json.loads(v)
                except ValueError:
                    d[k] = v
            meta[rec.name] = d
        for a in reader.iter_attachments():
            att[a.name] = a.data
    return meta, att


def test_hil_session_metadata_is_complete(tmp_path):
    # plant parameters, Ts, gains at full precision and the requested poles, the
    # estimator, the sensor resolutions on the wire, the bus profile, the scenario file
    import tomllib

    import cantools

    from pendhil.control import Estimator
    from pendhil.design import statepi_gains
    from pendhil.plant import linear_model
    from pendhil.scenario import load_scenario

    rc, out = _cli(["hil", "--lockstep", "--duration", "0.2", "--out", str(tmp_path),
                    "--json"])
    d = json.loads(out)
    assert rc == 0 and d["balanced"]
    meta, att = _metadata_and_attachments(d["log"])
    src = (Path(__file__).parents[2] / "src/pendhil/scenario/scenarios/default.toml")
    toml = tomllib.loads(src.read_text())
    assert att["scenario.toml"] == src.read_bytes()
    assert att["pendulum.dbc"] == C.path.read_bytes()
    # the plant: every appendix parameter and option, as the scenario sets them
    plant = PendulumParams(**toml["plant"])
    for name, value in plant.as_dict().items():
        assert meta["plant"][name] == value, name
    # Ts, in the scenario record and on the bus (the DBC's cycle time, read by cantools)
    db = cantools.database.load_file(str(C.path))
    assert meta["scenario"]["ts"] == toml["ts"] == 0.001
    assert meta["hil"]["ts"] == db.get_message_by_name("ValveCmd").cycle_time / 1000
    # gains exactly as the design gives them (full precision: == on every float)
    A, B, _ = linear_model(plant)
    ctl = toml["controller"]
    poles = [complex(p) for p in ctl["poles"]]
    res = statepi_gains(A, B, np.array(poles), member=ctl["member"], ts=toml["ts"])
    g = meta["controller"]
    assert g["Kp"] == [float(v) for v in res.Kp] and g["KI"] == [float(v) for v in res.KI]
    assert [complex(*p) if isinstance(p, list) else complex(p) for p in g["poles"]] == poles
    # the sensors on the wire: the DBC's scales (cantools), F from two pressures
    enc, pres = db.get_message_by_name("Encoder"), db.get_message_by_name("Pressure")
    scale = {m.name + "." + s.name: s.scale for m in (enc, pres) for s in m.signals}
    wire = [scale["Encoder.Position"], scale["Encoder.Angle"],
            plant.A_p * scale["Pressure.PressureA"] * math.sqrt(2.0)]
    assert meta["sensors"]["model"] == "wire"
    assert meta["sensors"]["resolution"] == pytest.approx(wire, rel=1e-12)
    assert meta["sensors"]["pressure_pa_per_count"] == scale["Pressure.PressureA"]
    # the estimator: the Kalman filter for those resolutions, its gain M at full precision
    e = meta["estimator"]
    kal = Estimator.kalman(plant, 0.001, force_noise=toml["estimator"]["force_noise"],
                           torque_noise=toml["estimator"]["torque_noise"],
                           resolution=wire)
    assert e["type"] == "kalman" and e["resolution"] == pytest.approx(wire, rel=1e-12)
    np.testing.assert_allclose(np.array(e["M"]), kal.M, rtol=1e-9, atol=0)
    # the bus profile
    prof = tomllib.loads((Path(__file__).parents[2] / "drivers/profiles/virtual.toml")
                         .read_text())
    assert {k: meta["hil"][k] for k in ("profile", "interface", "bitrate", "mode")} == {
        "profile": prof["name"], "interface": prof["interface"], "bitrate": prof["bitrate"],
        "mode": "lockstep"}
    assert meta["scenario"]["name"] == load_scenario("default").name


def test_cli_run_label_picks_the_run_and_says_so(tmp_path):
    # the file is named <time>-hil-<scenario>[-<run>].mcap like pendhil sim's sessions
    # (logs/README.md), the label made a file name (", " → "_")
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.05", "--scenario",
                    "measured-output", "--run", "kalman, paper member", "--out",
                    str(tmp_path), "--json"])
    d = json.loads(out)
    assert d["run"] == "kalman, paper member"
    assert re.fullmatch(r"\d{8}-\d{6}-hil-measured-output-kalman_paper_member\.mcap",
                        Path(d["log"]).name), d["log"]
    meta, _ = _metadata_and_attachments(d["log"])
    assert meta["scenario"]["run"] == "kalman, paper member"
    assert meta["controller"]["member"] == "paper"
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.05", "--scenario",
                    "measured-output", "--no-log"])
    assert "run 'kalman' (1 of 5; --run LABEL picks another" in out
    # a single-run scenario: no run label in the name
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.05", "--out", str(tmp_path),
                    "--json"])
    assert re.fullmatch(r"\d{8}-\d{6}-hil-default\.mcap", Path(json.loads(out)["log"]).name)


@pytest.mark.parametrize("scenario_name, run, fits", [
    ("saturation", "clamping", []),
    ("paper-fig6", "viscous, long rail", ["nonlinear FMU", "viscous, short rail"]),
])
def test_cli_refuses_a_stroke_the_wire_cannot_encode(scenario_name, run, fits, tmp_path,
                                                     capsys):
    # the drivers/README example the audit ran (10 m stroke): the encoder's Position only
    # covers the DBC's range (read here with cantools), so the run is refused up front —
    # exit 2, no session file — with the run, its stroke, the range and what to do
    import cantools

    sig = cantools.database.load_file(str(C.path)).get_message_by_name(
        "Encoder").get_signal_by_name("Position")
    rc = cli.main(["hil", "--lockstep", "--scenario", scenario_name, "--run", run,
                   "--duration", "3", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("pendhil: error: ")
    for part in (f"run {run!r}", "±10 m stroke", f"{sig.minimum:g} … {sig.maximum:g} m",
                 f"stroke ≤ {min(-sig.minimum, sig.maximum):g} m", "pendhil sim",
                 *(repr(f) for f in fits)):
        assert part in err, (part, err)
    assert list(tmp_path.iterdir()) == []


def test_a_stroke_just_inside_the_wire_runs(scenario, tmp_path):
    # the limit is the DBC's range, not a number of the scenarios: 1 count beyond it is
    # refused, the range itself runs
    from pendhil.hil.session import HilError

    lo, hi = C.signal_range("encoder", "Position")
    reach = min(-lo, hi)
    for stroke, ok in ((reach + 1e-5, False), (reach, True)):
        sc = tmp_path / f"stroke-{ok}.toml"
        sc.write_text(scenario.read_text().replace('[plant]\n',
                                                   f"[plant]\nstroke = {stroke!r}\n"))
        if ok:
            res, _ = _run(sc, duration=0.05)
            assert res.extra["cycles"] == 50
        else:
            with pytest.raises(HilError, match="stroke"):
                _run(sc, duration=0.05)


@pytest.mark.parametrize("spec", ["silence@5", "silence@1", "drop:encoder@1-2,p=0.5"])
def test_cli_refuses_a_fault_that_starts_after_the_run(spec, tmp_path, capsys):
    rc = cli.main(["hil", "--lockstep", "--duration", "1", "--fault", spec, "--out",
                   str(tmp_path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert parse_fault(spec).describe() in err and "1 s run" in err, err
    assert list(tmp_path.iterdir()) == []  # refused before a session was started


def test_summary_names_the_rig_state_and_a_silent_heartbeat(scenario):
    # the state's name from the DBC's value table (read with cantools); a status silence
    # is reported as the missing heartbeat it is, not as something the rig said
    import cantools

    choices = cantools.database.load_file(str(C.path)).get_message_by_name(
        "RigStatus").get_signal_by_name("State").choices
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.1", "--scenario", str(scenario),
                    "--no-log"])
    assert rc == 0 and f"rig: state {choices[2]}," in out  # ACTIVE
    rc, out = _cli(["hil", "--lockstep", "--duration", "0.6", "--scenario", str(scenario),
                    "--no-log", "--fault", "silence:status@0.5"])
    assert rc == 1 and f"rig: state {choices[STATE_SAFE]}," in out
    trip = next(line for line in out.splitlines() if "SAFETY" in line)
    assert "tripped by status-timeout" in trip and "rig reports" not in trip
    assert "no RigStatus frame" in trip and "timeout 35.0 ms" in trip, trip


def test_cli_unknown_run_label_names_the_runs(capsys):
    rc = cli.main(["hil", "--lockstep", "--scenario", "saturation", "--run", "nope",
                   "--no-log"])
    assert rc == 2
    err = capsys.readouterr().err
    assert "no run 'nope'" in err and "'back-calculation'" in err


def test_help_lists_every_fault_key_the_parser_takes(capsys):
    from pendhil.can.faults import KEYS, KINDS

    with pytest.raises(SystemExit):
        cli.main(["hil", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for kind in KINDS:
        assert kind in text
        for fk in KEYS[kind]:
            assert f"{fk.key}={fk.meaning}" in text, (kind, fk.key)
            # and the parser takes that key for that kind (the same table)
            assert parse_fault(f"{kind}@1,{fk.key}=1").params == {fk.key: 1.0}
    assert "d=seconds late" in text and "p=probability" in text
    with pytest.raises(Exception, match="keys: d"):
        parse_fault("delay@1,ms=5")


def test_cli_check_bus_load(tmp_path):
    rc, out = _cli(["hil", "--check", "--json"])
    d = json.loads(out)
    assert rc == 0 and d["bitrate"] == 1_000_000

    def bits(n, worst):  # ISO 11898 frame length; stuffing bound of Davis et al. (2007)
        return 47 + 8 * n + ((34 + 8 * n - 1) // 4 if worst else 0)
    nominal = sum(bits(c.length, False) / c.cycle_time for c in C.frames.values()) / 1e6
    worst = sum(bits(c.length, True) / c.cycle_time for c in C.frames.values()) / 1e6
    assert d["load"] == pytest.approx(nominal) and d["load_worst"] == pytest.approx(worst)
    # the valve command is 8 bytes since it carries its MAC: 34.4 % / 41.9 %
    assert 0.34 < d["load"] < 0.35 and 0.41 < d["load_worst"] < 0.42
    slow = tmp_path / "slow.toml"
    slow.write_text('interface = "virtual"\nchannel = "x"\nbitrate = 500000\n')
    rc, out = _cli(["hil", "--check", "--profile", str(slow)])
    assert rc == 1 and "(EXCEEDS the 70 % guideline)" in out
    rc, out = _cli(["hil", "--check"])
    assert rc == 0 and "(within the 70 % guideline)" in out


@pytest.mark.parametrize("argv, fragment", [
    (["hil", "--profile", "nonesuch", "--check"], "no bus profile 'nonesuch'"),
    (["hil", "--fault", "explode@1", "--lockstep"], "unknown kind 'explode'"),
    (["hil", "--scenario", "nonesuch", "--lockstep", "--no-log"], "unknown scenario"),
])
def test_cli_errors_name_the_problem(argv, fragment, capsys):
    rc = cli.main(argv)
    assert rc == 2
    assert fragment in capsys.readouterr().err


def test_udp_multicast_profiles_are_refused(tmp_path):
    p = tmp_path / "udp.toml"
    p.write_text('interface = "udp_multicast"\nchannel = "239.0.0.1"\nbitrate = 1000000\n')
    rc = cli.main(["hil", "--check", "--profile", str(p)])
    assert rc == 2


