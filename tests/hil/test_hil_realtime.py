"""The HIL loop on the wall clock: a short real-time run over the bus, latency without a
fresh sample, the default scenario for five seconds in a fresh process, Ctrl-C."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from helpers.cli import run_cli
from helpers.hil_session import realtime_timing_rows
from helpers.hil_session import run_lockstep as _run
from pendhil import cli
from pendhil.can.contract import load_contract
from pendhil.can.secoc import load_key, published_key_file
from pendhil.hil.runner import RunnerTiming
from pendhil.hil.watchdog import WatchdogConfig

KEY = load_key(published_key_file())

C = load_contract()


# ---- real time -----------------------------------------------------------------------
def test_short_realtime_run_balances(scenario, profile):
    # Two seconds on the wall clock with the rig in its own thread. The machine is shared:
    # a stall of a few ms must not end the run here (timing is the benchmark's business),
    # so the stale limit is relaxed; the assertion is that the loop balances over the bus.
    # A run the runner attributes to a host stall (``host_stall`` on its safety event: a
    # loaded 2-core machine can stop the loop for several ms, long enough to lose the
    # pendulum) is repeated once and, if that stalls too, skipped with both reasons — the
    # rule of the fresh-process test below; a fall without a stall always fails.
    # On vcan0 the heartbeat may be late by more than the real host's 35 ms (the vcan
    # tier runs in an emulated VM, a frame round trip 3–5 ms and stalls far longer):
    # the status timeout is RunnerTiming's, relaxed like the stale limit.
    # The rig's own command timeout likewise (SessionConfig.cmd_timeout; 20 ms default).
    vm = profile == "vcan0"
    timing = RunnerTiming(status_timeout=0.5) if vm else RunnerTiming()
    stalls = []
    for _attempt in range(2):
        res, _ = _run(scenario, lockstep=False, duration=2.0, profile=profile, timing=timing,
                      cmd_timeout=0.5 if vm else 0.020,
                      watchdog=WatchdogConfig(stale_cycles=50, overrun_streak=50))
        assert res.extra["mode"] == "realtime"
        ev = res.safety_events[0] if res.safety_events else None
        if res.balanced or ev is None or not ev.get("host_stall"):
            assert res.balanced, (res.safety_events, res.extra["metrics"])
            assert res.frames["ok"] > 0.9 * 2 * res.extra["cycles"]
            return
        stalls.append(f"{ev['reason']} at {ev['t']:.3f} s: {ev['message']}")
    pytest.skip("a host stall in both attempts: " + " | ".join(stalls))


def test_realtime_latency_is_nan_without_a_fresh_sample():
    # 0.6 s on the wall clock; the encoder frames stop for 0.2 s (stale, watchdog relaxed):
    # the timing record of each cycle without fresh valid data carries latency NaN — never
    # the last latency repeated. No timing values are asserted.
    rows = realtime_timing_rows(0.6, faults=("silence:encoder@0.2-0.4",))
    inside = [lat for t, lat in rows if 0.203 <= t < 0.4]
    outside = [lat for t, lat in rows if t < 0.19 or t > 0.45]
    # how many cycles fall inside the silence depends on the host's load (a loaded host
    # skips deadlines): a few suffice, and every one of them must carry NaN
    assert len(inside) >= 3 and all(math.isnan(v) for v in inside)
    # fresh samples outside the silence give finite latencies (how many depends on how
    # busy the host is: a loaded machine leaves cycles without a fresh sample)
    finite = [v for v in outside if math.isfinite(v)]
    assert len(finite) >= 20 and len(set(finite)) > 10


#: Trips that are the right reaction to a host (or process) that could not keep 1 kHz —
#: the loop's own watchdog, the issue's rule; tolerated only when the runner found a stall.
HOST_STALL_TRIPS = ("stale", "overrun")
RT_SECONDS = 6.0
BALANCE_SECONDS = 5.0


def _hil_in_a_fresh_process(out: Path) -> tuple[dict, np.ndarray]:
    """``pendhil hil --duration 6 --json --out OUT`` exactly as a user runs it, in its own
    interpreter (not this test process, whose earlier tests leave threads, child
    processes and a large heap behind); returns the JSON and the recorded plant state."""

    from pendhil.log import open_session

    proc = run_cli("hil", "--duration", str(RT_SECONDS), "--json", "--out", str(out),
                   timeout=120)
    assert proc.returncode in (0, 1), proc.stderr  # 1: not balanced (judged below)
    d = json.loads(proc.stdout)
    plant = open_session(d["log"]).topic("/plant/state").data
    return d, plant


def test_default_scenario_balances_in_real_time_for_five_seconds(tmp_path):
    """The shipped ``default`` (wire sensors, Kalman) for 6 s on the wall clock through
    ``pendhil hil`` in a fresh process: rig thread, logging on, the issue's watchdog (3
    stale cycles, 5 overruns). It must balance well inside the stroke (|x| < 50 mm,
    |θ| < 50 mrad in the recorded plant state) for at least 5 s.

    Any trip fails the test with its reason and message, except a ``stale``/``overrun``
    trip the runner attributes to a stall (``host_stall``: the loop's cycles started late
    or were skipped, or the rig thread ran late or fell silent) while both threads kept
    cycling. Going safe then is what the issue requires of the loop on any host, and on
    this 2-core VM shared with other jobs it happens now and then; failing the suite for
    it would test the machine. Such a trip still fails the test if the pendulum was not
    balancing before it; it passes if 5 s of balancing came before it; otherwise the run
    is repeated once, and if that stalls too the test is *skipped* with both trip
    messages — reported, never passed without 5 s of balancing. Never excused: the rig's
    own ``rig-fault:CmdTimeout`` (it must not fire on a stall, review defect 1b),
    ``stroke``, ``angle``, ``non-finite``, ``status-timeout``, ``send-error``.
    """
    stalls = []
    for attempt in range(2):
        d, plant = _hil_in_a_fresh_process(tmp_path / str(attempt))
        assert d["mode"] == "realtime" and d["scenario"] == "default"
        ev = d["safety_events"][0] if d["safety_events"] else None
        t_end = ev["t"] - 0.01 if ev is not None else np.inf
        before = plant[plant["t"] < t_end]
        assert len(before) > 0.9 * 1000 * min(t_end, RT_SECONDS) - 20
        # balancing up to the end (or the trip), well inside the stroke
        x_max, th_max = np.abs(before["x"]).max(), np.abs(before["theta"]).max()
        assert x_max < 0.05 and th_max < 0.05, (ev, x_max, th_max)
        if ev is None:
            assert d["balanced"], d["metrics"]
            return
        why = f"{ev['reason']} at {ev['t']:.3f} s: {ev['message']}"
        rig = d["rig"]
        n = RT_SECONDS * 1000
        kept_cycling = (rig["cycles"] > 0.9 * n
                        and d["cycles"] + d["missed_deadlines"] > 0.9 * n)
        assert ev["reason"] in HOST_STALL_TRIPS and ev["host_stall"] and kept_cycling, \
            f"the default scenario tripped in real time: {why} (rig: {rig})"
        if ev["t"] >= BALANCE_SECONDS:
            return  # 5 s balanced, then the loop went safe on a stall as it must
        stalls.append(why)
    pytest.skip("a stall in both attempts before 5 s (the loop went safe as it must): "
                + " | ".join(stalls))


def test_ctrl_c_in_hil_keeps_the_session_as_interrupted(scenario, tmp_path, capsys,
                                                         monkeypatch):
    """Ctrl-C during `pendhil hil`: exit 130, the session so far saved as 'interrupted'
    and named on stderr."""
    from pendhil.hil.runner import HilRunner
    from pendhil.log import open_session

    real = HilRunner.cycle

    def cycle(self, k, t):
        if k == 300:
            raise KeyboardInterrupt
        return real(self, k, t)

    monkeypatch.setattr(HilRunner, "cycle", cycle)
    rc = cli.main(["hil", "--lockstep", "--duration", "1", "--scenario", str(scenario),
                   "--out", str(tmp_path)])
    assert rc == 130
    (path,) = tmp_path.glob("*.mcap")
    assert f"session saved (interrupted): {path}" in capsys.readouterr().err
    s = open_session(path)
    assert s.status == "interrupted" and 0.29 < s.topic("controller").t[-1] < 0.31
