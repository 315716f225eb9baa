"""Paper-style response figures (Figs 1, 2, 6–8), written as PNG with matplotlib's Agg.

One function, :func:`plot_response`, shared by ``pendhil paper``, ``pendhil sim`` and
``pendhil analyze``. It never touches pyplot's global state or a display: it builds a
:class:`matplotlib.figure.Figure` on an Agg canvas, so it is safe in threads and on CI.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .plant import STATE_NAMES, STATE_UNITS

#: (label, t, X, u) of a run drawn over the main one.
Overlay = tuple[str, ArrayLike, ArrayLike, ArrayLike]

_COLORS = ("tab:blue", "tab:red")


def _labels(n: int, state_labels: Sequence[str] | None) -> list[str]:
    if state_labels is not None:
        if len(state_labels) != n:
            raise ValueError(f"state_labels has {len(state_labels)} names for {n} states")
        return list(state_labels)
    if n == len(STATE_NAMES):
        return [f"x{i + 1} = {nm} ({un})" for i, (nm, un) in
                enumerate(zip(STATE_NAMES, STATE_UNITS, strict=True))]
    return [f"x{i + 1}" for i in range(n)]


def plot_response(
    t: ArrayLike,
    X: ArrayLike,
    u: ArrayLike,
    path: str | Path,
    *,
    title: str = "",
    events: Sequence[tuple[float, str]] = (),
    overlays: Sequence[Overlay] | None = None,
    u_limits: tuple[float, float] | float | None = None,
    state_labels: Sequence[str] | None = None,
    label: str = "",
) -> Path:
    """Write a PNG of the states and the control signal; return its path.

    Layout like the paper's Figs 6–8: one panel per pair of states (x1,x2 / x3,x4 /
    x5,x6 for the pendulum; x1,x2 / x3 for three states …) and a last panel with u.
    ``X`` is N×n (N = len(t)), ``u`` length N. ``events`` are (time, label) pairs drawn
    as vertical dotted lines on every panel (e.g. the disturbance at 8 s); ``overlays``
    are other runs (label, t, X, u) drawn dashed over the main run (``label`` names the
    main run in the legend); ``u_limits`` draws the actuator limits (a number means ±).
    Parent directories are created. Raises ValueError on inconsistent shapes.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t_ = np.asarray(t, dtype=float).ravel()
    X_ = np.asarray(X, dtype=float)
    if X_.ndim == 1:
        X_ = X_.reshape(-1, 1)
    u_ = np.asarray(u, dtype=float).ravel()
    if X_.shape[0] != t_.size or u_.size != t_.size:
        raise ValueError(f"shapes disagree: t {t_.shape}, X {X_.shape}, u {u_.shape}")
    n = X_.shape[1]
    names = _labels(n, state_labels)
    runs: list[tuple[str, np.ndarray, np.ndarray, np.ndarray, str]] = [
        (label, t_, X_, u_, "-")]
    for lab, ot, oX, ou in overlays or ():
        oX_ = np.asarray(oX, dtype=float).reshape(len(np.asarray(ot)), -1)
        if oX_.shape[1] != n:
            raise ValueError(f"overlay {lab!r} has {oX_.shape[1]} states, main run {n}")
        runs.append((lab, np.asarray(ot, dtype=float).ravel(), oX_,
                     np.asarray(ou, dtype=float).ravel(), "--"))

    pairs = [list(range(i, min(i + 2, n))) for i in range(0, n, 2)]
    n_panels = len(pairs) + 1
    fig = Figure(figsize=(7.5, 2.1 * n_panels + 0.6), dpi=110)
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_panels, 1, sharex=True)
    axes = np.atleast_1d(axes)
    letters = "abcdefghij"
    for k, (ax, idx) in enumerate(zip(axes[:-1], pairs, strict=True)):
        for j, i in enumerate(idx):
            for r, (lab, rt, rX, _, ls) in enumerate(runs):
                tag = names[i] if not lab else f"{names[i]} — {lab}"
                ax.plot(rt, rX[:, i], ls, color=_COLORS[j], lw=1.2 if r == 0 else 1.0,
                        alpha=1.0 if r == 0 else 0.7, label=tag)
        ax.set_ylabel(f"({letters[k]})")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    ax_u = axes[-1]
    u_name = "u (V)" if n == len(STATE_NAMES) else "u"
    for r, (lab, rt, _, ru, ls) in enumerate(runs):
        ax_u.plot(rt, ru, ls, color="k" if r == 0 else "tab:green", lw=1.2 if r == 0 else 1.0,
                  label=u_name if not lab else f"{u_name} — {lab}")
    if u_limits is not None:
        lo, hi = ((-abs(u_limits), abs(u_limits)) if isinstance(u_limits, (int, float))
                  else u_limits)
        for lim in (lo, hi):
            ax_u.axhline(lim, color="tab:orange", ls=":", lw=1.0)
    ax_u.set_ylabel(f"({letters[len(pairs)]}) u")
    ax_u.set_xlabel("t (s)")
    ax_u.grid(True, alpha=0.3)
    ax_u.legend(loc="upper right", fontsize=7)
    for te, lab in events:
        for ax in axes:
            ax.axvline(te, color="0.4", ls=":", lw=1.0)
        axes[0].annotate(lab, (te, 1.0), xycoords=("data", "axes fraction"),
                         xytext=(3, -10), textcoords="offset points", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png")
    return out
