"""TensorDict modules: features, Q heads, exploration, policy reuse, transfer shaping, mappings."""
from __future__ import annotations

from pts_torchrl.modules.artifact import ArtifactError, load_source_policy, save_source_policy
from pts_torchrl.modules.egreedy import EpsilonGreedy, epsilon_greedy, greedy_action, is_greedy
from pts_torchrl.modules.linear_q import LinearQ
from pts_torchrl.modules.mappings import InterTaskMapping, identity_mapping, mountain_car_3d_to_2d, select_dims
from pts_torchrl.modules.mlp_q import BatchedMLPQ
from pts_torchrl.modules.policy_reuse import PolicyReuse
from pts_torchrl.modules.shaping import (ModulePotential, NeuralTransferShaping, PolicyTransferShaping, StatePotentialShaping,
                                       TransferShaping, cart_pole_angle_potential)
from pts_torchrl.modules.source_policy import CallableSourcePolicy, GreedyPolicy, GreedySourcePolicy
from pts_torchrl.modules.source_policy_adapters import ActorSourcePolicy, TrialQ, artifact_source_policy
from pts_torchrl.modules.tabular import TabularEncoder
from pts_torchrl.modules.tile_coder import TileCoder, tile_indices, tiling_offsets

__all__ = [
    "ActorSourcePolicy", "ArtifactError", "BatchedMLPQ", "CallableSourcePolicy", "EpsilonGreedy", "GreedyPolicy",
    "GreedySourcePolicy", "InterTaskMapping", "LinearQ", "ModulePotential", "NeuralTransferShaping", "PolicyReuse",
    "PolicyTransferShaping", "StatePotentialShaping", "TabularEncoder", "TileCoder", "TransferShaping", "TrialQ",
    "artifact_source_policy", "cart_pole_angle_potential", "epsilon_greedy", "greedy_action", "identity_mapping",
    "is_greedy", "load_source_policy", "mountain_car_3d_to_2d", "save_source_policy", "select_dims", "tile_indices",
    "tiling_offsets",
]
