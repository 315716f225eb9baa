"""The closed loop at native speed: one :class:`~.session.SimSession` run in C.

``libpendhil_loop`` (``native/loop.c``, built by CMake beside the FMUs) runs N periods per
call: the plant FMU through its FMI 2.0 co-simulation functions (the instance fmpy
loaded, any FMI 2.0 CS FMU — value references and a ``--map``'s scale/offset resolved by
name in :class:`~.plant.FmuPlant`), the control block (state-PI / state-P in C, or the
controller FMU through its FMI functions), the estimator, the sensors (exact, quantiser
with noise drawn in numpy, or the wire's counts), the delay line and the disturbance
schedule, writing every per-step value into numpy arrays that the run's
:class:`~pendhil.stream.BoundedTrace` keeps as they are. Its arithmetic is the Python
loop's, operation for operation (no fused multiply-add): :func:`run_native` gives the
:class:`~.session.RunResult` the Python loop gives, bit for bit.

Where numpy could differ in the last bit: the Python loop's only numpy operation per step
is the estimator's first-sample initialisation x̂ = C⁺ y (a matrix-vector product, BLAS);
for the pendulum's C (rows selecting x, θ, F) C⁺ is exactly 0 and 1, one non-zero product
per row, so every summation order gives the same bits (the C loop sums in index order).
Everything else per step is plain float arithmetic, written out left to right on both
sides. One behaviour differs: a non-finite output makes Python's ``round()`` raise in the
quantisers, where the C loop measures NaN and holds.

Where the library comes from, and which runs it can drive (:func:`unsupported` says why
not: those run in Python), is :mod:`pendhil.cosim.native_lib`.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..clib import NativeLoopError, build, library_path
from ..loop import THETA_FALL
from ..stream.trace import CHUNK
from .fmi2 import call_error, status_name
from .native_lib import MAX_OUT, PlLoop, library, unsupported
from .native_ticks import TickHandover
from .plant import OUTPUTS
from .rig import QuantisingSensors, WireSensors

if TYPE_CHECKING:
    from .session import RunResult, RunStatus, SimSession

# pl_run's return values (native/loop.h)
PL_CHUNK, PL_DONE, PL_FELL, PL_ERROR, PL_DISTURB, PL_ENDSTOP = range(6)
_CALLS = {1: "fmi2SetReal", 2: "fmi2DoStep", 3: "fmi2GetReal", 4: "the controller FMU"}


def _ptr(a: np.ndarray) -> int:
    return int(a.ctypes.data)


class NativeRun:
    """The C loop set up for one session (the session's plant, rig, block, estimator)."""

    def __init__(self, session: SimSession, *, stop_on_fall: bool, record: bool) -> None:
        self.session = session
        built, plant, rig = session.built, session.plant, session.rig
        run = built.run
        s = self.s = PlLoop()
        keep: list[Any] = []  # arrays whose addresses the struct holds
        self._keep = keep

        def arr(values: Any, dtype: Any = np.float64) -> int:
            a = np.ascontiguousarray(values, dtype=dtype)
            keep.append(a)
            return _ptr(a)

        # the plant: its fast path's function pointers, value references, conversions
        path = plant.step_path()
        s.comp = path.calls.component
        s.set_real, s.do_step, s.get_real = (path.calls.set_real, path.calls.do_step,
                                             path.calls.get_real)
        s.vr_in = arr(path.vr_in, np.uint32)
        s.n_in = len(path.vr_in)
        if path.in_map is not None:
            s.in_mapped = 1
            s.in_index = arr([j for j, _, _ in path.in_map], np.int64)
            s.in_scale = arr([sc for _, sc, _ in path.in_map])
            s.in_offset = arr([of for _, _, of in path.in_map])
        s.vr_out = arr(path.vr_out, np.uint32)
        if path.out_map is not None:
            s.out_mapped = 1
            s.out_scale = arr([sc for sc, _ in path.out_map])
            s.out_offset = arr([of for _, of in path.out_map])
        for i in range(3):
            s.inputs[i] = plant.inputs[i]
        n_out = len(OUTPUTS)
        if n_out > MAX_OUT or len(path.vr_out) != n_out:
            raise NativeLoopError(f"the native loop reads at most {MAX_OUT} outputs, "
                                  f"the plant {len(path.vr_out)}")
        s.n_out = n_out
        s.ix, s.itheta, s.iF, s.ipA, s.ipB = (OUTPUTS.index(n) for n in
                                              ("x", "theta", "F", "p_A", "p_B"))
        for i, v in enumerate(plant.last):
            s.last[i] = v
        s.t_fmu = plant.time
        s.fmu_steps = plant.steps
        # timing and stops
        s.ts = built.ts
        s.n_steps = built.scenario.steps
        s.fall = THETA_FALL if stop_on_fall else math.inf
        s.stop_x = run.plant.stroke - 1e-6
        s.k_stop = -1
        s.stop_events = 1 if record else 0
        # sensors
        sensors = rig.sensors
        # the acting force F_a = A_p (p_A − p_B) from the chamber pressures (FmuRig.read),
        # else the force output itself: A_p = 0 tells the C loop which
        force = rig.force
        s.A_p = force.A_p if force.A_p is not None else 0.0
        self.quantiser: QuantisingSensors | None = None
        if sensors is None:
            s.sensor_kind = 0
        elif isinstance(sensors, QuantisingSensors):
            s.sensor_kind = 1
            self.quantiser = sensors if sensors.noisy else None
            for c in range(3):
                s.q[c] = sensors.resolution[c]
                s.sigma[c] = sensors.noise[c]
        elif isinstance(sensors, WireSensors):
            s.sensor_kind = 2
            for c, ch in enumerate(sensors.channels()):
                s.w_offset[c], s.w_scale[c] = ch.offset, ch.scale
                s.w_min[c], s.w_max[c], s.w_mult[c] = ch.raw_min, ch.raw_max, ch.step
            s.A_p = sensors.A_p
        else:  # unsupported() keeps other sensors in Python
            raise NativeLoopError(f"no native twin of the sensors {type(sensors).__name__}")
        s.full_state = 1 if rig.full_state else 0
        # estimator
        est = built.estimator
        if est is not None:
            s.est_kind = 1
            p_out = est.C.shape[0]
            s.est_p = p_out
            state = est.snapshot()
            s.est_started = 1 if state.started else 0
            s.est_init_first = 1 if est.init_from_first else 0
            flat = [v for row in est.phi_rows for v in row]
            for i, v in enumerate(flat):
                s.phi[i] = v
            for i, v in enumerate(v for row in est.m_rows for v in row):
                s.m[i] = v
            for i, v in enumerate(v for row in est.ad_rows for v in row):
                s.ad[i] = v
            for i, v in enumerate(v for row in est.c_pinv_rows for v in row):
                s.cpinv[i] = v
            for i in range(6):
                s.gam[i] = est.gamma[i]
                s.bd[i] = est.bd[i]
                s.xhat[i] = state.xhat[i]
        # controller
        self._setup_block(session.loop.controller, arr)
        # the loop and rig
        loop = session.loop
        s.loop_u = loop.u
        s.rig_u = rig.u
        s.held_ticks = loop.held_ticks
        if callable(getattr(rig, "applied", None)):
            s.track_force = 1
            s.f_max, s.u_force, s.u_valve = force.f_max, force.u_force, force.u_max
        from .session import DelayedRig

        self.delay_line = loop.rig if isinstance(loop.rig, DelayedRig) else None
        if self.delay_line is not None:
            queue = np.array(self.delay_line.pending, dtype=np.float64)
            keep.append(queue)
            s.delay = len(queue)
            s.queue = _ptr(queue)
        # disturbances
        sched = built.schedule
        s.n_edges = len(sched.edges)
        s.edges = arr(sched.edges)
        s.dvalues = arr([v for pair in sched.values for v in pair])
        s.next_change = 0.0
        from ..scenario.build import EDGE_TOLERANCE

        s.edge_tol = EDGE_TOLERANCE
        self.record = record
        self.xhat = est is not None
        self._run = library().pl_run
        self._ref = ctypes.byref(s)

    def _setup_block(self, block: Any, arr: Callable[..., int]) -> None:
        s = self.s
        if type(block).__name__ == "FmuBlock":
            f = block.fmu
            calls = f.calls()
            s.ctrl_kind = 3
            s.c_comp = calls.component
            s.c_set_real, s.c_set_bool = calls.set_real, calls.set_boolean
            s.c_do_step, s.c_get_real = calls.do_step, calls.get_real
            s.c_get_int = calls.get_integer
            names = ("x", "x_dot", "theta", "theta_dot", "F", "F_dot", "u_applied",
                     "fault", "reset", "track", "u", "u_req", "w", "flags", "steps")
            s.c_vr = arr([f.vr[n] for n in names], np.uint32)
            s.c_t = f.t
            fs = block.state()
            for i in range(6):
                s.c_x[i] = fs.x[i]
            s.c_uapplied = fs.u_applied
            s.c_track, s.c_reset = int(fs.track), int(fs.reset)
            s.aw_mode = 3 if block.tracking else 0
            s.c_ts = f.ts
        else:
            from ..control.blocks import ANTIWINDUP_MODES, StatePI

            s.ctrl_kind = 1 if isinstance(block, StatePI) else 2
            law, state = block.law, block.snapshot()
            for i in range(6):
                s.kp[i] = law.gain[i]
                s.tki[i] = law.ts_ki[i]
            s.aw_mode = ANTIWINDUP_MODES.index(law.antiwindup)
            s.tkb = law.ts_kb
            s.c_tracked = 1 if state.tracked else 0
            s.du = law.du
            s.u_min, s.u_max, s.u_safe = block.u_min, block.u_max, block.u_safe
            s.on_fault_safe = 1 if block.on_fault == "safe" else 0
        s.c_u, s.c_ureq, s.c_w = block.u, block.u_req, block.w
        s.c_flags, s.c_k = block.flags, block.k

    # ---- running ------------------------------------------------------------------------
    def _chunk(self, size: int) -> dict[str, np.ndarray]:
        """Fresh arrays for the next ``size`` steps (the trace keeps them as they are)."""
        s = self.s
        c: dict[str, np.ndarray] = {
            "outputs": np.empty((size, len(OUTPUTS))), "u": np.empty(size),
            "u_req": np.empty(size),
            "w": np.empty(size), "flags": np.empty(size, dtype=np.int64)}
        if self.xhat:
            c["xhat"] = np.empty((size, 6))
        s.o_outputs, s.o_u, s.o_ureq, s.o_w = (_ptr(c["outputs"]), _ptr(c["u"]),
                                               _ptr(c["u_req"]), _ptr(c["w"]))
        s.o_flags = _ptr(c["flags"])
        s.o_xhat = _ptr(c["xhat"]) if self.xhat else None
        if self.record:
            c["tm"], c["meas"] = np.empty(size), np.empty((size, 3))
            c["valid"], c["u_applied"] = np.empty(size, dtype=np.int64), np.empty(size)
            s.o_tm, s.o_meas, s.o_valid = _ptr(c["tm"]), _ptr(c["meas"]), _ptr(c["valid"])
            s.o_uapplied = _ptr(c["u_applied"])
            if self.xhat:
                c["xraw"] = np.empty((size, 6))
                s.o_xraw = _ptr(c["xraw"])
        s.row, s.cap = 0, size
        if self.quantiser is not None:
            noise = self.quantiser.noise_rows(size)
            c["_noise"] = noise
            s.noise, s.noise_rows, s.noise_pos = _ptr(noise), size, 0
        return c

    def run(self, progress: Callable[[int], None] | None) -> RunResult:
        """The run to its end (steps, fall or FMU error): the session's RunResult."""
        session = self.session
        built, rec, s = session.built, session.recorder, self.s
        ts, n_max = built.ts, built.scenario.steps + 1
        trace = session.new_trace()
        ticks = TickHandover(rec, ts) if rec is not None else None
        status: RunStatus = "ok"
        message = ""
        run = built.run
        if rec is not None:
            g = built.gains
            rec.event(0.0, "info", "start", f"run {run.label!r}: {g['type']} "
                      f"({g.get('member', g.get('source'))}), ts={ts}, "
                      f"{built.scenario.steps} steps")
        reported_stop = False
        base = 0
        t_loop = time.perf_counter()
        # a run the trace keeps whole is one chunk: its arrays are the result's and the
        # metrics', no concatenation (longer runs: CHUNK steps at a time, bounded memory)
        whole = n_max <= session.exact_samples
        while True:
            size = n_max if whole else min(n_max - base, CHUNK)
            c = self._chunk(size)
            if ticks is not None:
                ticks.start(c, base)
            try:
                while True:
                    cap = size
                    if progress is not None:  # pause every 100 steps, as the Python loop reports
                        cap = min(cap, ((base + s.row) // 100 + 1) * 100 - base)
                    s.cap = ticks.cap(cap) if ticks is not None else cap
                    reason = self._run(self._ref)
                    if ticks is not None:
                        stop = s.k_stop if s.k_stop >= 0 and not reported_stop else -1
                        if stop >= 0:  # the ticks up to the end stop, then its event
                            ticks.rows(stop - base + 1 if stop >= base else s.row)
                            reported_stop = True
                            x_stop = c["outputs"][stop - base, 0]
                            rec.event(stop * ts, "warning", "end-stop",  # type: ignore[union-attr]
                                      f"slider at the end stop, x = {x_stop:g} m")
                        ticks.paused(s.row, reason == PL_CHUNK and s.row < size)
                    if reason == PL_DISTURB:
                        t = s.k * ts
                        F_d, tau_d = s.inputs[1], s.inputs[2]
                        rec.disturbance(t, F_d, tau_d)  # type: ignore[union-attr]
                        if s.k > 0:
                            rec.event(t, "info", "disturbance",  # type: ignore[union-attr]
                                      f"F_dist={F_d:g} N, tau_dist={tau_d:g} N·m")
                        continue
                    if reason in (PL_CHUNK, PL_ENDSTOP) and progress is not None \
                            and (base + s.row) % 100 == 0:  # step k, k % 100 == 99, was stepped
                        progress(100)
                    if reason == PL_ENDSTOP or (reason == PL_CHUNK and s.row < size):
                        continue
                    break
            except BaseException:  # an interrupt: what was computed is recorded first
                if ticks is not None:
                    ticks.rows(s.row)
                raise
            n_rows = s.row
            self._flush(trace, c, base, n_rows, ts)
            if reason == PL_CHUNK:
                base += n_rows
                continue
            k_last = s.k - 1
            if reason == PL_FELL:
                status = "fell"
                message = f"|theta| > {THETA_FALL} rad at t = {k_last * ts:.3f} s"
                if s.k_stop >= 0:
                    message = f"slider at the end stop at t = {s.k_stop * ts:.3f} s; " + message
                if rec is not None:
                    rec.event(k_last * ts, "warning", "fell", message)
            elif reason == PL_ERROR:
                status, message = "error", self._error_text()
                if rec is not None:
                    rec.event(s.t_fmu, "error", "fmu", message)
            break
        loop_s = time.perf_counter() - t_loop
        self._write_back(failed=reason == PL_ERROR)
        return session.result(trace, status, message, loop_s)

    def _flush(self, trace: Any, c: dict[str, np.ndarray], base: int, n: int,
               ts: float) -> None:
        if n == 0:
            return
        cols: dict[str, Any] = {
            "t": (base + np.arange(n, dtype=np.float64)) * ts,
            "outputs": c["outputs"][:n], "u": c["u"][:n], "u_req": c["u_req"][:n],
            "w": c["w"][:n], "flags": c["flags"][:n]}
        if self.xhat:
            cols["xhat"] = c["xhat"][:n]
        trace.add(cols)

    def _error_text(self) -> str:
        s = self.s
        st = int(s.fmi_status)
        call = _CALLS.get(int(s.fmi_call), "an FMI call")
        if s.fmi_call == 4:
            block: Any = self.session.loop.controller
            msgs = block.fmu.messages
            detail = msgs[-1] if msgs else status_name(st)
            return f"controller FMU at t={s.c_t}: {detail}"
        return call_error(call, st, s.t_fmu, self.session.plant.log)

    def _write_back(self, failed: bool) -> None:
        """The Python objects as the Python loop leaves them (plant, rig, block, estimator)."""
        s, session = self.s, self.session
        plant, rig, loop = session.plant, session.rig, session.loop
        plant.stepped(s.t_fmu, s.fmu_steps, tuple(s.last[:len(OUTPUTS)]), failed=failed)
        for i in range(3):
            plant.inputs[i] = s.inputs[i]
        rig.u = s.rig_u
        rig.F_dist, rig.tau_dist = s.inputs[1], s.inputs[2]
        loop.u = s.loop_u
        loop.held_ticks = s.held_ticks
        block: Any = loop.controller
        flags, k = int(s.c_flags), int(s.c_k)
        if type(block).__name__ == "FmuBlock":  # (export is above cosim: no import)
            block.fmu.t = s.c_t
            block.resume(dataclasses.replace(
                block.state(), x=tuple(s.c_x), u_applied=s.c_uapplied, track=bool(s.c_track),
                reset=bool(s.c_reset), u=s.c_u, u_req=s.c_ureq, w=s.c_w, flags=flags, k=k))
        else:
            from ..control.blocks import BlockState

            block.restore(BlockState(s.c_w, s.c_u, s.c_ureq, flags, k, bool(s.c_tracked)))
        est = session.built.estimator
        if est is not None:
            from ..control.estimator import EstimatorState

            est.restore(EstimatorState(tuple(s.xhat), bool(s.est_started)))
        if self.delay_line is not None:  # the C loop's ring from qpos on is oldest first
            line = np.ctypeslib.as_array((ctypes.c_double * int(s.delay)).from_address(
                int(s.queue))).tolist()
            self.delay_line.pending = line[int(s.qpos):] + line[:int(s.qpos)]

def run_native(session: SimSession, *, progress: Callable[[int], None] | None = None,
               stop_on_fall: bool = True) -> RunResult:
    """One session's run in the C loop (the RunResult the Python loop gives)."""
    nat = NativeRun(session, stop_on_fall=stop_on_fall, record=session.recorder is not None)
    return nat.run(progress)


__all__ = ["NativeLoopError", "NativeRun", "build", "library",
           "library_path", "run_native", "unsupported"]
