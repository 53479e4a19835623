"""Tile indices equal a direct numpy implementation of the contract's formula."""
from __future__ import annotations

import numpy as np
import pytest

from pts_torchrl.kernels.tiles import make_tiles, tile_features, tile_offsets


def numpy_tiles(states, n_tilings, n, lows, highs, offsets):
    """``k (n+1)^d + sum_j min(floor((clip(x_j) - lo_j) n / (hi_j - lo_j) + o_kj), n) (n+1)^j``, vectorised."""
    lows, highs = np.asarray(lows), np.asarray(highs)
    z = (np.clip(states, lows, highs) - lows) * (n / (highs - lows))  # [N, d]
    c = np.minimum(np.floor(z[:, None, :] + offsets[None]), n).astype(np.int64)  # [N, n_t, d]
    strides = (n + 1) ** np.arange(len(lows))
    return (c * strides).sum(-1) + np.arange(n_tilings) * (n + 1) ** len(lows)


@pytest.mark.parametrize("kind", ["uniform", "asymmetric"])
@pytest.mark.parametrize("n_tilings,n,lows,highs", [
    (14, 10, [-1.2, -0.07], [0.6, 0.07]),
    (32, 10, [-2.4, -6.0, -0.2094, -6.0], [2.4, 6.0, 0.2094, 6.0]),
    (3, 4, [-1.2, -0.07, -1.2, -0.07], [0.6, 0.07, 0.6, 0.07]),
])
def test_tiles_equal_numpy_formula(kind, n_tilings, n, lows, highs):
    rng = np.random.default_rng(0)
    tp = make_tiles(n_tilings, n, lows, highs, kind)
    lo, hi = np.array(lows), np.array(highs)
    width = hi - lo
    # Interior, out of range, the bounds themselves and exact tile boundaries.
    states = [rng.uniform(lo - 0.3 * width, hi + 0.3 * width, size=(500, len(lo))),
              np.stack([lo, hi, lo - 1.0, hi + 1.0]),
              lo + width * rng.integers(0, n + 1, size=(200, len(lo))) / n]
    states = np.concatenate(states)
    ref = numpy_tiles(states, n_tilings, n, lows, highs, tile_offsets(n_tilings, len(lo), kind))
    out = np.empty(n_tilings, np.int64)
    for s, r in zip(states, ref):
        tile_features(tp, s, out)
        np.testing.assert_array_equal(out, r)
        assert np.all((out >= 0) & (out < tp.n_features))
        assert np.all(np.diff(out // (n + 1) ** len(lo)) == 1)  # one feature per tiling, in tiling order


def test_offsets_and_sizes():
    np.testing.assert_allclose(tile_offsets(4, 2), [[0, 0], [0.25, 0.25], [0.5, 0.5], [0.75, 0.75]])
    np.testing.assert_allclose(tile_offsets(4, 2, "asymmetric"), [[0, 0], [0.25, 0.75], [0.5, 0.5], [0.75, 0.25]])
    assert make_tiles(14, 10, [0] * 4, [1] * 4).n_features == 14 * 11**4
    with pytest.raises(ValueError):
        make_tiles(2, 10, [0.0], [1.0], offsets=np.zeros((3, 1)))


def test_hand_computed_features():
    # 2 tilings of 10 over MC (x, v); s = (-0.5, 0): z_x = 0.7 * 10 / 1.8 = 3.888.., z_v = 0.07 * 10 / 0.14 = 5.
    # Tiling 0 (offset 0): c = (3, 5) -> 3 + 5 * 11 = 58. Tiling 1 (offset 0.5): c = (4, 5) -> 121 + 4 + 55 = 180.
    tp = make_tiles(2, 10, [-1.2, -0.07], [0.6, 0.07])
    out = np.empty(2, np.int64)
    tile_features(tp, np.array([-0.5, 0.0]), out)
    assert out.tolist() == [58, 180]
    tile_features(tp, np.array([0.6, 0.07]), out)  # the upper bound: z = 10 -> c = min(floor(10 + o), 10) = 10
    assert out.tolist() == [10 + 10 * 11, 121 + 10 + 10 * 11]
