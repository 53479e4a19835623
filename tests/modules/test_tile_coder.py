from __future__ import annotations

import math

import pytest
import torch

from pts_torchrl.modules import TileCoder
from pts_torchrl.modules.tile_coder import tiling_offsets


def reference_features(x, ranges, n_tilings, tiles, offsets):
    """The contract's formula, one scalar at a time."""
    d = len(ranges)
    out = []
    for k in range(n_tilings):
        flat = 0
        for j, (lo, hi) in enumerate(ranges):
            z = (min(max(x[j], lo), hi) - lo) * (tiles / (hi - lo))
            c = min(math.floor(z + offsets[k][j]), tiles)
            flat += c * (tiles + 1) ** j
        out.append(k * (tiles + 1) ** d + flat)
    return out


@pytest.mark.parametrize("kind", ["uniform", "asymmetric"])
def test_indices_match_the_scalar_formula_including_out_of_range(kind):
    ranges = [(-1.2, 0.6), (-0.07, 0.07)]
    coder = TileCoder(14, 10, ranges, offsets=kind)
    g = torch.Generator().manual_seed(0)
    x = torch.stack([torch.rand(500, generator=g, dtype=torch.float64) * 2.4 - 1.8,
                     torch.rand(500, generator=g, dtype=torch.float64) * 0.2 - 0.1], 1)
    edges = torch.tensor([[-1.2, -0.07], [0.6, 0.07], [0.6, -0.07], [-5.0, 5.0]], dtype=torch.float64)
    x = torch.cat([x, edges])
    got = coder.indices(x)
    offsets = tiling_offsets(14, 2, kind).tolist()
    expected = torch.tensor([reference_features(row, ranges, 14, 10, offsets) for row in x.tolist()])
    assert torch.equal(got, expected)
    assert int(got.max()) < coder.n_features == 14 * 11 * 11


def test_each_tiling_owns_its_block_of_features_and_neighbours_share_tiles():
    coder = TileCoder(8, 10, [(0.0, 1.0)] * 3)
    x = torch.rand(200, 3, dtype=torch.float64)
    features = coder.indices(x)
    block = features // coder.tiles_per_tiling
    assert torch.equal(block, torch.arange(8).expand(200, 8))
    near = coder.indices(x + 1e-4)
    far = coder.indices((x + 0.5) % 1.0)
    assert (near == features).float().mean() > 0.95
    assert (far == features).float().mean() < 0.05


def test_asymmetric_offsets_follow_the_displacement_vector():
    offsets = tiling_offsets(4, 3, "asymmetric")
    assert torch.allclose(offsets[1], torch.tensor([0.25, 0.75, 0.25], dtype=torch.float64))
    assert torch.allclose(tiling_offsets(4, 3, "uniform")[3], torch.full((3,), 0.75, dtype=torch.float64))


def test_bad_input_is_refused_with_the_expected_shape():
    coder = TileCoder(2, 10, [(0.0, 1.0), (0.0, 1.0)])
    with pytest.raises(ValueError, match=r"\[B, 2\]"):
        coder.indices(torch.zeros(3, 4))
    with pytest.raises(ValueError, match="high > low"):
        TileCoder(2, 10, [(1.0, 0.0)])
    with pytest.raises(ValueError, match="uniform"):
        TileCoder(2, 10, [(0.0, 1.0)], offsets="random")
