"""What a sweep found: counts and the balanced fraction per design; the study's figure.

The figure (PNG, Agg) has one heat map per design of the balanced fraction over the
spec's two summary axes (a grid axis by its values; a random axis in equal-width bins),
each cell annotated with its fraction and run count, and one histogram per summary
metric with every design's distribution overlaid (balanced runs only).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from ..log.naming import os_error_text
from .results import axis_column
from .spec import SweepError, SweepSpec


def _designs(table: Any) -> list[str]:
    seen: list[str] = []
    for d in table.column("design").to_pylist():
        if d not in seen:
            seen.append(d)
    return seen


def summarize(table: Any) -> dict[str, Any]:
    """``runs``, ``status`` counts (ok, fell, error), ``balanced`` count and fraction, and
    per design the same plus the median of the balanced runs' max |θ|, max |x| and
    settling time."""
    design = np.array(table.column("design").to_pylist(), dtype=object)
    status = np.array(table.column("status").to_pylist(), dtype=object)
    bal = np.array(table.column("balanced").to_pylist(), dtype=bool)

    def block(sel: Any) -> dict[str, Any]:
        n = int(sel.sum())
        out: dict[str, Any] = {"runs": n,
                               "status": {s: int((status[sel] == s).sum())
                                          for s in ("ok", "fell", "error")},
                               "balanced": int(bal[sel].sum()),
                               "balanced_fraction": float(bal[sel].mean()) if n else None}
        for k in ("max_abs_theta", "max_abs_x", "settling_time"):
            v = np.array(table.column(k).to_pylist(), dtype=float)[sel & bal]
            v = v[np.isfinite(v)]
            out[f"median_{k}"] = float(np.median(v)) if len(v) else None
        return out

    doc = block(np.ones(len(design), dtype=bool))
    doc["designs"] = {d: block(design == d) for d in _designs(table)}
    return doc


def _axis(values: list[Any], bins: int, is_random: bool) -> tuple[list[str], Any]:
    """Tick labels and the per-row cell index of one heat-map axis."""
    if not is_random:
        uniq: list[Any] = []
        for v in values:
            if v not in uniq:
                uniq.append(v)
        try:
            uniq.sort()
        except TypeError:
            pass
        labels = [f"{v:.4g}" if isinstance(v, float) else
                  (v if isinstance(v, str) else json.dumps(v)) for v in uniq]
        return labels, np.array([uniq.index(v) for v in values])
    x = np.asarray(values, dtype=float)
    edges = np.linspace(np.nanmin(x), np.nanmax(x), bins + 1)
    idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
    labels = [f"{0.5 * (a + b):.3g}" for a, b in zip(edges[:-1], edges[1:], strict=True)]
    return labels, idx


def write_figure(table: Any, spec: SweepSpec, path: Path) -> Path:
    """The study's figure at ``path`` (see the module doc); returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    designs = _designs(table)
    axes_keys = list(spec.summary.axes) + [""] * (2 - len(spec.summary.axes))
    random_keys = {a.key for a in spec.random}
    metrics = [m for m in spec.summary.metrics if m in table.column_names]
    ncols = max(len(designs), len(metrics), 1)
    fig, axs = plt.subplots(2, ncols, figsize=(3.6 * ncols, 6.4), squeeze=False,
                            layout="constrained")
    design = np.array(table.column("design").to_pylist(), dtype=object)
    bal = np.array(table.column("balanced").to_pylist(), dtype=float)
    cols = [table.column(axis_column(k) or "design").to_pylist() if k else [""] * len(design)
            for k in axes_keys]
    xl, xi = _axis(cols[0], spec.summary.bins, axes_keys[0] in random_keys)
    yl, yi = _axis(cols[1], spec.summary.bins, axes_keys[1] in random_keys)
    image = None
    for j in range(ncols):
        ax = axs[0][j]
        if j >= len(designs):
            ax.axis("off")
            continue
        sel = design == designs[j]
        frac = np.full((len(yl), len(xl)), np.nan)
        count = np.zeros((len(yl), len(xl)), dtype=int)
        for a in range(len(yl)):
            for b in range(len(xl)):
                cell = sel & (yi == a) & (xi == b)
                count[a, b] = int(cell.sum())
                if count[a, b]:
                    frac[a, b] = bal[cell].mean()
        image = ax.imshow(frac, origin="lower", vmin=0.0, vmax=1.0, cmap="RdYlGn",
                          aspect="auto")
        for a in range(len(yl)):
            for b in range(len(xl)):
                if count[a, b]:
                    ax.text(b, a, f"{frac[a, b]:.2f}\n({count[a, b]})", ha="center",
                            va="center", fontsize=7)
        ax.set_xticks(range(len(xl)), xl, fontsize=7, rotation=30)
        ax.set_yticks(range(len(yl)), yl, fontsize=7)
        ax.set_xlabel(axes_keys[0], fontsize=8)
        ax.set_ylabel(axes_keys[1], fontsize=8)
        ax.set_title(f"{designs[j]}: balanced {bal[sel].mean():.2f} of {int(sel.sum())}",
                     fontsize=9)
    if image is not None:
        fig.colorbar(image, ax=axs[0].tolist(), shrink=0.8, label="balanced fraction")
    for j in range(ncols):
        ax = axs[1][j]
        if j >= len(metrics):
            ax.axis("off")
            continue
        v = np.array(table.column(metrics[j]).to_pylist(), dtype=float)
        ok = np.isfinite(v) & (bal > 0)
        if ok.any():
            edges = np.histogram_bin_edges(v[ok], bins=30)
            for d in designs:
                sel = ok & (design == d)
                if sel.any():
                    ax.hist(v[sel], bins=edges, histtype="step", label=d)
        ax.set_xlabel(metrics[j], fontsize=8)
        ax.set_ylabel("balanced runs", fontsize=8)
        ax.tick_params(labelsize=7)
        if j == 0:
            ax.legend(fontsize=7)
    fig.suptitle(f"sweep {spec.name}: {len(design)} runs", fontsize=10)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=90)
    except OSError as exc:
        try:
            path.unlink()  # no half-written figure
        except OSError:
            pass
        raise SweepError(f"cannot write the sweep figure {path}: {os_error_text(exc)} "
                         "(the results table is written)") from None
    finally:
        plt.close(fig)
    return path
