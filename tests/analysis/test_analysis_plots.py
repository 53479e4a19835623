"""Figures: PNG size, smoothing, and the paper's figure numbering."""
from __future__ import annotations

import struct

import numpy as np
import pytest

from pts_torchrl.analysis.figures import FIGURES, figure_filename, figure_number, figure_title
from pts_torchrl.analysis.plots import plot_curves, smooth, write_figures
from pts_torchrl.analysis.results import EpisodeTable, curve_rows


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_plot_writes_png_of_expected_size(tmp_path):
    rng = np.random.default_rng(0)
    curves = {"base": rng.normal(500, 50, (5, 30)), "pts": rng.normal(300, 50, (5, 30))}
    path = plot_curves(curves, tmp_path / "f.png", title="Fig. 2: MC3D after 25 source episodes",
                       y_label="Steps per episode", smoothing=5, size_px=(640, 400))
    assert _png_size(path) == (640, 400)
    assert _png_size(plot_curves(curves, tmp_path / "g.png", title="t", y_label="y")) == (800, 500)


def test_smooth_is_trailing_mean():
    np.testing.assert_allclose(smooth(np.array([[1.0, 3.0, 5.0, 7.0]]), 2), [[1.0, 2.0, 4.0, 6.0]])
    with pytest.raises(ValueError):
        smooth(np.ones((1, 3)), 0)


def test_figure_numbers():
    assert sorted(FIGURES.values()) == list(range(1, 10))
    assert figure_number("mountain_car", "source", 0) == 1
    assert figure_number("mountain_car", "target", 100) == 3
    assert figure_number("cart_pole", "target", 25) == 5
    assert figure_number("mario", "target", 10) == 8
    assert figure_number("mario", "target", 25) is None
    assert figure_title("mountain_car", "target", 25) == "Fig. 2: MC3D after 25 source episodes"
    assert figure_title("mario", "source", 0) == "Fig. 7: Mario without enemies (source task)"
    assert figure_filename("cart_pole", "target", 100) == "fig6_cart_pole_target_100.png"
    assert figure_filename("mario", "target", 50) == "extra_mario_target_50.png"


def test_write_figures_one_png_per_figure(tmp_path):
    ones = np.ones((3, 12))
    rows = curve_rows("mc", "source", 0, "base", ones * 200, -ones * 200)
    for m in ("pts", "base"):
        rows += curve_rows("mc", "target", 25, m, ones * 300, -ones * 300)
    written = write_figures(EpisodeTable.from_rows(rows), "mc", "mountain_car", ("base", "pts"), tmp_path)
    assert sorted(p.name for p in written.values()) == ["fig1_mountain_car_source.png",
                                                         "fig2_mountain_car_target_25.png"]
    assert all(p.exists() for p in written.values())
