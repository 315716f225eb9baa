"""What the recorder tests share: the estimate's field names and what a session stores
for a step topic."""

from __future__ import annotations

import numpy as np

#: the /estimate topic's fields after t, in the order of eq. (22)
EST_FIELDS = ("x", "x_dot", "theta", "theta_dot", "force", "force_dot")


def as_steps(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """What the session stores for a step topic recorded at ``t`` with ``values`` (rows):
    before each change, the value held until then at the change's time
    (pendhil.log.record.steps; the session's last sample time here is ``t[-1]``)."""
    want_t, want = [t[0]], [values[0]]
    for k in range(1, len(t)):
        if not np.array_equal(values[k], values[k - 1]):
            want_t.append(t[k])
            want.append(values[k - 1])
        want_t.append(t[k])
        want.append(values[k])
    return np.array(want_t), np.array(want)
