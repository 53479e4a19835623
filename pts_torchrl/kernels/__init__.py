"""The fused fast path: numba kernels running env + tile coding + learner + PTS/PPR for all trials at once."""
from __future__ import annotations

from pts_torchrl.kernels.fused import FusedAgent, FusedState, allocate_traces, start_states
from pts_torchrl.kernels.mappings import Mapping, kernel_mapping
from pts_torchrl.kernels.tiles import TileParams, make_tiles, tile_offsets

__all__ = [
    "FusedAgent", "FusedState", "Mapping", "TileParams", "allocate_traces", "kernel_mapping", "make_tiles",
    "start_states", "tile_offsets",
]
