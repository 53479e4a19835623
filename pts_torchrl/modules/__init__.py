"""TensorDict modules: features, Q heads, exploration, policy reuse, transfer shaping, mappings."""
from __future__ import annotations

from pts_torchrl.modules.egreedy import EpsilonGreedy, epsilon_greedy, greedy_action
from pts_torchrl.modules.linear_q import LinearQ
from pts_torchrl.modules.tabular import TabularEncoder
from pts_torchrl.modules.tile_coder import TileCoder, tile_indices, tiling_offsets

__all__ = ["EpsilonGreedy", "LinearQ", "TabularEncoder", "TileCoder", "epsilon_greedy", "greedy_action",
           "tile_indices", "tiling_offsets"]
