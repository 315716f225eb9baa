"""Per-cycle records in bounded memory: a long session keeps a fixed amount of data.

- :class:`~.trace.BoundedTrace`: the per-cycle arrays a result keeps — every sample up to
  ``bound`` samples (:data:`EXACT_SAMPLES`, 10 min at 1 kHz), then an evenly decimated
  trace of at most ``bound`` samples over the whole run;
- :class:`~.metrics.StreamingMetrics`: :func:`pendhil.metrics.response_metrics`
  computed chunk by chunk, used for the metrics of a run longer than the bound;
- :class:`~.timing.TimingSamples`: lateness and latency (s), exact percentiles up to the
  bound, a fixed-bin log histogram beyond it.
"""

from .metrics import StreamingMetrics
from .timing import TimingSamples
from .trace import EXACT_SAMPLES, BoundedTrace

__all__ = ["EXACT_SAMPLES", "BoundedTrace", "StreamingMetrics", "TimingSamples"]
