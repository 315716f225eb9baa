"""Paper-style response figures (Figs 1, 2, 6–8), written as PNG (or PDF, SVG) with
matplotlib's Agg.

One pair of functions shared by ``pendhil paper``, ``pendhil sim`` and ``pendhil analyze``:
:func:`response_figure` builds the :class:`matplotlib.figure.Figure` (tests inspect it),
:func:`plot_response` builds and writes it. Neither touches pyplot's global state or a
display (a Figure on an Agg canvas), so both are safe in threads and on CI.

Layout (why): the paper pairs the states per panel (x1,x2 / x3,x4 / x5,x6), but x [m] and
ẋ [m/s] on one axis make x a flat line, and twin y-axes with several runs leave the reader
guessing which curve belongs to which scale. So each state gets its OWN axes with the unit
on the y label, arranged in the paper's pairs (row (a) holds x1 | x2, row (b) x3 | x4 …),
and u gets the last row. With ``zoom=(t0, t1)`` every quantity gets one row: the whole run
left, the window t0–t1 (own y scale) right — e.g. the 0–8 s answer to θ0 = 0.01 next to
the 1 rad jump of Figs 6–8. Runs differ in colour AND line style (readable in grey print);
one legend, outside the data under the panels, names the runs and the u limits.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .errors import PendhilError
from .plant import STATE_NAMES

#: (label, t, X, u) of a run drawn over the main one.
Overlay = tuple[str, ArrayLike, ArrayLike, ArrayLike]

#: Per run r: colour _COLORS[r % 10], style _STYLES[r % 4] (main run: blue, solid).
_COLORS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange", "tab:brown",
           "tab:pink", "tab:gray", "tab:olive", "tab:cyan")
_STYLES = ("-", "--", "-.", ":")

#: y labels of the pendulum's states (eq. 22 order), units in parentheses.
PENDULUM_LABELS = (r"$x_1 = x$ (m)", r"$x_2 = \dot x$ (m/s)", r"$x_3 = \theta$ (rad)",
                   r"$x_4 = \dot\theta$ (rad/s)", r"$x_5 = F$ (N)", r"$x_6 = \dot F$ (N/s)")

#: gid of the vertical event lines and of the u-limit lines (tests and tools find them).
EVENT_GID = "event"
LIMIT_GID = "u-limit"


class FigureError(PendhilError):
    """A figure could not be written (path not writable, unsupported file type …)."""


#: file suffix → matplotlib format: the figure is written in the format its name says
FIGURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


# the fixed layout of :func:`response_figure`, in inches (labels 8–9 pt, title 11 pt)
_MARGIN_LEFT_IN = 0.85   # y tick numbers and the y label
_MARGIN_RIGHT_IN = 0.15
_MARGIN_TOP_IN = 0.3     # event labels sit inside the top axes; zoom titles above them
_TITLE_IN = 0.3
_MARGIN_BOTTOM_IN = 0.85  # x tick numbers, "t (s)" and one legend row
_HSPACE_IN = 0.22
_WSPACE_IN = 0.75


def figure_format(path: str | Path) -> str:
    """The matplotlib format named by ``path``'s suffix (case-insensitive), or
    :class:`FigureError` naming the path and the supported suffixes."""
    suffix = Path(path).suffix.lower()
    fmt = FIGURE_FORMATS.get(suffix)
    if fmt is None:
        kinds = ", ".join(FIGURE_FORMATS)
        got = f"'{suffix}'" if suffix else "no suffix"
        raise FigureError(f"figure {path}: {got} is not a figure type pendhil writes "
                          f"(use {kinds})")
    return fmt


def run_style(r: int) -> tuple[str, str]:
    """(colour, line style) of run number r (0 = the main run)."""
    return _COLORS[r % len(_COLORS)], _STYLES[r % len(_STYLES)]


def _labels(n: int, state_labels: Sequence[str] | None) -> list[str]:
    if state_labels is not None:
        if len(state_labels) != n:
            raise ValueError(f"state_labels has {len(state_labels)} names for {n} states")
        return list(state_labels)
    if n == len(STATE_NAMES):
        return list(PENDULUM_LABELS)
    return [f"$x_{{{i + 1}}}$" for i in range(n)]


def _limit_label(limits: tuple[float, float], u_label: str) -> str:
    """'u limits ±2.609 V' (or 'u limits −1 / +2 V'), the unit taken from the u label."""
    unit = " V" if u_label.endswith("(V)") else ""
    lo, hi = limits
    if abs(lo + hi) <= 1e-12 * max(abs(hi), 1.0):
        return f"u limits ±{hi:.4g}{unit}"
    return f"u limits {lo:+.4g} / {hi:+.4g}{unit}"


def _ylim(curves: list[tuple[np.ndarray, np.ndarray]], t0: float, t1: float
          ) -> tuple[float, float] | None:
    """y range of the curves inside [t0, t1) with 8 % margin (None when empty)."""
    vals = [y[(t >= t0) & (t < t1)] for t, y in curves]
    vals = [v[np.isfinite(v)] for v in vals]
    vals = [v for v in vals if v.size]
    if not vals:
        return None
    lo = min(float(v.min()) for v in vals)
    hi = max(float(v.max()) for v in vals)
    pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-12) * 0.1 + 1e-12
    return lo - pad, hi + pad


def response_figure(
    t: ArrayLike,
    X: ArrayLike,
    u: ArrayLike,
    *,
    title: str = "",
    events: Sequence[tuple[float, str]] = (),
    overlays: Sequence[Overlay] | None = None,
    u_limits: tuple[float, float] | float | None = None,
    state_labels: Sequence[str] | None = None,
    label: str = "",
    zoom: tuple[float, float] | None = None,
    u_label: str | None = None,
) -> Any:
    """The figure of :func:`plot_response` (a matplotlib Figure on an Agg canvas).

    ``X`` is N×n (N = len(t)), ``u`` length N. Every state has its own axes whose y label
    carries the unit; the last row is u. ``overlays`` (label, t, X, u) are more runs, each
    with its own colour and line style; ``label`` names the main run. ``events`` (time,
    label) are vertical dotted lines on every axes (gid ``EVENT_GID``), labelled on the top
    row. ``u_limits`` (a number means ±) are dashed horizontal lines in the u axes (gid
    ``LIMIT_GID``) named in the legend. ``zoom`` = (t0, t1) adds a right-hand column with
    that time window. Raises ValueError on inconsistent shapes.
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
    runs: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = [(label, t_, X_, u_)]
    for lab, ot, oX, ou in overlays or ():
        ot_ = np.asarray(ot, dtype=float).ravel()
        oX_ = np.asarray(oX, dtype=float).reshape(ot_.size, -1)
        ou_ = np.asarray(ou, dtype=float).ravel()
        if oX_.shape[1] != n:
            raise ValueError(f"overlay {lab!r} has {oX_.shape[1]} states, main run {n}")
        if ou_.size != ot_.size:
            raise ValueError(f"overlay {lab!r}: u has {ou_.size} samples, t {ot_.size}")
        runs.append((lab, ot_, oX_, ou_))
    if u_label is None:
        u_label = "u (V)" if n == len(STATE_NAMES) else "u"
    limits: tuple[float, float] | None = None
    if u_limits is not None:
        limits = ((-abs(float(u_limits)), abs(float(u_limits)))
                  if isinstance(u_limits, (int, float)) else
                  (float(u_limits[0]), float(u_limits[1])))

    # the grid: cells[row][col] = quantity index (0..n-1 states, n = u) or None
    if zoom is None:
        ncols = 2 if n > 1 else 1
        cells: list[list[int | None]] = [
            [i, i + 1 if i + 1 < n else None][:ncols] for i in range(0, n, ncols)]
        cells.append([n] + [None] * (ncols - 1))
    else:
        ncols = 2
        cells = [[i, i] for i in range(n + 1)]
    nrows = len(cells)
    width = 10.0 if ncols == 2 else 7.5
    height = 1.9 * nrows + 1.0
    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    # a fixed layout in inches instead of matplotlib's constrained layout: the label sizes
    # are known, and the layout solver cost more than drawing the whole figure
    top_in = _MARGIN_TOP_IN + (_TITLE_IN if title else 0.0) + (_TITLE_IN if zoom else 0.0)
    axes_h = (height - top_in - _MARGIN_BOTTOM_IN - _HSPACE_IN * (nrows - 1)) / nrows
    axes_w = (width - _MARGIN_LEFT_IN - _MARGIN_RIGHT_IN - _WSPACE_IN * (ncols - 1)) / ncols
    grid = fig.add_gridspec(
        nrows, ncols, left=_MARGIN_LEFT_IN / width, right=1 - _MARGIN_RIGHT_IN / width,
        top=1 - top_in / height, bottom=_MARGIN_BOTTOM_IN / height,
        hspace=_HSPACE_IN / axes_h, wspace=_WSPACE_IN / axes_w)
    letters = "abcdefghijklmnopqrstuvwxyz"
    axes = []
    top_row = []
    share: dict[bool, Any] = {}  # one time axis per column kind (whole run / zoom window)
    for row, quantities in enumerate(cells):
        for col, q in enumerate(quantities):
            if q is None:
                continue
            span = q == n and zoom is None and ncols == 2
            window = zoom if (zoom is not None and col == 1) else None
            ax = fig.add_subplot(grid[row, :] if span else grid[row, col],
                                 sharex=share.get(window is not None))
            share.setdefault(window is not None, ax)
            axes.append(ax)
            if row == 0:
                top_row.append(ax)
            curves = []
            for r, (lab, rt, rX, ru) in enumerate(runs):
                color, ls = run_style(r)
                y = ru if q == n else rX[:, q]
                ax.plot(rt, y, ls, color=color, lw=1.3 if r == 0 else 1.1,
                        label=lab or "_nolegend_")
                curves.append((rt, y))
            if q == n and limits is not None:
                # limits far outside the command would flatten u to a line: keep the
                # axes on the data and say in the legend that the limits are off scale
                t_lo = min(float(np.nanmin(ct)) for ct, _ in curves)
                t_hi = max(float(np.nanmax(ct)) for ct, _ in curves)
                data_y = _ylim(curves, t_lo, np.nextafter(t_hi, np.inf))
                off = data_y is not None and \
                    max(abs(data_y[0]), abs(data_y[1])) < 0.25 * min(abs(v) for v in limits)
                for k, lim in enumerate(limits):
                    ax.axhline(lim, color="0.35", ls=(0, (6, 3)), lw=0.9, gid=LIMIT_GID,
                               label="_nolegend_" if k else _limit_label(limits, u_label)
                               + (" (off scale)" if off else ""))
                if off and window is None and data_y is not None:
                    ax.set_ylim(*data_y)
            tag = f"({letters[row]}) " if col == 0 or zoom is not None else ""
            ax.set_ylabel(tag + (u_label if q == n else names[q]), fontsize=9)
            if window is not None:
                ax.set_xlim(*window)
                lim_y = _ylim(curves, *window)
                if lim_y is not None:
                    ax.set_ylim(*lim_y)
                if row == 0:
                    ax.set_title(f"zoom {window[0]:g}–{window[1]:g} s", fontsize=9)
            elif zoom is not None and row == 0:
                ax.set_title("whole run", fontsize=9)
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelsize=8)
            if row == nrows - 1:
                ax.set_xlabel("t (s)", fontsize=9)
            elif not span:  # the time axis is shared: its numbers under the last row only
                ax.tick_params(labelbottom=False)
    for ax in axes:
        for te, _lab in events:
            lo, hi = ax.get_xlim()
            if lo <= te < hi:
                ax.axvline(te, color="0.3", ls=":", lw=1.0, gid=EVENT_GID)
    for ax in top_row:
        lo, hi = ax.get_xlim()
        for te, lab in events:
            if lo <= te < hi:
                ax.annotate(lab, (te, 1.0), xycoords=("data", "axes fraction"),
                            xytext=(3, -11), textcoords="offset points", fontsize=7,
                            color="0.2", bbox={"boxstyle": "square,pad=0.1", "fc": "white",
                                               "ec": "none", "alpha": 0.8})
    handles: list[Any] = []
    seen: set[str] = set()
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            if lab not in seen:
                seen.add(lab)
                handles.append(h)
    if title:
        fig.suptitle(title, fontsize=11)
    if handles:  # outside the data, under the panels (the top holds title and event labels)
        fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0),
                   ncol=min(len(handles), 5), fontsize=8, frameon=False)
    return fig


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
    zoom: tuple[float, float] | None = None,
) -> Path:
    """Write :func:`response_figure` to ``path`` in the format its suffix names (PNG, PDF or
    SVG: :data:`FIGURE_FORMATS`); return the path.

    Parent directories are created. Raises ValueError on inconsistent shapes and
    :class:`FigureError` (a PendhilError naming the path) for another suffix (before the
    figure is built) or when it cannot be written.
    """
    fmt = figure_format(path)
    fig = response_figure(t, X, u, title=title, events=events, overlays=overlays,
                          u_limits=u_limits, state_labels=state_labels, label=label,
                          zoom=zoom)
    out = Path(path)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, format=fmt)
    except OSError as exc:
        raise FigureError(f"cannot write figure {out}: {exc.strerror or exc}") from None
    return out
