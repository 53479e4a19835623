"""Tile coding by the exact formula of docs/architecture.md (Sutton & Barto 2018, section 9.5.4).

For dimension ``j``: ``z_j = (clip(x_j, lo_j, hi_j) - lo_j) * scale_j`` with ``scale_j = n / (hi_j - lo_j)``
(float64); tiling ``k`` has ``c_kj = min(floor(z_j + o_kj), n)`` on a grid of ``n + 1`` intervals and
feature ``k (n + 1)^d + sum_j c_kj (n + 1)^j``; ``n_features = n_t (n + 1)^d``.
"""
from __future__ import annotations

import math
from typing import Literal, NamedTuple

import numpy as np

from pts_torchrl.kernels._jit import inlined_leaf, leaf


class TileParams(NamedTuple):
    """Numba-passable tile coder: ``n_tilings`` grids of ``n`` tiles per dimension (plus one for offsets)."""

    n_tilings: int
    n: int
    lows: np.ndarray  # [d] float64
    highs: np.ndarray  # [d] float64
    scale: np.ndarray  # [d] float64, n / (highs - lows)
    offsets: np.ndarray  # [n_tilings, d] float64, in tile widths

    @property
    def dim(self) -> int:
        return len(self.lows)

    @property
    def n_features(self) -> int:
        return self.n_tilings * (self.n + 1) ** self.dim


def tile_offsets(n_tilings: int, d: int, kind: Literal["uniform", "asymmetric"] = "uniform") -> np.ndarray:
    """``o_kj = k / n_t`` (uniform) or ``frac(k (2j + 1) / n_t)`` (asymmetric), shape ``[n_tilings, d]``."""
    k = np.arange(n_tilings, dtype=np.float64)[:, None]
    if kind == "uniform":
        return np.repeat(k / n_tilings, d, axis=1)
    odd = (2 * np.arange(d, dtype=np.float64) + 1)[None, :]
    return np.mod(k * odd, n_tilings) / n_tilings


def make_tiles(
    n_tilings: int,
    n: int,
    lows,
    highs,
    offsets: np.ndarray | Literal["uniform", "asymmetric"] = "uniform",
) -> TileParams:
    """Build ``TileParams``; ``offsets`` is a ``[n_tilings, d]`` array or the name of a layout.

    >>> tp = make_tiles(14, 10, [-1.2, -0.07], [0.6, 0.07])
    >>> tp.n_features
    1694
    """
    lows = np.ascontiguousarray(lows, dtype=np.float64)
    highs = np.ascontiguousarray(highs, dtype=np.float64)
    if isinstance(offsets, str):
        offsets = tile_offsets(n_tilings, len(lows), offsets)
    offsets = np.ascontiguousarray(offsets, dtype=np.float64)
    if offsets.shape != (n_tilings, len(lows)):
        raise ValueError(f"offsets must have shape {(n_tilings, len(lows))}, got {offsets.shape}")
    return TileParams(int(n_tilings), int(n), lows, highs, float(n) / (highs - lows), offsets)


@inlined_leaf
def tile_features(tp, s, out):
    """Write the ``n_tilings`` active feature indices of state ``s`` (float64 ``[d]``) into ``out``.

    Dimension-outer loop: ``z_j`` is computed once per dimension, then added to every tiling's index.
    """
    d = tp.lows.shape[0]
    n = tp.n
    width = n + 1
    per_tiling = width**d
    for k in range(tp.n_tilings):
        out[k] = k * per_tiling
    stride = 1
    for j in range(d):
        z = (min(max(s[j], tp.lows[j]), tp.highs[j]) - tp.lows[j]) * tp.scale[j]
        for k in range(tp.n_tilings):
            out[k] += min(int(math.floor(z + tp.offsets[k, j])), n) * stride
        stride *= width
