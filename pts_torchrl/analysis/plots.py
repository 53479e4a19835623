"""Learning-curve figures: mean over trials with a shaded 95% confidence band, one line per method.

Drawn with matplotlib's object API on an Agg canvas (no pyplot, no display, no global backend
change). One PNG per paper figure (see :mod:`pts_torchrl.analysis.figures` for names and titles).

Example:
    >>> import numpy as np
    >>> path = plot_curves({"base": np.ones((3, 20))}, "/tmp/f.png", title="Fig. 1: MC2D (source task)",
    ...                    y_label="Steps per episode")
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from pts_torchrl._atomic import save_figure
from pts_torchrl.analysis.figures import FAMILIES, Family, figure_filename, figure_title
from pts_torchrl.analysis.results import EpisodeTable, Phase
from pts_torchrl.analysis.stats import confidence_band

__all__ = ["METHOD_STYLE", "plot_curves", "smooth", "write_figures"]

METHOD_STYLE: dict[str, dict[str, str]] = {
    "base": {"color": "black", "label": "base"},
    "ppr": {"color": "tab:blue", "label": "PPR"},
    "pts": {"color": "tab:red", "label": "PTS"},
    "pts+ppr": {"color": "tab:green", "label": "PTS+PPR"},
}
"""Colour and legend label per method, the same in every figure."""


def smooth(curves: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average of each trial's curve over ``window`` episodes (shorter at the start)."""
    if window < 1:
        raise ValueError(f"smoothing window must be >= 1, got {window}")
    cumsum = np.cumsum(curves, axis=1)
    out = cumsum.copy()
    out[:, window:] = cumsum[:, window:] - cumsum[:, :-window]
    counts = np.minimum(np.arange(1, curves.shape[1] + 1), window)
    return out / counts


def plot_curves(curves: Mapping[str, np.ndarray], path: str | Path, *, title: str, y_label: str,
                x_label: str = "Episodes", smoothing: int | None = None,
                size_px: tuple[int, int] = (800, 500), dpi: int = 100) -> Path:
    """Plot ``{method: [trials, episodes]}`` as mean lines with 95% bands and save a PNG.

    Args:
        smoothing: trailing moving-average window applied to every trial before averaging (None: raw).
        size_px: (width, height) of the PNG in pixels.
    """
    path = Path(path)
    figure = Figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    FigureCanvasAgg(figure)
    axes = figure.add_subplot()
    for method, values in curves.items():
        values = smooth(values, smoothing) if smoothing else np.asarray(values, dtype=np.float64)
        mean, low, high = confidence_band(values)
        episodes = np.arange(1, len(mean) + 1)
        style = METHOD_STYLE.get(method, {"color": None, "label": method})
        axes.plot(episodes, mean, color=style["color"], label=style["label"], linewidth=1.2)
        axes.fill_between(episodes, low, high, color=style["color"], alpha=0.2, linewidth=0)
    axes.set_title(title)
    axes.set_xlabel(x_label)
    axes.set_ylabel(y_label)
    axes.grid(alpha=0.3)
    axes.legend()
    figure.tight_layout()
    return save_figure(figure, path, dpi=dpi)


def write_figures(table: EpisodeTable, experiment: str, family: Family, methods: Sequence[str],
                  out_dir: str | Path, *, smoothing: int | None = None,
                  allow_incomplete: bool = False) -> dict[tuple[Phase, int], Path]:
    """One PNG per (phase, source_episodes) of ``experiment``; returns them keyed by that pair."""
    out_dir = Path(out_dir)
    info = FAMILIES[family]
    written: dict[tuple[Phase, int], Path] = {}
    groups = [(phase, k, m) for e, phase, k, m in table.groups() if e == experiment]
    for phase, k in sorted({(phase, k) for phase, k, _ in groups}):
        present = {m for p, kk, m in groups if (p, kk) == (phase, k)}
        order = [m for m in methods if m in present] + sorted(present - set(methods))
        curves = {m: table.curves(phase, m, k, info.metric, experiment=experiment,
                                  allow_incomplete=allow_incomplete) for m in order}
        written[(phase, k)] = plot_curves(curves, out_dir / figure_filename(family, phase, k),
                                          title=figure_title(family, phase, k), y_label=info.y_label,
                                          smoothing=smoothing)
    return written
