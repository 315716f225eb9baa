"""plots.plot_response: a PNG for any state count, events, overlays, limits, bad shapes."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from pendhil.plots import plot_response


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_six_states_with_events_overlays_limits(tmp_path):
    t = np.linspace(0, 2, 201)
    X = np.column_stack([np.sin(t * k) for k in range(1, 7)])
    u = np.cos(t)
    path = plot_response(t, X, u, tmp_path / "sub" / "f.png", title="test",
                         events=[(1.0, "kick")], overlays=[("other", t, 0.5 * X, 0.5 * u)],
                         u_limits=2.6, label="main")
    assert path == tmp_path / "sub" / "f.png"
    w, h = png_size(path)
    assert w > 600 and h > 4 * 150  # four panels stacked


@pytest.mark.parametrize("n", [1, 2, 3])
def test_few_states(tmp_path, n):
    t = np.linspace(0, 1, 50)
    path = plot_response(t, np.ones((50, n)), np.zeros(50), tmp_path / "g.png",
                         u_limits=(-1.0, 2.0))
    w, h = png_size(path)
    assert w > 300 and h > 200


def test_more_panels_for_more_states(tmp_path):
    t = np.linspace(0, 1, 20)
    _, h2 = png_size(plot_response(t, np.ones((20, 2)), np.zeros(20), tmp_path / "a.png"))
    _, h6 = png_size(plot_response(t, np.ones((20, 6)), np.zeros(20), tmp_path / "b.png"))
    assert h6 > h2


def test_bad_shapes(tmp_path):
    t = np.linspace(0, 1, 10)
    with pytest.raises(ValueError, match="shapes disagree"):
        plot_response(t, np.ones((9, 2)), np.zeros(10), tmp_path / "x.png")
    with pytest.raises(ValueError, match="overlay"):
        plot_response(t, np.ones((10, 2)), np.zeros(10), tmp_path / "x.png",
                      overlays=[("o", t, np.ones((10, 3)), np.zeros(10))])
