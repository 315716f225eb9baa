"""The recorder's typed recording methods: one per recorded topic of the topic table.

:class:`TopicMethods` declares them (the base of :class:`~pendhil.log.Recorder`), each
with one parameter per field of its topic in table order (``t`` first; the CAN frame's
dlc is ``len(data)``): mypy checks callers against these. Each is replaced per recorder
by a closure the ring generates with exactly these parameters
(:meth:`pendhil.log.record.ring.Producer.writers_for`); the bodies below are what runs
after close. :data:`METHOD_PARAMS` is checked against the table at import (a topic
without its method, or with other parameters, is a
:class:`~pendhil.log.topics.TopicTableError` naming it) and by
``tests/log/test_topic_table.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..topics import RECORDED, TopicTableError


class TopicMethods:
    """The typed per-topic recording methods (see the module docstring)."""

    def plant(self, t: float, x: float, x_dot: float, theta: float, theta_dot: float,
              F: float, F_dot: float, p_A: float, p_B: float, F_fr: float) -> None:
        """True plant state (SI; pressures in Pa, F_fr the friction force)."""

    def measurement(self, t: float, x: float, theta: float, F: float, valid: bool) -> None:
        """Measured outputs y = [x, θ, F] (eq. 25); valid False for stale/rejected data."""

    def estimate(self, t: float, x: float, x_dot: float, theta: float, theta_dot: float,
                 F: float, F_dot: float) -> None:
        """State estimate x̂ (order of eq. 22), stored under the plant state's names."""

    def controller(self, t: float, u_req: float, u_applied: float, w: float,
                   flags: int) -> None:
        """Requested and applied u (V), integrator w (V), flags (pendhil.loop.FLAG_*)."""

    def disturbance(self, t: float, F_dist: float, tau_dist: float) -> None:
        """External disturbance force (N) and torque (N·m)."""

    def can(self, t: float, can_id: int, data: bytes, rx: bool, cls: int) -> None:
        """A raw classic CAN frame (≤ 8 data bytes); rx True = received; cls its class."""

    def timing(self, t: float, lateness: float, cycle: float, latency: float,
               overrun: bool) -> None:
        """Loop timing in seconds; overrun True when the tick missed its deadline."""


class FirstCall:
    """A topic method ``key`` of ``rec`` until its first call, which has ``make((key,))``
    generate it (an attribute of ``rec`` then) and records through it: a virtual-clock
    :class:`~pendhil.log.Recorder` generates each only when it is used. Its signature is
    the declared method's (:class:`TopicMethods`), as the generated one's is."""

    __slots__ = ("_key", "_make", "_rec")

    def __init__(self, rec: object, key: str,
                 make: Callable[[tuple[str, ...]], None]) -> None:
        self._rec, self._key, self._make = rec, key, make

    def __call__(self, *args: Any) -> None:
        rec, key = self._rec, self._key
        if getattr(rec, key) is self:
            self._make((key,))
        getattr(rec, key)(*args)

    @property
    def __signature__(self) -> Any:
        import inspect

        sig = inspect.signature(getattr(TopicMethods, self._key))
        return sig.replace(parameters=list(sig.parameters.values())[1:])


#: the CDR values a method's arguments become, where they are not the arguments themselves
VALUES: dict[str, str] = {"can": "t, can_id, len(data), rx, cls, bytes(data)"}


def _method_params() -> dict[str, tuple[str, ...]]:
    """Each recorded topic's typed method → its parameters (no self);
    :class:`~pendhil.log.topics.TopicTableError` naming the topic when a topic has no
    method or its method does not take the topic's fields."""
    out: dict[str, tuple[str, ...]] = {}
    for spec in RECORDED:
        method = getattr(TopicMethods, spec.key, None)
        if not callable(method):
            raise TopicTableError(f"topic {spec.topic}: Recorder has no typed method "
                                  f"{spec.key}(t, …) to record it")
        code = method.__code__  # its parameters in order (inspect.signature: 7× slower)
        params = code.co_varnames[1:code.co_argcount]
        want = len(spec.fields) - (1 if spec.key in VALUES else 0)
        if len(params) != want or params[:1] != ("t",):
            raise TopicTableError(f"topic {spec.topic}: Recorder.{spec.key} takes "
                                  f"{params}, not its {want} fields (t first)")
        out[spec.key] = params
    return out


#: topic key → the parameters of its typed recording method (and of the closure)
METHOD_PARAMS: dict[str, tuple[str, ...]] = _method_params()
