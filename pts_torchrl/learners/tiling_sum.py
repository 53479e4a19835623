"""A linear value summed over its active features in tiling order, as the fused kernels add."""
from __future__ import annotations

import torch


def tiling_sum(weights: torch.Tensor) -> torch.Tensor:
    """``sum_k weights[..., k]`` added left to right, in tiling order, as the fused kernels add.

    ``torch.sum`` reduces in vectorised partial sums, which differ from a sequential sum in the last
    bit; a cumulative sum is a sequential scan, so float64 values are bit-identical on both engines.
    """
    return weights.cumsum(-1)[..., -1]
