"""plots: the figure a control engineer reads — inspected on the returned Figure's Axes
(runs distinguishable, one axis per state with units, event and limit lines, a legend
outside the data, the zoom window), plus the PNG file and the errors."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from pendhil.errors import PendhilError
from pendhil.plots import EVENT_GID, LIMIT_GID, plot_response, response_figure


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def _data(n=6, N=201, t_end=12.0):
    t = np.linspace(0, t_end, N)
    X = np.column_stack([np.sin(t * k) * 10.0 ** (k % 3) for k in range(1, n + 1)])
    return t, X, np.cos(t)


def _data_lines(ax):
    """The plotted runs of an axes (not event/limit markers)."""
    return [ln for ln in ax.get_lines() if ln.get_gid() not in (EVENT_GID, LIMIT_GID)]


def test_each_run_has_its_own_colour_and_style_and_the_legend_names_them():
    t, X, u = _data()
    labels = ["none", "clamping", "back-calculation", "tracking"]
    fig = response_figure(t, X, u, label=labels[0], u_limits=2.6,
                          overlays=[(lab, t, (0.9 - 0.1 * k) * X, 0.5 * u)
                                    for k, lab in enumerate(labels[1:])])
    for ax in fig.axes:
        lines = _data_lines(ax)
        assert len(lines) == 4
        styles = {(ln.get_color(), ln.get_linestyle()) for ln in lines}
        assert len({c for c, _ in styles}) == 4, "runs share a colour"
        assert len({s for _, s in styles}) == 4, "runs share a line style"
    legend_texts = [tx.get_text() for lg in fig.legends for tx in lg.get_texts()]
    for lab in labels:
        assert lab in legend_texts
    assert any("limit" in s and "2.6" in s for s in legend_texts)
    # the legend is a figure legend (outside the panels), not one covering the data
    assert all(ax.get_legend() is None for ax in fig.axes)


def test_one_axis_per_state_with_units_and_u_last():
    t, X, u = _data()
    fig = response_figure(t, X, u)
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    assert len(fig.axes) == 7
    for unit in ("(m)", "(m/s)", "(rad)", "(rad/s)", "(N)", "(N/s)", "(V)"):
        assert sum(unit in s for s in ylabels) == 1, (unit, ylabels)
    # each state axis holds exactly one curve, so its y scale is that state's
    for ax in fig.axes:
        assert len(_data_lines(ax)) == 1
    assert fig.axes[-1].get_xlabel() == "t (s)"
    # the curve in x2's axes is X[:, 1]
    ax2 = next(ax for ax in fig.axes if "(m/s)" in ax.get_ylabel())
    np.testing.assert_allclose(_data_lines(ax2)[0].get_ydata(), X[:, 1])


def test_events_marked_on_every_axes_and_labelled_and_limits_drawn():
    t, X, u = _data()
    fig = response_figure(t, X, u, events=[(8.0, "torque pulse")], u_limits=(-1.0, 2.0))
    for ax in fig.axes:
        ev = [ln for ln in ax.get_lines() if ln.get_gid() == EVENT_GID]
        assert len(ev) == 1 and list(ev[0].get_xdata()) == [8.0, 8.0]
    texts = [a.get_text() for ax in fig.axes for a in ax.texts]
    assert "torque pulse" in texts
    lims = [ln for ln in fig.axes[-1].get_lines() if ln.get_gid() == LIMIT_GID]
    assert sorted(ln.get_ydata()[0] for ln in lims) == [-1.0, 2.0]


def test_zoom_column_shows_the_small_start_next_to_a_big_jump():
    t = np.linspace(0, 16, 1601)
    X = np.zeros((t.size, 6))
    X[:, 2] = np.where(t < 8, 0.01 * np.exp(-t), 1.0 * np.exp(-(t - 8)))  # θ
    u = X[:, 2].copy()
    fig = response_figure(t, X, u, zoom=(0.0, 8.0), events=[(8.0, "x3 += 1")])
    assert len(fig.axes) == 14  # 6 states + u, whole run and zoom
    theta = [ax for ax in fig.axes if "theta" in ax.get_ylabel() and "dot" not in
             ax.get_ylabel()]
    whole, zoomed = sorted(theta, key=lambda ax: ax.get_xlim()[1], reverse=True)
    assert zoomed.get_xlim() == (0.0, 8.0)
    lo, hi = zoomed.get_ylim()
    assert hi < 0.02 and hi > 0.01  # scaled to the 0.01 rad answer, not to the 1 rad jump
    assert whole.get_ylim()[1] > 0.9


def test_png_written_with_parents(tmp_path):
    t, X, u = _data()
    path = plot_response(t, X, u, tmp_path / "sub" / "f.png", title="test",
                         events=[(1.0, "kick")], overlays=[("other", t, 0.5 * X, 0.5 * u)],
                         u_limits=2.6, label="main")
    assert path == tmp_path / "sub" / "f.png"
    w, h = png_size(path)
    assert w > 600 and h > 600


@pytest.mark.parametrize("n", [1, 2, 3])
def test_few_states(tmp_path, n):
    t = np.linspace(0, 1, 50)
    fig = response_figure(t, np.ones((50, n)), np.zeros(50), u_limits=(-1.0, 2.0))
    assert len(fig.axes) == n + 1
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    for i in range(n):
        assert sum(s.endswith(f"$x_{{{i + 1}}}$") for s in ylabels) == 1, ylabels
    w, h = png_size(plot_response(t, np.ones((50, n)), np.zeros(50), tmp_path / "g.png"))
    assert w > 300 and h > 200


def test_unwritable_path_is_a_named_error(tmp_path):
    t, X, u = _data(n=2, N=20)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(PendhilError, match=r"cannot write figure .*file/f\.png"):
        plot_response(t, X, u, blocker / "f.png")


def test_bad_shapes(tmp_path):
    t = np.linspace(0, 1, 10)
    with pytest.raises(ValueError, match="shapes disagree"):
        plot_response(t, np.ones((9, 2)), np.zeros(10), tmp_path / "x.png")
    with pytest.raises(ValueError, match="overlay"):
        plot_response(t, np.ones((10, 2)), np.zeros(10), tmp_path / "x.png",
                      overlays=[("o", t, np.ones((10, 3)), np.zeros(10))])


def test_far_away_u_limits_do_not_flatten_the_command():
    """u of ±0.05 V under ±2.6 V limits: the u axes stay on the data, the legend says so."""
    from pendhil.plots import LIMIT_GID, response_figure

    t = np.linspace(0.0, 1.0, 501)
    X = np.zeros((t.size, 6))
    u = 0.05 * np.sin(2 * np.pi * 3 * t)
    fig = response_figure(t, X, u, u_limits=2.6)
    u_axes = [ax for ax in fig.axes if any(ln.get_gid() == LIMIT_GID for ln in ax.get_lines())]
    assert len(u_axes) == 1
    lo, hi = u_axes[0].get_ylim()
    assert -0.2 < lo < -0.05 and 0.05 < hi < 0.2
    texts = [tx.get_text() for lg in fig.legends for tx in lg.get_texts()]
    assert any("off scale" in s for s in texts)
    # near the limits they are drawn on scale, without the remark
    fig = response_figure(t, X, 40 * u, u_limits=2.6)
    u_axes = [ax for ax in fig.axes if any(ln.get_gid() == LIMIT_GID for ln in ax.get_lines())]
    assert u_axes[0].get_ylim()[1] > 2.6
    texts = [tx.get_text() for lg in fig.legends for tx in lg.get_texts()]
    assert not any("off scale" in s for s in texts)
