"""``SensorDecoder``: the newest Encoder and Pressure samples (the listener's slots) as one
``Measurement`` in SI units — validity, staleness and the sample's time on the session
clock. The controller node's receive side hands it the slots; it holds no bus."""

from __future__ import annotations

import math

from ..loop import Measurement
from .contract import WireContract
from .listener import Slot


class SensorDecoder:
    """Decode for ``contract`` with piston area ``A_p`` (m², F = A_p (p_A − p_B), N);
    ``max_age`` (s): a sample older than this is stale and the measurement invalid.

    ``sensor_index``: the signal indices (Encoder: x, θ, valid bits; Pressure: p_A, p_B,
    valid bits); ``x_valid`` (m): x strictly inside it is a measurement; ``sample_ages``
    (s): the encoder's and the pressure sample's age at the last :meth:`decode`.
    """

    def __init__(self, contract: WireContract, A_p: float, max_age: float) -> None:
        c = contract
        self.A_p = A_p
        self.max_age = max_age
        e, p = c.encoder.index, c.pressure.index
        # pairing: the Pressure frame's SampleTime is the high byte of the Encoder's of the
        # same rig cycle; (encoder index, pressure index, pressure stamp resolution)
        er, pr = c.encoder.roles, c.pressure.roles
        self._pair = ((er["stamp"], pr["stamp"], c.pressure.signals[pr["stamp"]].scale)
                      if "stamp" in er and "stamp" in pr else None)
        self._ix = (e["Position"], e["Angle"], e["PositionValid"], e["AngleValid"])
        # a position at (or one count inside) the ends of the signal's range is the encoder
        # saturated — the slider may be anywhere beyond — not a measurement: x must lie
        # strictly between these (half a count of margin against float round-off)
        x_lo, x_hi = c.signal_range("encoder", "Position")
        q_x = c.encoder.signals[e["Position"]].scale
        self.x_valid = (x_lo + 1.5 * q_x, x_hi - 1.5 * q_x)
        self._ip = (p["PressureA"], p["PressureB"], p["PressureAValid"], p["PressureBValid"])
        self.sensor_index = (self._ix, self._ip)
        self.sample_ages = (math.nan, math.nan)

    def decode(self, enc: Slot | None, pres: Slot | None, now: float,
               stamp_wrap: float) -> Measurement:
        """The measurement of the newest samples at session time ``now`` (s); see
        :meth:`~.controller_node.ControllerNode.read` for what is valid and the times.
        ``stamp_wrap`` (s): the period after which the SampleTime wraps."""
        if enc is None or pres is None:
            return Measurement(now, math.nan, math.nan, math.nan, False, None, math.nan)
        ix, ip = self._ix, self._ip
        ev, pv = enc.values, pres.values
        t_rx = enc.t_rx if enc.t_rx > pres.t_rx else pres.t_rx
        t_pres = pres.t_sample
        pair = self._pair
        if pair is not None:
            # how much older the pressure sample is than the encoder sample (rig clock):
            # catches a pressure frame held back by a constant delay, which its own
            # arrival stamps cannot tell from the link's usual transit time
            lag = (ev[pair[0]] - pv[pair[1]]) % stamp_wrap - pair[2]
            if 0.0 < lag < 0.5 * stamp_wrap and enc.t_sample - lag < t_pres:
                t_pres = enc.t_sample - lag
        t_old = enc.t_sample if enc.t_sample < t_pres else t_pres
        self.sample_ages = (now - enc.t_sample, now - t_pres)
        x = ev[ix[0]]
        x_lo, x_hi = self.x_valid
        valid = (now - t_old <= self.max_age and ev[ix[2]] == 1.0 and ev[ix[3]] == 1.0
                 and pv[ip[2]] == 1.0 and pv[ip[3]] == 1.0 and x_lo < x < x_hi)
        F = self.A_p * (pv[ip[0]] - pv[ip[1]])
        # t: when the encoder sampled (its SampleTime on our clock), t_rx: newest arrival
        return Measurement(enc.t_sample, x, ev[ix[1]], F, valid, None, t_rx)
