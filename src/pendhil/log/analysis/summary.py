"""Session-level metrics: what ``pendhil analyze`` reports for one recorded session.

:func:`session_metrics` returns one dict with stable names:

- ``session``: path, scenario, status (end record; "incomplete" for a ``.part``),
  complete, duration (s), messages per topic, problems (what could not be read).
- ``response``: :func:`pendhil.metrics.response_metrics` of the true plant state
  (``/plant/state``, co-simulation) or, when the session has none (HIL), of the estimate
  (``/estimate``); ``state_source`` says which. u is the *applied* command
  (``/controller.u_applied``) held from its sample (zero-order hold) onto the state's
  sample times. Disturbance times are the onsets on ``/disturbance`` (a sample whose
  force or torque differs from the previous one and is non-zero). The limits come from the
  metadata (``plant.u_max`` or ``controller.u_limit``; ``plant.stroke`` for the end stops).
  ``time_saturated_flag`` is the time with ``loop.FLAG_SATURATED`` set.
- ``timing``: lateness and latency percentiles (s: p50, p99, p99_9, max), cycle mean and
  std, overruns (count).
- ``can``: frames received and sent, and per classification (``cls``) both.
- ``events``: count per level and the list of warning/error/fatal events and of events
  whose name mentions safety or fault.

A topic a metric needs and the session lacks leaves that group ``None`` and names the
reason in ``session.problems``; everything else is still computed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ...loop import FLAG_SATURATED, THETA_FALL
from ...metrics import percentiles, response_metrics
from ..errors import LogError, MissingTopicError
from ..mcap.reader import Session


def _hold(t_src: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Zero-order hold of samples (t_src, v) evaluated at t (NaN before the first)."""
    if len(t_src) == 0:
        return np.full(len(t), math.nan)
    k = np.searchsorted(t_src, t, side="right") - 1
    out = v[np.clip(k, 0, None)].astype(float)
    out[k < 0] = math.nan
    return out


def disturbance_onsets(t: np.ndarray, f: np.ndarray, tau: np.ndarray) -> list[float]:
    """Times where the disturbance changes to a non-zero value."""
    if len(t) == 0:
        return []
    d = np.column_stack([f, tau])
    changed = np.ones(len(t), dtype=bool)
    changed[1:] = np.any(d[1:] != d[:-1], axis=1)
    nonzero = np.any(d != 0.0, axis=1)
    return [float(x) for x in t[changed & nonzero]]


def _float_meta(s: Session, *candidates: tuple[str, str]) -> float | None:
    for rec, key in candidates:
        v = s.meta(rec, key)
        if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v):
            return float(v)
    return None


def state_response(s: Session) -> dict[str, Any]:
    """t, X (N×6), u, disturbance times, limits and the state source of a session.

    Raises :class:`~pendhil.log.errors.MissingTopicError` if the session has neither
    ``/plant/state`` nor ``/estimate``.
    """
    if s.has("plant"):
        p = s.topic("plant")
        X = np.column_stack([p["x"], p["x_dot"], p["theta"], p["theta_dot"], p["force"],
                             p["force_dot"]])
        source = "plant"
    elif s.has("estimate"):
        p = s.topic("estimate")
        X = np.column_stack([p[f] for f in ("x", "x_dot", "theta", "theta_dot", "force",
                                            "force_dot")])
        source = "estimate"
    else:
        have = ", ".join(n for n, i in s.topics.items() if i.count) or "none"
        raise MissingTopicError(f"{s.path.name} has no state: neither /plant/state nor "
                                f"/estimate has messages (topics with messages: {have})")
    t = np.asarray(p.t, dtype=float)
    # the state must be strictly increasing in time for the metrics: keep first of repeats
    keep = np.ones(len(t), dtype=bool)
    keep[1:] = np.diff(t) > 0
    t, X = t[keep], X[keep]
    if s.has("controller"):
        c = s.topic("controller")
        u = _hold(c.t, c["u_applied"], t)
        flags = _hold(c.t, c["flags"].astype(float), t)
    else:
        u = np.full(len(t), math.nan)
        flags = np.zeros(len(t))
    dist: list[float] = []
    if s.has("disturbance"):
        d = s.topic("disturbance")
        dist = disturbance_onsets(d.t, d["f_dist"], d["tau_dist"])
    u_limit = _float_meta(s, ("controller", "u_limit"), ("session", "u_limit"),
                          ("plant", "u_max"))
    stroke = _float_meta(s, ("plant", "stroke"))
    return {"t": t, "X": X, "u": u, "flags": flags, "disturbance_times": dist,
            "u_limit": u_limit, "x_stroke": stroke, "source": source}


def session_metrics(s: Session, theta_fall: float = THETA_FALL) -> dict[str, Any]:
    """All metrics of one session (see the module docstring for the names)."""
    problems = list(s.problems)
    out: dict[str, Any] = {
        "session": {
            "path": str(s.path), "scenario": s.scenario,
            "status": f"damaged ({s.status})" if s.damaged else s.status,
            "damage": s.damage,
            "complete": s.complete, "duration": s.duration,
            "messages": {n: i.count for n, i in s.topics.items()},
            "dropped": s.meta("end", "dropped"),
            "problems": problems,
        },
        "response": None, "timing": None, "can": None, "events": None,
    }
    try:
        r = state_response(s)
        if len(r["t"]) == 0:
            raise LogError("no state samples")
        m = response_metrics(r["t"], r["X"], r["u"], u_limit=r["u_limit"],
                             disturbance_times=r["disturbance_times"],
                             theta_fall=theta_fall, x_stroke=r["x_stroke"])
        m["state_source"] = r["source"]
        m["disturbance_times"] = r["disturbance_times"]
        m["u_limit"] = r["u_limit"]
        sat = (r["flags"].astype(np.int64) & FLAG_SATURATED) != 0 if len(r["t"]) else []
        hold = np.append(np.diff(r["t"]), np.diff(r["t"])[-1:]) if len(r["t"]) > 1 else \
            np.zeros(len(r["t"]))
        m["time_saturated_flag"] = float(np.sum(hold[sat])) if len(hold) else 0.0
        if not s.has("controller"):
            problems.append("no /controller messages: u metrics are undefined")
        out["response"] = m
    except LogError as exc:
        problems.append(f"response metrics: {exc}")

    if s.has("timing"):
        tm = s.topic("timing")
        out["timing"] = {
            "ticks": len(tm),
            "lateness": percentiles(tm["lateness"]),
            "latency": percentiles(tm["latency"]),
            "cycle_mean": float(np.nanmean(tm["cycle"])) if len(tm) else math.nan,
            "cycle_std": float(np.nanstd(tm["cycle"])) if len(tm) else math.nan,
            "overruns": int(np.count_nonzero(tm["overrun"])),
        }
    if s.has("can"):
        cf = s.topic("can")
        rx = cf["rx"].astype(bool)
        cls = cf["cls"].astype(int)
        from ...can.e2e import FrameClass  # the names of the recorded ``cls`` codes

        names = {int(c): c.name.lower() for c in FrameClass}  # as ``pendhil hil`` prints
        per: dict[str, dict[str, int]] = {}
        for k in np.unique(cls):
            sel = cls == k
            per[names.get(int(k), str(int(k)))] = {"rx": int(np.count_nonzero(sel & rx)),
                                                   "tx": int(np.count_nonzero(sel & ~rx))}
        out["can"] = {"rx": int(np.count_nonzero(rx)), "tx": int(np.count_nonzero(~rx)),
                      "per_class": per}
    events = s.events()
    levels: dict[str, int] = {}
    for e in events:
        levels[e["level"]] = levels.get(e["level"], 0) + 1
    notable = [e for e in events if e["level"] in ("warning", "error", "fatal")
               or "safe" in e["name"].lower() or "fault" in e["name"].lower()]
    out["events"] = {"count": len(events), "per_level": levels, "safety": notable}
    return out
