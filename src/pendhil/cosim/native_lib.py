"""The native loop in ``libpendhil_loop``: its prototypes, which runs it can drive, and the
``pl_loop`` structure it is handed (the ctypes twin of ``native/loop.h``). The run itself
is :mod:`pendhil.cosim.native`, which re-exports these names; where the library is and how
it is built is :mod:`pendhil.clib` (re-exported here too).

A run the C loop cannot drive (a block other than ``StatePI``/``StateP``/the controller
FMU, an estimator of other than 6 states, a set-point) runs in Python: :func:`unsupported`
says why.
"""

from __future__ import annotations

import ctypes
import functools
import logging
from typing import TYPE_CHECKING

from ..clib import NativeLoopError, library_path, load
from .plant import OUTPUTS
from .rig import QuantisingSensors, WireSensors

if TYPE_CHECKING:
    from .session import SimSession


log = logging.getLogger(__name__)

LAYOUT_VERSION = 3
MAX_OUT = 32  # PL_MAX_OUT

_d, _i, _p = ctypes.c_double, ctypes.c_int64, ctypes.c_void_p


class PlLoop(ctypes.Structure):
    """``pl_loop`` of ``native/loop.h``, field for field (the order is the contract)."""

    _fields_ = [
        ("comp", _p), ("set_real", _p), ("do_step", _p), ("get_real", _p),
        ("vr_in", _p), ("in_index", _p), ("in_scale", _p), ("in_offset", _p),
        ("vr_out", _p), ("out_scale", _p), ("out_offset", _p),
        ("n_in", _i), ("in_mapped", _i), ("out_mapped", _i),
        ("inputs", _d * 3), ("n_out", _i), ("ix", _i), ("itheta", _i), ("iF", _i),
        ("ipA", _i), ("ipB", _i), ("last", _d * MAX_OUT), ("t_fmu", _d), ("fmu_steps", _i),
        ("fmi_call", _i), ("fmi_status", _i),
        ("ts", _d), ("k", _i), ("n_steps", _i), ("fall", _d), ("stop_x", _d),
        ("k_stop", _i), ("stop_events", _i), ("resume", _i),
        ("sensor_kind", _i), ("q", _d * 3), ("sigma", _d * 3), ("noise", _p),
        ("noise_rows", _i), ("noise_pos", _i),
        ("w_offset", _d * 4), ("w_scale", _d * 4), ("w_min", _d * 4), ("w_max", _d * 4),
        ("w_mult", _d * 4), ("A_p", _d), ("full_state", _i),
        ("est_kind", _i), ("est_p", _i), ("est_started", _i), ("est_init_first", _i),
        ("phi", _d * 36), ("gam", _d * 6), ("m", _d * 18), ("ad", _d * 36), ("bd", _d * 6),
        ("cpinv", _d * 18), ("xhat", _d * 6),
        ("ctrl_kind", _i), ("aw_mode", _i), ("on_fault_safe", _i),
        ("c_flags", _i), ("c_k", _i), ("c_tracked", _i),
        ("kp", _d * 6), ("tki", _d * 6),
        ("tkb", _d), ("du", _d), ("u_min", _d), ("u_max", _d), ("u_safe", _d),
        ("c_u", _d), ("c_ureq", _d), ("c_w", _d),
        ("c_comp", _p), ("c_set_real", _p), ("c_set_bool", _p), ("c_do_step", _p),
        ("c_get_real", _p), ("c_get_int", _p), ("c_vr", _p), ("c_t", _d), ("c_ts", _d),
        ("c_x", _d * 6), ("c_uapplied", _d), ("c_track", _i), ("c_reset", _i),
        ("loop_u", _d), ("rig_u", _d), ("held_ticks", _i), ("track_force", _i),
        ("f_max", _d), ("u_force", _d), ("u_valve", _d),
        ("delay", _i), ("queue", _p), ("qpos", _i),
        ("edges", _p), ("dvalues", _p), ("n_edges", _i), ("next_change", _d),
        ("edge_tol", _d),
        ("row", _i), ("cap", _i), ("o_outputs", _p), ("o_u", _p), ("o_ureq", _p),
        ("o_w", _p), ("o_flags", _p), ("o_xhat", _p),
        ("o_tm", _p), ("o_meas", _p), ("o_valid", _p), ("o_xraw", _p), ("o_uapplied", _p),
    ]


@functools.cache
def library() -> ctypes.CDLL:
    """``libpendhil_loop``, loaded once; raises :class:`NativeLoopError`."""
    lib = load()
    lib.pl_layout_version.restype = ctypes.c_int64
    lib.pl_sizeof.restype = ctypes.c_int64
    lib.pl_run.restype = ctypes.c_int64
    lib.pl_run.argtypes = [ctypes.POINTER(PlLoop)]
    if lib.pl_layout_version() != LAYOUT_VERSION or lib.pl_sizeof() != ctypes.sizeof(PlLoop):
        raise NativeLoopError(f"{library_path()} does not match this pendhil (layout "
                              f"{lib.pl_layout_version()}, {lib.pl_sizeof()} bytes); "
                              "rebuild it (delete it to have it rebuilt)")
    return lib


# ---- what runs natively ------------------------------------------------------------------
def unsupported(session: SimSession) -> str | None:
    """Why this session's run cannot run in the native loop (None: it can)."""
    from ..control import StateP, StatePI

    loop, built = session.loop, session.built
    block = loop.controller
    fmu_block = type(block).__name__ == "FmuBlock"
    if not (isinstance(block, (StatePI, StateP)) or fmu_block):
        return f"the control block {type(block).__name__} has no native twin"
    if not fmu_block and getattr(block, "n", 0) != 6:
        return "the control block does not have 6 states"
    if loop.ref is not None:
        return "a state set-point"
    est = built.estimator
    if est is not None and (est.n != 6 or not 1 <= est.C.shape[0] <= 3):
        return "the estimator does not have 6 states and at most 3 outputs"
    if loop.estimator is not est:
        return "the loop's estimator is not the run's"
    if session.plant.model_description.fmiVersion != "2.0":
        return "an FMI 3.0 plant (the C loop calls the FMI 2.0 functions)"
    if len(OUTPUTS) > MAX_OUT or session.plant.output_count != len(OUTPUTS):
        return f"the plant reads {session.plant.output_count} outputs (at most {MAX_OUT})"
    sensors = session.rig.sensors
    if sensors is not None and not isinstance(sensors, (QuantisingSensors, WireSensors)):
        return f"the sensors {type(sensors).__name__} have no native twin"
    from .session import DelayedRig

    if loop.rig is not session.rig and not (isinstance(loop.rig, DelayedRig)
                                            and loop.rig.rig is session.rig):
        return "the loop drives another rig than the session's"
    return None
